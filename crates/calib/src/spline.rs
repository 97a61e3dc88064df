//! Least-squares cubic B-splines (clamped knot vector) for bias-versus-temperature curves.
//!
//! Hand-written (Cox–de Boor, 4 non-zero basis functions per point): the fit is a small weighted
//! linear least-squares problem, and the spline crates available evaluate curves but do not fit them.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A cubic spline on [lo, hi] with the given interior knots; `coef.len() == interior.len() + 4`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CubicSpline {
    /// Left end of the domain.
    pub lo: f64,
    /// Right end of the domain.
    pub hi: f64,
    /// Interior knots, strictly increasing, inside (lo, hi).
    pub interior: Vec<f64>,
    /// B-spline coefficients.
    pub coef: Vec<f64>,
}

fn full_knots(lo: f64, hi: f64, interior: &[f64]) -> Vec<f64> {
    let mut k = vec![lo; 4];
    k.extend_from_slice(interior);
    k.extend([hi; 4]);
    k
}

/// Index of the first non-zero basis function and the four values at `x` (clamped to [lo, hi]).
fn basis(knots: &[f64], x: f64) -> (usize, [f64; 4]) {
    let p = 3;
    let nb = knots.len() - p - 1;
    let lo = knots[p];
    let hi = knots[nb];
    let x = x.clamp(lo, hi);
    // Span s with knots[s] <= x < knots[s+1], s in [p, nb-1].
    let mut s = p;
    while s + 1 < nb && knots[s + 1] <= x {
        s += 1;
    }
    let mut n = [0.0; 4];
    let mut left = [0.0; 4];
    let mut right = [0.0; 4];
    n[0] = 1.0;
    for j in 1..=p {
        left[j] = x - knots[s + 1 - j];
        right[j] = knots[s + j] - x;
        let mut saved = 0.0;
        for r in 0..j {
            let den = right[r + 1] + left[j - r];
            let temp = if den != 0.0 { n[r] / den } else { 0.0 };
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
    }
    (s - p, n)
}

impl CubicSpline {
    /// Value at `x`, clamped to the domain.
    pub fn eval(&self, x: f64) -> f64 {
        let k = full_knots(self.lo, self.hi, &self.interior);
        let (i0, n) = basis(&k, x);
        (0..4)
            .map(|j| n[j] * self.coef.get(i0 + j).copied().unwrap_or(0.0))
            .sum()
    }

    /// Basis row (all coefficients) at `x`.
    pub fn design_row(lo: f64, hi: f64, interior: &[f64], x: f64) -> Vec<f64> {
        let k = full_knots(lo, hi, interior);
        let (i0, n) = basis(&k, x);
        let mut row = vec![0.0; interior.len() + 4];
        row[i0..i0 + 4].copy_from_slice(&n);
        row
    }
}

/// Weighted least-squares fit; returns the spline and (BᵀWB)⁻¹, or None when singular
/// (a knot interval without data).
pub fn fit(
    x: &[f64],
    y: &[f64],
    w: &[f64],
    lo: f64,
    hi: f64,
    interior: &[f64],
) -> Option<(CubicSpline, DMatrix<f64>)> {
    let nb = interior.len() + 4;
    let mut ata = DMatrix::<f64>::zeros(nb, nb);
    let mut aty = DVector::<f64>::zeros(nb);
    let k = full_knots(lo, hi, interior);
    for i in 0..x.len() {
        let (i0, n) = basis(&k, x[i]);
        for a in 0..4 {
            aty[i0 + a] += w[i] * n[a] * y[i];
            for b in 0..4 {
                ata[(i0 + a, i0 + b)] += w[i] * n[a] * n[b];
            }
        }
    }
    let inv = ata.clone().try_inverse()?;
    // Reject near-singular systems: an unsupported coefficient would be noise.
    let cond = ata.norm() * inv.norm();
    if !(cond.is_finite() && cond < 1e12) {
        return None;
    }
    let c = &inv * aty;
    Some((
        CubicSpline {
            lo,
            hi,
            interior: interior.to_vec(),
            coef: c.iter().copied().collect(),
        },
        inv,
    ))
}
