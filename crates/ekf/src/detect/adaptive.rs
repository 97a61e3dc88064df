//! A SHOE detector whose threshold follows the recording's own gait.
//!
//! Walking, running and crawling put the SHOE statistic of stance and swing at very different
//! levels (the best per-trial pyshoe threshold spans 5e5..1e9 on the PyShoe VICON set), but
//! within any stretch of one gait cycle or more the foot has both a quiet phase and a moving
//! phase. So the threshold is placed, in log space, a fixed fraction of the way from the
//! quietest to the busiest statistic within a sliding window spanning a few strides, and clamped
//! to an absolute range: the floor keeps long standing still (where quietest ≈ busiest) all
//! stance; the ceiling keeps continuous motion from being called stance.

use super::{ShoeWeights, shoe_statistic, window_samples};
use crate::{Error, ImuSample};
use std::collections::VecDeque;

/// Parameters of the adaptive detector. One fixed set (the default) is what we publish.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveConfig {
    /// SHOE window length (s).
    pub window: f64,
    /// SHOE weights.
    pub weights: ShoeWeights,
    /// Span (s) of the sliding window over which the quietest and busiest statistic are taken;
    /// should cover at least one stride of the slowest gait.
    pub span: f64,
    /// Position of the threshold between the log-quietest (0) and log-busiest (1) value.
    pub fraction: f64,
    /// Lowest threshold (SHOE scale): anything quieter is always stance.
    pub floor: f64,
    /// Highest threshold (SHOE scale): anything busier is never stance.
    pub ceiling: f64,
}

impl Default for AdaptiveConfig {
    /// Chosen by a global grid search on the 14 PyShoe VICON trials (docs/tracking.md: mean
    /// ARMSE-2D 0.072 m; leave-one-out 0.075 m), never per recording.
    fn default() -> Self {
        Self {
            window: 0.025,
            weights: ShoeWeights::default(),
            span: 1.25,
            fraction: 0.1,
            floor: 3e6,
            ceiling: 1e9,
        }
    }
}

impl AdaptiveConfig {
    pub(super) fn validate(&self) -> Result<(), Error> {
        let ok = self.window > 0.0
            && self.span > 0.0
            && self.weights.sigma_a > 0.0
            && self.weights.sigma_g > 0.0
            && (0.0..=1.0).contains(&self.fraction)
            && self.floor > 0.0
            && self.ceiling >= self.floor
            && self.ceiling.is_finite();
        if ok {
            Ok(())
        } else {
            Err(Error::Config(format!(
                "adaptive detector parameters out of range: {self:?}"
            )))
        }
    }
}

/// Sliding minimum (or maximum) over a window of ±`half` samples around each index.
fn sliding_extreme(v: &[f64], half: usize, min: bool) -> Vec<f64> {
    let n = v.len();
    let mut out = Vec::with_capacity(n);
    let mut dq: VecDeque<usize> = VecDeque::with_capacity(2 * half + 2);
    let better = |a: f64, b: f64| if min { a <= b } else { a >= b };
    for j in 0..n + half {
        if j < n {
            while let Some(&b) = dq.back() {
                if better(v[j], v[b]) {
                    dq.pop_back();
                } else {
                    break;
                }
            }
            dq.push_back(j);
        }
        if j >= half {
            let k = j - half;
            while let Some(&f) = dq.front() {
                if f + half < k {
                    dq.pop_front();
                } else {
                    break;
                }
            }
            if let Some(&f) = dq.front() {
                out.push(v[f]);
            }
        }
    }
    out
}

/// The per-sample adaptive threshold (SHOE scale) for a statistic sequence `shoe`.
pub fn adaptive_threshold(shoe: &[f64], rate_hz: f64, cfg: &AdaptiveConfig) -> Vec<f64> {
    // The extremes of the statistic, then their logs: the log is monotone, so these are the
    // extremes of the log statistic. The online tracker takes them the same way (it caches the
    // logs of the current extremes instead of keeping a log per sample), so both agree bit for
    // bit by construction.
    let half = span_half(rate_hz, cfg);
    let lo = sliding_extreme(shoe, half, true);
    let hi = sliding_extreme(shoe, half, false);
    let bounds = LogBounds::of(cfg);
    lo.iter()
        .zip(&hi)
        .map(|(&l, &h)| threshold_between(log_stat(l), log_stat(h), &bounds))
        .collect()
}

/// Half width (samples) of the sliding quietest/busiest window: the detector's look-ahead
/// beyond the SHOE window.
pub(crate) fn span_half(rate_hz: f64, cfg: &AdaptiveConfig) -> usize {
    window_samples(cfg.span, rate_hz) / 2
}

/// The log-domain value the sliding extremes work on.
pub(crate) fn log_stat(t: f64) -> f64 {
    t.max(1.0).ln()
}

/// The adaptive configuration in the log domain, computed once (the online tracker needs it
/// per sample).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LogBounds {
    fraction: f64,
    ln_floor: f64,
    ln_ceiling: f64,
}

impl LogBounds {
    pub(crate) fn of(cfg: &AdaptiveConfig) -> Self {
        Self {
            fraction: cfg.fraction,
            ln_floor: cfg.floor.ln(),
            ln_ceiling: cfg.ceiling.ln(),
        }
    }
}

/// Threshold (SHOE scale) from the log-quietest `l` and log-busiest `h` values in the span.
pub(crate) fn threshold_between(l: f64, h: f64, b: &LogBounds) -> f64 {
    (l + b.fraction * (h - l))
        .clamp(b.ln_floor, b.ln_ceiling)
        .exp()
}

pub(super) fn detect(
    samples: &[ImuSample],
    rate_hz: f64,
    gravity: f64,
    cfg: &AdaptiveConfig,
    out: &mut Vec<bool>,
) {
    let w = window_samples(cfg.window, rate_hz);
    let t = shoe_statistic(samples, w, gravity, &cfg.weights);
    let th = adaptive_threshold(&t, rate_hz, cfg);
    out.extend(t.iter().zip(&th).map(|(v, g)| v < g));
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn sliding_extremes_match_brute_force() {
        let v: Vec<f64> = (0..50).map(|i| ((i * 37) % 17) as f64).collect();
        for half in [0, 1, 3, 10, 60] {
            let mn = sliding_extreme(&v, half, true);
            let mx = sliding_extreme(&v, half, false);
            for k in 0..v.len() {
                let a = k.saturating_sub(half);
                let b = (k + half + 1).min(v.len());
                let bmin = v[a..b].iter().cloned().fold(f64::INFINITY, f64::min);
                let bmax = v[a..b].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(mn[k], bmin);
                assert_eq!(mx[k], bmax);
            }
        }
    }
}
