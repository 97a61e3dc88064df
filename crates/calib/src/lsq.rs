//! Robust nonlinear least squares: Levenberg–Marquardt inside iteratively reweighted least squares
//! (IRLS), with standard errors from the Jacobian and the residual scale.
//!
//! Hand-written rather than taken from a crate because the problems are tiny (≤ 12 parameters,
//! ≤ a few hundred residuals), need a mask of fixed parameters (unobservable ones are held at
//! their nominal value) and the M-estimator sandwich covariance, which the available LM crates
//! do not provide.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Loss applied to the residuals. `Huber` is the default: quadratic for ordinary residuals, linear
/// for outliers (a bumped static pose), so one bad pose cannot pull the fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Loss {
    /// Ordinary least squares (imu_tk, ArduPilot).
    L2,
    /// Huber loss, threshold 1.345 robust standard deviations (95 % efficiency on Gaussian noise).
    #[default]
    Huber,
    /// Cauchy loss, threshold 2.385 robust standard deviations (redescending: outliers get ~0 weight).
    Cauchy,
    /// Sum of absolute residuals: the paper's criterion, eqs. (6) and (8).
    L1,
}

impl Loss {
    /// Parses `l2`, `huber`, `cauchy`, `l1`.
    pub fn parse(s: &str) -> Option<Loss> {
        match s.to_ascii_lowercase().as_str() {
            "l2" => Some(Loss::L2),
            "huber" => Some(Loss::Huber),
            "cauchy" => Some(Loss::Cauchy),
            "l1" => Some(Loss::L1),
            _ => None,
        }
    }

    /// Name as written in calibration files.
    pub fn name(self) -> &'static str {
        match self {
            Loss::L2 => "l2",
            Loss::Huber => "huber",
            Loss::Cauchy => "cauchy",
            Loss::L1 => "l1",
        }
    }

    /// IRLS weight ψ(u)/u for the standardised residual u = r / scale.
    fn weight(self, u: f64) -> f64 {
        let a = u.abs();
        match self {
            Loss::L2 => 1.0,
            Loss::Huber => {
                if a <= HUBER_K {
                    1.0
                } else {
                    HUBER_K / a
                }
            }
            Loss::Cauchy => 1.0 / (1.0 + (u / CAUCHY_K).powi(2)),
            // 1/|u| clamped: the clamp bounds the weight of residuals that are already ~0.
            Loss::L1 => 1.0 / a.max(1e-3),
        }
    }

    /// ψ(u) and ψ'(u) for the sandwich covariance.
    fn psi(self, u: f64) -> (f64, f64) {
        match self {
            Loss::L2 => (u, 1.0),
            Loss::Huber => {
                if u.abs() <= HUBER_K {
                    (u, 1.0)
                } else {
                    (HUBER_K * u.signum(), 0.0)
                }
            }
            Loss::Cauchy => {
                let q = (u / CAUCHY_K).powi(2);
                (u / (1.0 + q), (1.0 - q) / (1.0 + q).powi(2))
            }
            Loss::L1 => (u.signum(), 0.0),
        }
    }
}

const HUBER_K: f64 = 1.345;
const CAUCHY_K: f64 = 2.385;

/// A residual function r(p) of a least-squares problem.
pub trait Residuals {
    /// Number of residuals.
    fn len(&self) -> usize;
    /// True if there are no residuals.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Writes r(p) into `r` and, when asked, ∂r/∂p into `jac` (len × params).
    fn eval(&self, p: &DVector<f64>, r: &mut DVector<f64>, jac: Option<&mut DMatrix<f64>>);
}

/// Result of [`solve`].
#[derive(Debug, Clone)]
pub struct Solution {
    /// Parameters at the optimum (fixed ones at their initial value).
    pub params: DVector<f64>,
    /// Residuals at the optimum.
    pub residuals: DVector<f64>,
    /// Final IRLS weights (1 for L2).
    pub weights: DVector<f64>,
    /// Jacobian at the optimum (all parameters, unweighted).
    pub jacobian: DMatrix<f64>,
    /// Covariance of the parameters (rows/columns of fixed parameters are zero).
    pub covariance: DMatrix<f64>,
    /// Robust residual scale (Gaussian-consistent standard deviation of one residual).
    pub scale: f64,
    /// LM iterations used in total.
    pub iterations: usize,
}

impl Solution {
    /// Standard error of every parameter (0 for fixed ones).
    pub fn std_errors(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.params.len(),
            (0..self.params.len()).map(|i| self.covariance[(i, i)].max(0.0).sqrt()),
        )
    }
}

