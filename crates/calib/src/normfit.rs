//! Norm-criterion fit of a triad: ‖C·xᵢ − B‖ = targetᵢ (accelerometer eq. 6, gyroscope eq. 8).
//!
//! A norm-only criterion cannot see a rotation of the sensor frame, so the correction C = S⁻¹ is
//! parametrised as lower-triangular: the x sensing axis defines the frame's x axis, the y sensing
//! axis lies in the frame's x–y plane (the sensing-axis direction matrix N, S = diag(s)·Nᵀ, is
//! upper-triangular). Six entries of C plus three offsets: the paper's nine unknowns.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::lsq::{self, Loss, Residuals};
use crate::observability::{self, Observability};
use crate::stats::ResidualStats;
use crate::triad::Triad;

/// Parameter names (in terms of S = C⁻¹ and B), used in observability reports.
pub const PARAM_NAMES: [&str; 9] = [
    "S_xx (x scale)",
    "S_yx (x-y non-orthogonality)",
    "S_yy (y scale)",
    "S_zx (x-z non-orthogonality)",
    "S_zy (y-z non-orthogonality)",
    "S_zz (z scale)",
    "B_x (x offset)",
    "B_y (y offset)",
    "B_z (z offset)",
];
const TRI: [(usize, usize); 6] = [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)];

/// Result of a norm fit.
#[derive(Debug, Clone)]
pub struct NormFit {
    /// Fitted model, paper convention `measured = S (true + B)`.
    pub triad: Triad,
    /// Standard error of each entry of S (0 where S is structurally zero or the entry was fixed).
    pub s_std: Matrix3<f64>,
    /// Standard error of B.
    pub b_std: Vector3<f64>,
    /// Residual ‖corrected‖ − target per observation after the fit.
    pub residuals: Vec<f64>,
    /// Residual ‖measured‖ − target per observation before (identity model).
    pub residuals_before: Vec<f64>,
    /// Summary of `residuals`.
    pub after: ResidualStats,
    /// Summary of `residuals_before`.
    pub before: ResidualStats,
    /// Observability of the nine parameters; unobservable ones were held at nominal.
    pub observability: Observability,
    /// Names of the parameters held at nominal because the data cannot determine them.
    pub fixed: Vec<String>,
    /// Loss used.
    pub loss: Loss,
}

struct NormProblem<'a> {
    x: &'a [Vector3<f64>],
    t: &'a [f64],
}

fn unpack(p: &DVector<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let mut c = Matrix3::zeros();
    for (k, &(i, j)) in TRI.iter().enumerate() {
        c[(i, j)] = p[k];
    }
    (c, Vector3::new(p[6], p[7], p[8]))
}

impl Residuals for NormProblem<'_> {
    fn len(&self) -> usize {
        self.x.len()
    }
    fn eval(&self, p: &DVector<f64>, r: &mut DVector<f64>, mut jac: Option<&mut DMatrix<f64>>) {
        let (c, b) = unpack(p);
        for (i, x) in self.x.iter().enumerate() {
            let u = c * x - b;
            let n = u.norm().max(f64::MIN_POSITIVE);
            r[i] = n - self.t[i];
            if let Some(j) = jac.as_deref_mut() {
                for (k, &(a, col)) in TRI.iter().enumerate() {
                    j[(i, k)] = u[a] * x[col] / n;
                }
                for a in 0..3 {
                    j[(i, 6 + a)] = -u[a] / n;
                }
            }
        }
    }
}

fn nominal() -> DVector<f64> {
    DVector::from_row_slice(&[1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
}

/// Fits the nine-parameter model to observations `x` (e.g. static-pose means) whose true norm is
/// `targets[i]`. Parameters the data cannot determine are detected from the Jacobian, held at their
/// nominal value (unit scale, no coupling, no offset) and named in the result.
pub fn fit(x: &[[f64; 3]], targets: &[f64], loss: Loss) -> Result<NormFit> {
    if x.len() != targets.len() {
        return Err(Error::Invalid(
            "observations and targets differ in length".into(),
        ));
    }
    crate::error::check_finite("observations", x)?;
    if let Some(i) = targets.iter().position(|t| !t.is_finite() || *t < 0.0) {
        return Err(Error::NonFinite {
            what: "reference norms",
            index: i,
        });
    }
    let xs: Vec<Vector3<f64>> = x.iter().map(|v| Vector3::from(*v)).collect();
    let prob = NormProblem { x: &xs, t: targets };
    let (sol, obs, fixed) = observability::solve_observable(&prob, &nominal(), &PARAM_NAMES, loss)?;

    let (c, b) = unpack(&sol.params);
    let triad = Triad::from_correction(&c, b)
        .ok_or_else(|| Error::Degenerate("fitted correction matrix is singular".into()))?;
    // Propagate the covariance of (C, B) to (S, B), S = C⁻¹.
    let to_paper = |p: &DVector<f64>| {
        let (c, b) = unpack(p);
        let s = c.try_inverse().unwrap_or_else(Matrix3::zeros);
        let mut v: Vec<f64> = TRI.iter().map(|&(i, j)| s[(i, j)]).collect();
        v.extend(b.iter());
        DVector::from_vec(v)
    };
    let jp = lsq::numeric_jacobian(to_paper, &sol.params);
    let cov = &jp * &sol.covariance * jp.transpose();
    let mut s_std = Matrix3::zeros();
    for (k, &(i, j)) in TRI.iter().enumerate() {
        s_std[(i, j)] = cov[(k, k)].max(0.0).sqrt();
    }
    let b_std = Vector3::new(cov[(6, 6)], cov[(7, 7)], cov[(8, 8)]).map(|v| v.max(0.0).sqrt());
    let residuals: Vec<f64> = sol.residuals.iter().copied().collect();
    let residuals_before: Vec<f64> = xs.iter().zip(targets).map(|(x, t)| x.norm() - t).collect();
    Ok(NormFit {
        triad,
        s_std,
        b_std,
        after: ResidualStats::of(residuals.iter().copied()),
        before: ResidualStats::of(residuals_before.iter().copied()),
        residuals,
        residuals_before,
        observability: obs,
        fixed,
        loss,
    })
}

/// Leave-one-out RMS of the norm residual: each observation predicted by a fit to all others
/// (the honest out-of-sample figure; in-sample residuals flatter a 9-parameter fit on few poses).
pub fn leave_one_out_rms(x: &[[f64; 3]], targets: &[f64], loss: Loss) -> Result<f64> {
    let mut s2 = 0.0;
    for i in 0..x.len() {
        let xi: Vec<[f64; 3]> = x
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != i)
            .map(|(_, v)| *v)
            .collect();
        let ti: Vec<f64> = targets
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != i)
            .map(|(_, v)| *v)
            .collect();
        let f = fit(&xi, &ti, loss)?;
        let c = f.triad.correction().unwrap_or_else(Matrix3::identity);
        let r = (c * Vector3::from(x[i]) - f.triad.b).norm() - targets[i];
        s2 += r * r;
    }
    Ok((s2 / x.len().max(1) as f64).sqrt())
}
