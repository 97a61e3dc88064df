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
    /// Where the standard errors come from.
    pub error_basis: ErrorBasis,
}

/// Where the standard errors of a [`NormFit`] come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ErrorBasis {
    /// The scatter of the fit's own residuals. It has only m − 9 degrees of freedom (3 for the
    /// paper's 12 poses), so the standard errors themselves are uncertain by a factor of ~2 and
    /// (estimate − truth)/SE follows a t-distribution with m − 9 degrees of freedom.
    Residuals,
    /// The measured noise of each observation (batch means inside each static pose, see
    /// [`crate::detect::interval_mean_covariance`]) plus a between-observation excess variance that
    /// the within-pose scatter cannot see (bias drift from pose to pose, estimated from the
    /// residuals by the method of moments; 0 when the residuals are consistent with the noise).
    ObservationNoise {
        /// Excess variance of one norm residual, (unit of the target)².
        excess_var: f64,
    },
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
    fit_impl(x, targets, loss, None)
}

/// As [`fit`], with the standard errors from the known noise covariance of each observation
/// (`noise[i]`, (unit of x)², e.g. of a pose mean) instead of the residual scatter; see
/// [`ErrorBasis::ObservationNoise`]. The estimate itself is the same as [`fit`]'s. With
/// `Loss::L1` the errors stay residual-based (see the note in the source).
pub fn fit_with_noise(
    x: &[[f64; 3]],
    targets: &[f64],
    loss: Loss,
    noise: &[Matrix3<f64>],
) -> Result<NormFit> {
    if noise.len() != x.len() {
        return Err(Error::Invalid(
            "observations and noise covariances differ in length".into(),
        ));
    }
    if noise.iter().any(|c| !c.iter().all(|v| v.is_finite())) {
        return Err(Error::Invalid("noise covariances must be finite".into()));
    }
    fit_impl(x, targets, loss, Some(noise))
}

/// Which of the nine parameters observations `x` (e.g. the static-pose means captured so far,
/// nominal scale) can determine, judged at the nominal model (unit scale, no coupling, no
/// offset) with true norms `targets`. Unlike [`fit`] it takes any number of observations (a fit
/// needs ten), so that a calibration in progress can say what its next poses must excite.
pub fn observability_at_nominal(x: &[[f64; 3]], targets: &[f64]) -> Result<Observability> {
    if x.len() != targets.len() {
        return Err(Error::Invalid(
            "observations and targets differ in length".into(),
        ));
    }
    crate::error::check_finite("observations", x)?;
    let xs: Vec<Vector3<f64>> = x.iter().map(|v| Vector3::from(*v)).collect();
    let prob = NormProblem { x: &xs, t: targets };
    // Rows past the observations stay zero: with fewer observations than parameters the
    // missing directions show as zero singular values.
    let mut jac = DMatrix::zeros(xs.len().max(PARAM_NAMES.len()), PARAM_NAMES.len());
    let mut r = DVector::zeros(xs.len());
    prob.eval(&nominal(), &mut r, Some(&mut jac));
    Ok(observability::analyse(
        &jac,
        &PARAM_NAMES,
        &[true; PARAM_NAMES.len()],
    ))
}

fn fit_impl(
    x: &[[f64; 3]],
    targets: &[f64],
    loss: Loss,
    noise: Option<&[Matrix3<f64>]>,
) -> Result<NormFit> {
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
    let free: Vec<usize> = (0..PARAM_NAMES.len())
        .filter(|&k| !fixed.iter().any(|f| f == PARAM_NAMES[k]))
        .collect();
    let (cov_c, error_basis) = match noise {
        None => (sol.covariance.clone(), ErrorBasis::Residuals),
        // An L1 fit interpolates as many observations as it has parameters; neither the
        // fixed-weight sandwich nor the asymptotic LAD formula is right for it on a dozen poses
        // (they overstate it 1.25–1.4× in tests), so it keeps the residual-based errors.
        Some(_) if loss == Loss::L1 => (sol.covariance.clone(), ErrorBasis::Residuals),
        Some(noise) => {
            let (cov, excess_var) = noise_covariance(&xs, &sol, &free, noise);
            (cov, ErrorBasis::ObservationNoise { excess_var })
        }
    };
    let jp = lsq::numeric_jacobian(to_paper, &sol.params);
    let cov = &jp * &cov_c * jp.transpose();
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
        error_basis,
    })
}