/// Median absolute deviation about zero, scaled to a Gaussian standard deviation.
pub fn robust_scale(r: &DVector<f64>) -> f64 {
    let mut a: Vec<f64> = r.iter().map(|v| v.abs()).collect();
    let n = a.len();
    if n == 0 {
        return 0.0;
    }
    // Selection instead of a sort: O(n), this runs on a million magnetometer residuals.
    let (_, hi, _) = a.select_nth_unstable_by(n / 2, f64::total_cmp);
    let hi = *hi;
    let med = if n % 2 == 1 {
        hi
    } else {
        let lo = a[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    };
    1.4826 * med
}

/// Minimises Σ ρ(rᵢ(p)) over the parameters with `free[i] == true`, starting from `p0`.
///
/// First an L2 solve (the starting point may be far off, so a robust scale would be meaningless),
/// then IRLS rounds with the weights of `loss` until the parameters settle.
pub fn solve(
    model: &impl Residuals,
    p0: DVector<f64>,
    free: &[bool],
    loss: Loss,
) -> Result<Solution> {
    let m = model.len();
    let np = p0.len();
    let idx: Vec<usize> = (0..np)
        .filter(|&i| free.get(i).copied().unwrap_or(true))
        .collect();
    let nf = idx.len();
    if m <= nf {
        return Err(Error::TooFew {
            what: "residuals for the free parameters",
            found: m,
            need: nf + 1,
        });
    }
    let mut p = p0;
    let mut w = DVector::from_element(m, 1.0);
    let mut iterations = lm(model, &mut p, &idx, &w)?;
    let mut r = DVector::zeros(m);
    if loss != Loss::L2 {
        for _round in 0..50 {
            model.eval(&p, &mut r, None);
            let scale = robust_scale(&r).max(f64::MIN_POSITIVE);
            for i in 0..m {
                w[i] = loss.weight(r[i] / scale);
            }
            let before = p.clone();
            iterations += lm(model, &mut p, &idx, &w)?;
            let step = (&p - &before).norm();
            if step <= 1e-10 * (1.0 + p.norm()) {
                break;
            }
        }
    }
    let mut jac = DMatrix::zeros(m, np);
    model.eval(&p, &mut r, Some(&mut jac));
    if !r.iter().all(|v| v.is_finite()) || !p.iter().all(|v| v.is_finite()) {
        return Err(Error::Solver("non-finite residuals at the solution".into()));
    }
    let scale = final_scale(&r, nf, loss);
    let covariance = covariance(&jac, &r, &idx, loss, scale);
    Ok(Solution {
        params: p,
        residuals: r,
        weights: w,
        jacobian: jac,
        covariance,
        scale,
        iterations,
    })
}

/// Residual scale for the covariance. An L1 fit interpolates as many residuals as it has
/// parameters, so with few observations the MAD collapses towards 0; the residual RMS over the
/// degrees of freedom is then the better (and larger) estimate.
fn final_scale(r: &DVector<f64>, nf: usize, loss: Loss) -> f64 {
    let dof = r.len().saturating_sub(nf).max(1) as f64;
    let rms = (r.norm_squared() / dof).sqrt();
    match loss {
        Loss::L2 => rms,
        Loss::L1 => robust_scale(r).max(rms),
        _ => robust_scale(r),
    }
}

/// M-estimator sandwich covariance s² · [Σψ²/(m−p)] / [mean ψ']² · (JᵀJ)⁻¹ (Huber 1981, §7.6);
/// reduces to σ̂²(JᵀJ)⁻¹ for L2. For L1, ψ' is a delta function, so the Gaussian-consistent
/// asymptotic LAD variance (π/2)·s² is used instead.
fn covariance(
    jac: &DMatrix<f64>,
    r: &DVector<f64>,
    idx: &[usize],
    loss: Loss,
    scale: f64,
) -> DMatrix<f64> {
    let np = jac.ncols();
    let nf = idx.len();
    let jf = jac.select_columns(idx);
    let jtj = jf.transpose() * &jf;
    let mut out = DMatrix::zeros(np, np);
    let Some(inv) = jtj.try_inverse() else {
        return out;
    };
    let factor = covariance_factor(r, nf, loss, scale);
    for (a, &ia) in idx.iter().enumerate() {
        for (b, &ib) in idx.iter().enumerate() {
            out[(ia, ib)] = factor * inv[(a, b)];
        }
    }
    out
}

/// Covariance of all parameters of `model` at `p` for residuals scaled by `scale` (see [`solve`]).
pub fn covariance_at(model: &impl Residuals, p: &DVector<f64>, loss: Loss) -> (DMatrix<f64>, f64) {
    let m = model.len();
    let mut r = DVector::zeros(m);
    let mut jac = DMatrix::zeros(m, p.len());
    model.eval(p, &mut r, Some(&mut jac));
    let idx: Vec<usize> = (0..p.len()).collect();
    let scale = final_scale(&r, p.len(), loss);
    if m <= p.len() {
        return (DMatrix::zeros(p.len(), p.len()), scale);
    }
    (covariance(&jac, &r, &idx, loss, scale), scale)
}

/// The factor f with covariance = f · (JᵀJ)⁻¹ (see [`solve`]) for residuals `r` of a fit with
/// `nf` free parameters and robust scale `scale`.
pub fn covariance_factor(r: &DVector<f64>, nf: usize, loss: Loss, scale: f64) -> f64 {
    let m = r.len();
    let dof = m.saturating_sub(nf).max(1) as f64;
    match loss {
        Loss::L2 => r.norm_squared() / dof,
        Loss::L1 => std::f64::consts::FRAC_PI_2 * scale * scale,
        _ => {
            if scale <= 0.0 {
                return 0.0;
            }
            let (mut s2, mut d) = (0.0, 0.0);
            for v in r.iter() {
                let (psi, dpsi) = loss.psi(v / scale);
                s2 += psi * psi;
                d += dpsi;
            }
            let d = d / m as f64;
            if d <= 0.0 {
                0.0
            } else {
                scale * scale * s2 / dof / (d * d)
            }
        }
    }
}

/// Public form of the residual scale used for covariances.
pub fn scale_for(r: &DVector<f64>, nf: usize, loss: Loss) -> f64 {
    final_scale(r, nf, loss)
}

/// Levenberg–Marquardt on Σ wᵢ rᵢ² over the parameters `idx`. Returns the iteration count.
fn lm(
    model: &impl Residuals,
    p: &mut DVector<f64>,
    idx: &[usize],
    w: &DVector<f64>,
) -> Result<usize> {
    let m = model.len();
    let np = p.len();
    let mut r = DVector::zeros(m);
    let mut jac = DMatrix::zeros(m, np);
    let cost = |r: &DVector<f64>| r.iter().zip(w.iter()).map(|(a, b)| b * a * a).sum::<f64>();
    model.eval(p, &mut r, Some(&mut jac));
    let mut c = cost(&r);
    if !c.is_finite() {
        return Err(Error::Solver(
            "non-finite residuals at the starting point".into(),
        ));
    }
    let mut lambda = 1e-3;
    let mut trial_r = DVector::zeros(m);
    for it in 0..200 {
        let jf = jac.select_columns(idx);
        let mut jw = jf.clone();
        for i in 0..m {
            let s = w[i];
            jw.row_mut(i).scale_mut(s);
        }
        let h = jf.transpose() * &jw;
        let g = jw.transpose() * &r;
        if g.amax() <= 1e-15 * (1.0 + c) {
            return Ok(it);
        }
        let mut improved = false;
        for _ in 0..30 {
            let mut a = h.clone();
            for k in 0..idx.len() {
                a[(k, k)] += lambda * h[(k, k)].max(1e-12);
            }
            let Some(chol) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let delta = chol.solve(&(-&g));
            let mut trial = p.clone();
            for (k, &i) in idx.iter().enumerate() {
                trial[i] += delta[k];
            }
            model.eval(&trial, &mut trial_r, None);
            let tc = cost(&trial_r);
            if tc.is_finite() && tc <= c {
                let rel = (c - tc) / c.max(f64::MIN_POSITIVE);
                let small = delta.norm() <= 1e-12 * (1.0 + p.norm());
                *p = trial;
                c = tc;
                lambda = (lambda * 0.3).max(1e-12);
                improved = true;
                if rel < 1e-14 || small {
                    return Ok(it + 1);
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            return Ok(it);
        }
        model.eval(p, &mut r, Some(&mut jac));
    }
    Ok(200)
}

/// Central-difference Jacobian of `f` at `p` (for propagating covariances through re-parametrisations).
pub fn numeric_jacobian(
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
    p: &DVector<f64>,
) -> DMatrix<f64> {
    let y0 = f(p);
    let mut j = DMatrix::zeros(y0.len(), p.len());
    for k in 0..p.len() {
        let h = 1e-6 * (1.0 + p[k].abs());
        let mut a = p.clone();
        a[k] += h;
        let mut b = p.clone();
        b[k] -= h;
        let d = (f(&a) - f(&b)) / (2.0 * h);
        j.set_column(k, &d);
    }
    j
}
