//! Power-law noise identification by the lag-1 autocorrelation method (W. J. Riley and
//! C. A. Greenhall, "Power law noise identification using the lag 1 autocorrelation", EFTF 2004).
//!
//! At averaging factor m the series is reduced to n = N/m points (rate data: m-sample averages,
//! linear trend removed; phase data: every m-th point, quadratic trend removed). With r₁ its lag-1
//! autocorrelation and δ = r₁/(1 + r₁), the series is differenced until δ < 0.25 (or d reaches
//! d_max); then α = −2(δ + d) (+2 for phase data), rounded to the integer α = −round(2δ) − 2d.
//! The method needs n ≥ 30 points (and uses at most [`MAX_POINTS`]); larger τ fall back to the nearest identified α (see
//! [`crate::analysis`]).
//!
//! For IMU rate data: α = +2 quantisation (angle white), 0 white rate (ARW/VRW), −1 flicker
//! (bias instability), −2 rate random walk.

use nalgebra::{Matrix3, Vector3};

use crate::phase::{DataKind, Phase};

/// Minimum number of reduced points the method accepts.
pub const MIN_POINTS: usize = 30;

/// At most this many consecutive reduced points (the first ones) are used: σ(α) ≈ 3/√n is then
/// ≈ 0.01, far below the ±0.5 rounding margin, and the cost per τ stays bounded on long records.
pub const MAX_POINTS: usize = 1 << 16;

/// The identified noise exponent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseId {
    /// α rounded to an integer (S_y(f) ∝ f^α).
    pub alpha: i32,
    /// α before rounding.
    pub alpha_float: f64,
    /// Number of differences taken.
    pub d: u32,
}

/// Least-squares polynomial trend of degree `deg` (1 or 2) of g(0..n), in centred coordinates.
fn trend(n: usize, deg: usize, g: &impl Fn(usize) -> f64) -> impl Fn(usize) -> f64 {
    let c = (n as f64 - 1.0) / 2.0;
    let s = c.max(1.0);
    let mut a = Matrix3::<f64>::zeros();
    let mut b = Vector3::<f64>::zeros();
    for k in 0..n {
        let t = (k as f64 - c) / s;
        let p = [1.0, t, t * t];
        let v = g(k);
        for i in 0..=deg {
            b[i] += p[i] * v;
            for j in 0..=deg {
                a[(i, j)] += p[i] * p[j];
            }
        }
    }
    for i in deg + 1..3 {
        a[(i, i)] = 1.0;
    }
    let coef = a.lu().solve(&b).unwrap_or_else(Vector3::zeros);
    move |k: usize| {
        let t = (k as f64 - c) / s;
        coef[0] + coef[1] * t + coef[2] * t * t
    }
}

/// Lag-1 autocorrelation of the d-th difference of r(0..n), computed on the fly.
fn lag1_acf_of_diff(n: usize, d: u32, r: &impl Fn(usize) -> f64) -> Option<f64> {
    let len = n.checked_sub(d as usize)?;
    if len < 2 {
        return None;
    }
    let weights: Vec<f64> = (0..=d)
        .map(|j| {
            let c = (0..j).fold(1.0, |acc, i| acc * f64::from(d - i) / f64::from(i + 1));
            if (d - j).is_multiple_of(2) { c } else { -c }
        })
        .collect();
    let z = |k: usize| -> f64 { weights.iter().enumerate().map(|(j, w)| w * r(k + j)).sum() };
    let mu = (0..len).map(z).sum::<f64>() / len as f64;
    let mut num = 0.0;
    let mut den = 0.0;
    let mut prev = z(0) - mu;
    den += prev * prev;
    for k in 1..len {
        let cur = z(k) - mu;
        num += prev * cur;
        den += cur * cur;
        prev = cur;
    }
    (den > 0.0).then_some(num / den)
}

/// Identifies the noise type at averaging factor `m`; `d_max` = 2 for Allan-type, 3 for Hadamard.
pub fn identify(phase: &Phase, m: usize, d_max: u32) -> Option<NoiseId> {
    let x = phase.values();
    match phase.kind() {
        DataKind::Rate => {
            let n = ((x.len() - 1) / m).min(MAX_POINTS);
            if n < MIN_POINTS {
                return None;
            }
            let g = |k: usize| phase.averaged_rate(k, m);
            let tr = trend(n, 1, &g);
            let r = |k: usize| g(k) - tr(k);
            run(n, &r, d_max, 0.0)
        }
        DataKind::Phase => {
            let n = x.len().div_ceil(m).min(MAX_POINTS);
            if n < MIN_POINTS {
                return None;
            }
            let g = |k: usize| x[k * m];
            let tr = trend(n, 2, &g);
            let r = |k: usize| g(k) - tr(k);
            run(n, &r, d_max, 2.0)
        }
    }
}

fn run(n: usize, r: &impl Fn(usize) -> f64, d_max: u32, add: f64) -> Option<NoiseId> {
    let mut d = 0;
    loop {
        let r1 = lag1_acf_of_diff(n, d, r)?;
        let delta = r1 / (1.0 + r1);
        if delta < 0.25 || d >= d_max {
            let alpha_float = -2.0 * (delta + f64::from(d)) + add;
            let alpha = (-(2.0 * delta).round() - 2.0 * f64::from(d) + add) as i32;
            return Some(NoiseId {
                alpha,
                alpha_float,
                d,
            });
        }
        d += 1;
    }
}
