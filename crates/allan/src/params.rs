//! IEEE Std 952-1997 Annex C / El-Sheimy, Hou & Niu (IEEE TIM 57(1), 2008) noise parameters from
//! an Allan deviation curve of rate data.
//!
//! Model: AVAR(τ) = 3Q²/τ² + N²/τ + (2 ln2/π)B² + K²τ/3 + R²τ²/2, i.e. ADEV slopes −1 (Q,
//! quantisation), −½ (N, white rate: ARW/VRW), 0 (B, bias instability), +½ (K, rate random walk),
//! +1 (R, rate ramp). Two readings are reported:
//!
//! * **Slope lines** ("graphical", IEEE 952 / MATLAB example): local log-log slopes are taken
//!   between neighbouring points; the point whose slope is closest to −½ (left of the minimum)
//!   carries the −½ line, read at τ = 1 s → N; the point whose slope is closest to +½ (right of the
//!   minimum) carries the +½ line, read at τ = 3 s → K; Q on the −1 line at τ = √3 s and R on the
//!   +1 line at τ = √2 s when the end slopes reach those values. A term counts as present when the
//!   best slope is within ±0.2 of its nominal value. The raw minimum and its τ are reported with
//!   B = min/0.6643 (both: tools disagree on whether to divide). The flat region ("floor") is
//!   reported separately as the first local minimum with a slope within ±0.2 of zero.
//! * **Weighted non-negative least squares** of Σ C_k τ^k (k = −2 … 2) to the AVAR points, row
//!   weight √(edf/2)/AVAR (the 1-σ relative error of each AVAR estimate), solved exactly by
//!   enumerating the 32 active sets. Q = √(C₋₂/3), N = √C₋₁, B = √(C₀ π/(2 ln 2)), K = √(3C₁),
//!   R = √(2C₂). The 1-σ uncertainty of each parameter is the larger of (a) the weighted-LS
//!   covariance of the active set and (b) the record-length limit P/√(2·edf) at the τ where that
//!   term carries the largest share of the model AVAR (among points within 90 % of that share,
//!   the one with most EDF). (a) alone ignores that AVAR estimates at different τ are correlated
//!   (strongly so for a random walk, whose one realisation drives every long-τ point), and is
//!   optimistic; (b) is what one record can tell about the term.
//!
//! Units: for rate in u (rad/s, m/s²), N is u/√Hz (= u·√s), B is u, K is u/√s, Q is u·s, R is u/s.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::analysis::Curve;

/// √(2 ln 2 / π): the flicker-floor factor, ADEV floor = 0.6643·B.
pub const FLICKER_FACTOR: f64 = 0.664_282_470_3;

/// A value read from a fitted slope line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineRead {
    /// The parameter value.
    pub value: f64,
    /// τ (s) of the curve point the line passes through.
    pub tau_point: f64,
    /// Local log-log slope of the curve at that point.
    pub slope_there: f64,
}

/// A fitted coefficient with its 1-σ uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Value.
    pub value: f64,
    /// 1-σ uncertainty (from the weighted LS covariance).
    pub sigma: f64,
}

/// Result of the weighted NNLS fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFit {
    /// C₋₂ … C₂ of AVAR(τ) = Σ C_k τ^k (u²·s^−k).
    pub coefficients: [f64; 5],
    /// Quantisation Q (u·s), zero when the fit leaves the term out.
    pub q: Estimate,
    /// White-rate density N (u/√Hz).
    pub n: Estimate,
    /// Bias instability B (u).
    pub b: Estimate,
    /// Rate random walk K (u/√s).
    pub k: Estimate,
    /// Rate ramp R (u/s).
    pub r: Estimate,
    /// Weighted residual sum of squares / (points − active terms): ≈ 1 when the model and the
    /// EDF-based weights fit (larger on dense, correlated grids).
    pub reduced_chi2: f64,
}

/// IEEE 952 parameters of one curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseParams {
    /// ADEV at τ = 1 s: the grid point, or log-log interpolation between neighbours (the paper's
    /// "noise" column), u/√Hz numerically.
    pub adev_1s: Option<f64>,
    /// N from the −½ line at τ = 1 s.
    pub white: Option<LineRead>,
    /// Raw minimum of the deviation (the paper's "drift"), u.
    pub min_dev: f64,
    /// τ (s) of the minimum.
    pub tau_min: f64,
    /// B = min / 0.6643, u.
    pub bias_instability: f64,
    /// The flat region: the first local minimum of the curve whose local slope is within ±0.2 of
    /// zero (the flicker floor; differs from the global minimum when the record ends in a long
    /// falling branch or a noisy last point), u.
    pub floor: Option<LineRead>,
    /// K from the +½ line at τ = 3 s, when present.
    pub random_walk: Option<LineRead>,
    /// Q from the −1 line at τ = √3 s, when present.
    pub quantisation: Option<LineRead>,
    /// R from the +1 line at τ = √2 s, when present.
    pub rate_ramp: Option<LineRead>,
    /// Weighted NNLS model fit, when enough points carry an EDF.
    pub fit: Option<ModelFit>,
}