/// Covariance of the (C, B) parameters from the noise of each observation, and the excess
/// variance τ² of one residual beyond it.
///
/// Residual i has variance Ωᵢ + τ², Ωᵢ = uᵢᵀ C Σᵢ Cᵀ uᵢ (uᵢ the unit corrected vector: only noise
/// along it changes the norm). τ² by the method of moments on the (IRLS-weighted) residuals:
/// E[Σ wᵢ rᵢ²] = Σ wᵢ (Ωᵢ + τ²)(1 − hᵢᵢ), h the hat matrix, clipped at 0. The covariance is the
/// sandwich of weighted least squares with the final IRLS weights held fixed: exact for L2, and
/// for Huber/Cauchy while no residual is down-weighted (on a dozen poses a Huber fit often
/// interpolates most of them; the sandwich then still gives the right spread in tests).
fn noise_covariance(
    xs: &[Vector3<f64>],
    sol: &lsq::Solution,
    free: &[usize],
    noise: &[Matrix3<f64>],
) -> (DMatrix<f64>, f64) {
    let np = sol.params.len();
    let m = xs.len();
    let (c, b) = unpack(&sol.params);
    let omega: Vec<f64> = xs
        .iter()
        .zip(noise)
        .map(|(x, n)| {
            let u = (c * x - b).normalize();
            (u.transpose() * c * n * c.transpose() * u)[(0, 0)].max(0.0)
        })
        .collect();
    let jf = sol.jacobian.select_columns(free);
    let w: Vec<f64> = sol.weights.iter().copied().collect();
    let mut jw = jf.clone();
    for i in 0..m {
        jw.row_mut(i).scale_mut(w[i]);
    }
    let out = DMatrix::zeros(np, np);
    let Some(a_inv) = (jf.transpose() * &jw).try_inverse() else {
        return (out, 0.0);
    };
    let (mut lhs, mut rhs) = (0.0, 0.0);
    for i in 0..m {
        let h = w[i] * (jf.row(i) * &a_inv * jf.row(i).transpose())[(0, 0)];
        let r = sol.residuals[i];
        lhs += w[i] * r * r - w[i] * omega[i] * (1.0 - h);
        rhs += w[i] * (1.0 - h);
    }
    let tau2 = if rhs > 0.0 { (lhs / rhs).max(0.0) } else { 0.0 };
    // As Σ varᵢ gᵢgᵢᵀ with g = A⁻¹Jᵀw: positive semi-definite by construction, also when a robust
    // fit interpolates most observations and A is ill-conditioned.
    let g = &a_inv * jw.transpose();
    let mut gv = g.clone();
    for i in 0..m {
        gv.column_mut(i).scale_mut(omega[i] + tau2);
    }
    let cov_free = gv * g.transpose();
    let mut cov = out;
    for (a, &ia) in free.iter().enumerate() {
        for (b, &ib) in free.iter().enumerate() {
            cov[(ia, ib)] = cov_free[(a, b)];
        }
    }
    (cov, tau2)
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

#[cfg(test)]
mod tests {
    #[test]
    fn observability_at_nominal_names_what_the_poses_so_far_cannot_determine() {
        let g = 9.81;
        let faces: Vec<[f64; 3]> = (0..3)
            .flat_map(|a| {
                [1.0, -1.0].map(|s| {
                    let mut v = [0.0; 3];
                    v[a] = s * g;
                    v
                })
            })
            .collect();
        let t = |n: usize| vec![g; n];
        // One pose: almost nothing.
        let one = super::observability_at_nominal(&faces[..1], &t(1)).unwrap();
        assert!(one.unobservable.len() >= 5, "{one:?}");
        // The six faces: scales and offsets, but no coupling (each face excites one axis).
        let six = super::observability_at_nominal(&faces, &t(6)).unwrap();
        for name in &six.unobservable {
            assert!(name.contains("non-orthogonality"), "{six:?}");
        }
        assert!(!six.unobservable.is_empty());
        // With edges on a 45° block every parameter is determined.
        let h = g / 2f64.sqrt();
        let mut all = faces.clone();
        all.extend([
            [h, h, 0.0],
            [h, 0.0, h],
            [0.0, h, h],
            [-h, h, 0.0],
            [h, 0.0, -h],
            [0.0, -h, h],
        ]);
        let twelve = super::observability_at_nominal(&all, &t(12)).unwrap();
        assert!(twelve.unobservable.is_empty(), "{twelve:?}");
        assert!(super::observability_at_nominal(&all, &t(3)).is_err());
    }

    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    /// Poses in random directions, heteroscedastic noise (per pose and axis) plus an optional
    /// between-pose excess the given covariances do not contain.
    fn poses(
        r: &mut rand_chacha::ChaCha8Rng,
        s: &Matrix3<f64>,
        b: &Vector3<f64>,
        excess: f64,
    ) -> (Vec<[f64; 3]>, Vec<Matrix3<f64>>) {
        let mut x = Vec::new();
        let mut cov = Vec::new();
        for _ in 0..14 {
            let mut n = || r.sample::<f64, _>(StandardNormal);
            let d = Vector3::new(n(), n(), n()).normalize();
            let sd = Vector3::new(1e-3, 2e-3, 4e-3) * (0.5 + r.random::<f64>());
            let mut n = || r.sample::<f64, _>(StandardNormal);
            let e = Vector3::new(sd.x * n(), sd.y * n(), sd.z * n());
            let extra = d * excess * n();
            x.push((s * (d * 9.81 + b) + e + extra).into());
            cov.push(Matrix3::from_diagonal(&sd.component_mul(&sd)));
        }
        (x, cov)
    }

    fn z2(f: &NormFit, s: &Matrix3<f64>, b: &Vector3<f64>) -> Vec<f64> {
        let mut z: Vec<f64> = TRI
            .iter()
            .map(|&(i, j)| ((f.triad.s[(i, j)] - s[(i, j)]) / f.s_std[(i, j)]).powi(2))
            .collect();
        z.extend((0..3).map(|i| ((f.triad.b[i] - b[i]) / f.b_std[i]).powi(2)));
        z
    }

    /// With the noise of each pose known, z = (estimate − truth)/SE has unit variance even with
    /// 14 poses (5 residual degrees of freedom), for L2 and Huber, where the residual scatter
    /// alone would give a t-distribution with 5 degrees of freedom (mean z² 5/3).
    #[test]
    fn known_noise_gives_calibrated_errors() {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let s = Matrix3::new(1.01, 0.0, 0.0, 0.004, 0.98, 0.0, -0.006, 0.002, 1.02);
        let b = Vector3::new(0.05, -0.08, 0.12);
        let seeds = 300;
        for loss in [Loss::L2, Loss::Huber] {
            let mut all = Vec::new();
            for _ in 0..seeds {
                let (x, cov) = poses(&mut r, &s, &b, 0.0);
                let f = fit_with_noise(&x, &[9.81; 14], loss, &cov).unwrap();
                all.extend(z2(&f, &s, &b));
                assert!(matches!(f.error_basis, ErrorBasis::ObservationNoise { .. }));
            }
            let m = all.iter().sum::<f64>() / all.len() as f64;
            // The clipped moment estimate of the excess adds a little when the residuals happen
            // to be large, so the SE is slightly conservative: mean z² a bit below 1.
            assert!(
                m > 0.75 && m < 1.0 + 3.0 * (2.0 / seeds as f64).sqrt(),
                "{loss:?}: mean z² {m}"
            );
        }
    }

    /// A between-pose excess not in the supplied covariances (here larger than the pose noise) is
    /// found from the residuals and enters the standard errors. Resting on 5 residual degrees of
    /// freedom, z is then at best t-distributed with 5 degrees of freedom (mean z² 5/3); without
    /// the excess it would be ~7 (excess² + noise² over noise²).
    #[test]
    fn excess_between_poses_is_estimated() {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let s = Matrix3::identity();
        let b = Vector3::new(0.02, 0.03, -0.01);
        let (seeds, excess) = (300, 5e-3);
        let (mut all, mut tau2) = (Vec::new(), 0.0);
        for _ in 0..seeds {
            let (x, cov) = poses(&mut r, &s, &b, excess);
            let f = fit_with_noise(&x, &[9.81; 14], Loss::L2, &cov).unwrap();
            all.extend(z2(&f, &s, &b));
            if let ErrorBasis::ObservationNoise { excess_var } = f.error_basis {
                tau2 += excess_var;
            }
        }
        let m = all.iter().sum::<f64>() / all.len() as f64;
        let tau2 = tau2 / seeds as f64;
        assert!(
            (tau2.sqrt() / excess - 1.0).abs() < 0.25,
            "excess {} vs {excess}",
            tau2.sqrt()
        );
        assert!(m > 0.8 && m < 5.0 / 3.0 * 1.15, "mean z² {m}");
    }
}
