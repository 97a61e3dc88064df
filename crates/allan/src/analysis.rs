//! A deviation curve over a τ grid, with noise identification, EDF and confidence bounds.
//!
//! Noise type per τ: lag-1 autocorrelation ([`crate::noise_id`]). Where the reduced series is too
//! short (n < 30 points, the largest τ), the α of the nearest smaller τ that could be identified is
//! used, and the point is flagged (`alpha_inferred`). α is clamped to the range the EDF method
//! accepts for the deviation (−2 … +2 for Allan types, −4 … +2 for Hadamard).

use std::convert::Infallible;
use std::ops::ControlFlow;

use serde::Serialize;

use crate::edf;
use crate::estimators::{self, Deviation};
use crate::kernels::Simd;
use crate::noise_id;
use crate::phase::Phase;
use crate::taus::TauGrid;

/// One point of a deviation curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point {
    /// Averaging factor m (τ = m τ₀).
    pub m: usize,
    /// Averaging time τ in s.
    pub tau: f64,
    /// Number of terms in the estimator sum.
    pub n: usize,
    /// The deviation, in the input's (rate) units.
    pub dev: f64,
    /// Noise exponent used for the EDF (S_y ∝ f^α), if any.
    pub alpha: Option<i32>,
    /// True when α was taken from a neighbouring τ (too few points to identify here).
    pub alpha_inferred: bool,
    /// Equivalent degrees of freedom.
    pub edf: Option<f64>,
    /// Lower confidence bound of the deviation.
    pub lo: Option<f64>,
    /// Upper confidence bound of the deviation.
    pub hi: Option<f64>,
}

/// How α is chosen for the confidence intervals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseModel {
    /// No intervals.
    None,
    /// Identify per τ from the data (lag-1 ACF).
    Identify,
    /// Use this α everywhere (e.g. to reproduce a published table).
    Fixed(i32),
}

/// Options for [`analyse`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Deviation type.
    pub deviation: Deviation,
    /// Two-sided confidence level of the bounds (default 1 σ = 0.6827).
    pub confidence: f64,
    /// Noise-type choice for EDF.
    pub noise: NoiseModel,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            deviation: Deviation::Oadev,
            confidence: edf::ONE_SIGMA,
            noise: NoiseModel::Identify,
        }
    }
}

/// A deviation curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curve {
    /// Deviation type.
    pub deviation: Deviation,
    /// Sample interval τ₀ in s.
    pub tau0: f64,
    /// Number of phase points used.
    pub n_phase: usize,
    /// Points in ascending τ.
    pub points: Vec<Point>,
}

fn alpha_range(dev: Deviation) -> (i32, i32, u32) {
    match dev {
        Deviation::Hdev | Deviation::Ohdev => (-4, 2, 3),
        _ => (-2, 2, 2),
    }
}

/// Computes the deviation at every averaging factor in `factors`.
///
/// `progress(done, total)` is called after each τ with the work done so far (phase points
/// touched); it lets a caller draw a progress bar over long series.
pub fn analyse_factors(
    phase: &Phase,
    factors: &[usize],
    opts: &Options,
    progress: &mut dyn FnMut(u64, u64),
) -> Curve {
    let r = analyse_factors_interruptible(phase, factors, opts, &mut |d, t| {
        progress(d, t);
        ControlFlow::<Infallible>::Continue(())
    });
    match r {
        ControlFlow::Continue(curve) => curve,
        ControlFlow::Break(never) => match never {},
    }
}