const PRESENT: f64 = 0.2;

fn local_slopes(tau: &[f64], dev: &[f64]) -> Vec<f64> {
    let n = tau.len();
    (0..n)
        .map(|i| {
            let (a, b) = if n < 2 {
                (0, 0)
            } else if i == 0 {
                (0, 1)
            } else if i == n - 1 {
                (n - 2, n - 1)
            } else {
                (i - 1, i + 1)
            };
            if a == b {
                0.0
            } else {
                (dev[b] / dev[a]).ln() / (tau[b] / tau[a]).ln()
            }
        })
        .collect()
}

/// Line of slope `s` through point i, evaluated at `tau_read`, times `scale`.
fn read_line(
    tau: &[f64],
    dev: &[f64],
    slopes: &[f64],
    range: std::ops::Range<usize>,
    s: f64,
    tau_read: f64,
    scale: f64,
) -> Option<LineRead> {
    let i = range.min_by(|&a, &b| (slopes[a] - s).abs().total_cmp(&(slopes[b] - s).abs()))?;
    ((slopes[i] - s).abs() <= PRESENT).then(|| LineRead {
        value: scale * dev[i] * (tau_read / tau[i]).powf(s),
        tau_point: tau[i],
        slope_there: slopes[i],
    })
}

/// ADEV at τ = 1 s by log-log interpolation (exact at a grid point).
fn at_one_second(tau: &[f64], dev: &[f64]) -> Option<f64> {
    if let Some(i) = tau.iter().position(|&t| (t - 1.0).abs() < 1e-12) {
        return Some(dev[i]);
    }
    let j = tau.iter().position(|&t| t > 1.0)?;
    if j == 0 {
        return None;
    }
    let (t0, t1, d0, d1) = (tau[j - 1].ln(), tau[j].ln(), dev[j - 1].ln(), dev[j].ln());
    Some((d0 + (d1 - d0) * (0.0 - t0) / (t1 - t0)).exp())
}

/// Extracts the IEEE 952 parameters from `curve` (normally an OADEV curve of rate data).
/// Returns `None` for an empty curve.
pub fn extract(curve: &Curve) -> Option<NoiseParams> {
    let pts: Vec<_> = curve.points.iter().filter(|p| p.dev > 0.0).collect();
    if pts.is_empty() {
        return None;
    }
    let tau: Vec<f64> = pts.iter().map(|p| p.tau).collect();
    let dev: Vec<f64> = pts.iter().map(|p| p.dev).collect();
    let slopes = local_slopes(&tau, &dev);
    let (imin, &min_dev) = dev.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
    let n = tau.len();
    let white = read_line(&tau, &dev, &slopes, 0..imin.max(1).min(n), -0.5, 1.0, 1.0);
    let random_walk = read_line(&tau, &dev, &slopes, imin..n, 0.5, 3.0, 1.0)
        // σ(3 s) = K·√(3/3): the line value at τ = 3 s is K itself.
        .filter(|l| l.tau_point > tau[imin]);
    let sqrt3 = 3f64.sqrt();
    let sqrt2 = 2f64.sqrt();
    // σ = √3·Q/τ → at τ = √3, σ = Q. σ = Rτ/√2 → at τ = √2, σ = R.
    let quantisation = read_line(&tau, &dev, &slopes, 0..1.min(n), -1.0, sqrt3, 1.0);
    let rate_ramp =
        read_line(&tau, &dev, &slopes, n - 1..n, 1.0, sqrt2, 1.0).filter(|_| n - 1 > imin);
    Some(NoiseParams {
        adev_1s: at_one_second(&tau, &dev),
        white,
        min_dev,
        tau_min: tau[imin],
        bias_instability: min_dev / FLICKER_FACTOR,
        floor: (1..n.saturating_sub(1))
            .find(|&i| dev[i] <= dev[i - 1] && dev[i] <= dev[i + 1] && slopes[i].abs() <= PRESENT)
            .map(|i| LineRead {
                value: dev[i],
                tau_point: tau[i],
                slope_there: slopes[i],
            }),
        random_walk,
        quantisation,
        rate_ramp,
        fit: fit_model(curve),
    })
}