/// [`analyse_factors`] that the caller can stop: when `progress(done, total)` returns
/// `Break(b)`, the analysis ends after the τ in progress and returns `Break(b)` instead of the
/// curve. A caller with a user waiting (e.g. an interpreter checking for Ctrl-C) stops a long
/// run at the next τ; inside the fused OADEV pass (tens of ms for millions of samples) the stop
/// takes effect after the pass.
pub fn analyse_factors_interruptible<B>(
    phase: &Phase,
    factors: &[usize],
    opts: &Options,
    progress: &mut dyn FnMut(u64, u64) -> ControlFlow<B>,
) -> ControlFlow<B, Curve> {
    let len = phase.len();
    let dev = opts.deviation;
    let total: u64 = factors.iter().map(|&m| estimators::work(len, dev, m)).sum();
    let mut done = 0;
    let (amin, amax, dmax) = alpha_range(dev);
    let mut points = Vec::with_capacity(factors.len());
    let mut last_alpha: Option<i32> = None;
    let mut stop = None;
    // OADEV, the default and the long-series case, takes the blocked all-τ pass.
    let fused = (dev == Deviation::Oadev).then(|| {
        estimators::oadev_variances(phase, factors, &mut |d, t| {
            if stop.is_none()
                && let ControlFlow::Break(b) = progress(total / 2 * d / t.max(1), total)
            {
                stop = Some(b);
            }
        })
    });
    if let Some(b) = stop {
        return ControlFlow::Break(b);
    }
    for (j, &m) in factors.iter().enumerate() {
        done += estimators::work(len, dev, m);
        let result = match &fused {
            Some(v) => v[j],
            None => estimators::variance(phase, dev, m),
        };
        let Some((var, n)) = result else {
            progress(done, total)?;
            continue;
        };
        let devv = var.sqrt();
        let (alpha, inferred) = match opts.noise {
            NoiseModel::None => (None, false),
            NoiseModel::Fixed(a) => (Some(a), false),
            NoiseModel::Identify => match noise_id::identify(phase, m, dmax) {
                Some(id) => {
                    let a = id.alpha.clamp(amin, amax);
                    last_alpha = Some(a);
                    (Some(a), false)
                }
                None => (last_alpha, last_alpha.is_some()),
            },
        };
        let edf = alpha.and_then(|a| edf::edf(dev, a, m, len));
        let ci = edf.and_then(|e| edf::interval(devv, e, opts.confidence));
        points.push(Point {
            m,
            tau: m as f64 * phase.tau0(),
            n,
            dev: devv,
            alpha,
            alpha_inferred: inferred,
            edf,
            lo: ci.map(|c| c.0),
            hi: ci.map(|c| c.1),
        });
        progress(
            if fused.is_some() {
                total / 2 + done / 2
            } else {
                done
            },
            total,
        )?;
    }
    ControlFlow::Continue(Curve {
        deviation: dev,
        tau0: phase.tau0(),
        n_phase: len,
        points,
    })
}

/// Computes the deviation over a τ grid.
pub fn analyse(
    phase: &Phase,
    grid: &TauGrid,
    opts: &Options,
    progress: &mut dyn FnMut(u64, u64),
) -> Curve {
    let factors = grid.factors(phase.len(), phase.tau0(), opts.deviation);
    analyse_factors(phase, &factors, opts, progress)
}

/// [`analyse`] that the caller can stop (see [`analyse_factors_interruptible`]).
pub fn analyse_interruptible<B>(
    phase: &Phase,
    grid: &TauGrid,
    opts: &Options,
    progress: &mut dyn FnMut(u64, u64) -> ControlFlow<B>,
) -> ControlFlow<B, Curve> {
    let factors = grid.factors(phase.len(), phase.tau0(), opts.deviation);
    analyse_factors_interruptible(phase, &factors, opts, progress)
}

/// Deviation values only (no intervals), e.g. for benchmarks: `(m, n, deviation)` per factor.
pub fn deviations(phase: &Phase, dev: Deviation, factors: &[usize]) -> Vec<(usize, usize, f64)> {
    deviations_with(phase, dev, factors, Simd::Auto)
}

/// [`deviations`] with an explicit instruction-set choice for the OADEV kernel.
pub fn deviations_with(
    phase: &Phase,
    dev: Deviation,
    factors: &[usize],
    simd: Simd,
) -> Vec<(usize, usize, f64)> {
    if dev == Deviation::Oadev {
        return estimators::oadev_variances_with(phase, factors, simd, &mut |_, _| {})
            .into_iter()
            .zip(factors)
            .filter_map(|(r, &m)| r.map(|(v, n)| (m, n, v.sqrt())))
            .collect();
    }
    factors
        .iter()
        .filter_map(|&m| estimators::variance(phase, dev, m).map(|(v, n)| (m, n, v.sqrt())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phase() -> Phase {
        let y: Vec<f64> = crate::testdata::uniform(3).take(20_000).collect();
        Phase::from_rate(&y, 0.01).unwrap()
    }

    #[test]
    fn interruptible_runs_to_the_same_curve_or_stops_early() {
        let p = phase();
        for dev in [Deviation::Oadev, Deviation::Mdev] {
            let opts = Options {
                deviation: dev,
                ..Options::default()
            };
            let full = analyse(&p, &TauGrid::Octave, &opts, &mut |_, _| {});
            let mut calls = 0;
            let same = analyse_interruptible(&p, &TauGrid::Octave, &opts, &mut |_, _| {
                calls += 1;
                ControlFlow::<()>::Continue(())
            });
            assert_eq!(same, ControlFlow::Continue(full.clone()));
            assert!(calls >= full.points.len());
            // Stop at the second progress report: no curve, the caller's value back.
            let mut seen = 0;
            let stopped = analyse_interruptible(&p, &TauGrid::Octave, &opts, &mut |_, _| {
                seen += 1;
                if seen == 2 {
                    ControlFlow::Break("stop")
                } else {
                    ControlFlow::Continue(())
                }
            });
            assert_eq!(stopped, ControlFlow::Break("stop"));
            assert_eq!(seen, 2, "{dev:?}: nothing runs after the stop");
        }
    }
}