/// Weighted NNLS fit of AVAR(τ) = Σ_{k=−2..2} C_k τ^k (see the module doc).
pub fn fit_model(curve: &Curve) -> Option<ModelFit> {
    let mut edfs = Vec::new();
    let rows: Vec<(f64, f64, f64)> = curve
        .points
        .iter()
        .filter_map(|p| {
            let e = p.edf.unwrap_or(p.n as f64);
            (p.dev > 0.0 && e > 0.0).then(|| {
                edfs.push(e);
                (p.tau, p.dev * p.dev, (e / 2.0).sqrt() / (p.dev * p.dev))
            })
        })
        .collect();
    if rows.len() < 3 {
        return None;
    }
    let powers = [-2i32, -1, 0, 1, 2];
    // Column scaling keeps τ^±2 over several decades well conditioned.
    let mut scale = [0.0f64; 5];
    for (c, &k) in powers.iter().enumerate() {
        scale[c] = rows
            .iter()
            .map(|&(t, _, w)| (w * t.powi(k)).powi(2))
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
    }
    let nrow = rows.len();
    let a = DMatrix::from_fn(nrow, 5, |i, c| {
        rows[i].2 * rows[i].0.powi(powers[c]) / scale[c]
    });
    let b = DVector::from_fn(nrow, |i, _| rows[i].2 * rows[i].1);
    let mut best: Option<(f64, usize, DVector<f64>)> = None;
    for mask in 1usize..32 {
        let cols: Vec<usize> = (0..5).filter(|c| mask & (1 << c) != 0).collect();
        if cols.len() >= nrow {
            continue;
        }
        let sub = a.select_columns(cols.iter());
        let svd = sub.clone().svd(true, true);
        let Ok(sol) = svd.solve(&b, 1e-12) else {
            continue;
        };
        if sol.iter().any(|&v| v < 0.0) {
            continue;
        }
        let rss = (&sub * &sol - &b).norm_squared();
        if best.as_ref().is_none_or(|(r, _, _)| rss < *r) {
            best = Some((rss, mask, sol));
        }
    }
    let (rss, mask, sol) = best?;
    let cols: Vec<usize> = (0..5).filter(|c| mask & (1 << c) != 0).collect();
    let sub = a.select_columns(cols.iter());
    let cov = (sub.transpose() * &sub).try_inverse();
    let mut coef = [0.0f64; 5];
    let mut sig = [0.0f64; 5];
    for (j, &c) in cols.iter().enumerate() {
        coef[c] = sol[j] / scale[c];
        sig[c] = cov
            .as_ref()
            .map_or(f64::NAN, |cv| cv[(j, j)].max(0.0).sqrt() / scale[c]);
    }
    // Record-length limit per term: EDF at the τ where the term dominates the model.
    let model_at = |t: f64| -> f64 { (0..5).map(|c| coef[c] * t.powi(powers[c])).sum() };
    let record_rel = |c: usize| -> f64 {
        let share: Vec<f64> = rows
            .iter()
            .map(|&(t, _, _)| coef[c] * t.powi(powers[c]) / model_at(t).max(f64::MIN_POSITIVE))
            .collect();
        let best = share.iter().copied().fold(0.0, f64::max);
        let e = (0..rows.len())
            .filter(|&i| share[i] >= 0.9 * best)
            .map(|i| edfs[i])
            .fold(0.0, f64::max);
        if e > 0.0 {
            1.0 / (2.0 * e).sqrt()
        } else {
            f64::NAN
        }
    };
    // P = √(a·C): σ_P = a·σ_C / (2P).
    let est = |c: usize, a: f64| {
        let v = (a * coef[c]).max(0.0).sqrt();
        let sigma = if v > 0.0 {
            (a * sig[c] / (2.0 * v)).max(v * record_rel(c))
        } else {
            (a * sig[c]).sqrt()
        };
        Estimate { value: v, sigma }
    };
    let dof = (nrow - cols.len()).max(1) as f64;
    Some(ModelFit {
        coefficients: coef,
        q: est(0, 1.0 / 3.0),
        n: est(1, 1.0),
        b: est(2, 1.0 / (FLICKER_FACTOR * FLICKER_FACTOR)),
        k: est(3, 3.0),
        r: est(4, 2.0),
        reduced_chi2: rss / dof,
    })
}
