//! Gyroscope calibration: (a) rotation table (paper eqs. 7–8), with the reference rate vector or the
//! paper's scalar criterion; (b) without a table, imu_tk's method: integrate the gyroscope between
//! consecutive static poses and match the change of the calibrated gravity direction, which also
//! aligns the gyroscope frame to the accelerometer frame.
//!
//! Inputs are rates after the temperature-dependent bias was removed (see [`crate::temperature`]).

use nalgebra::{DMatrix, DVector, Matrix3, UnitQuaternion, Vector3};

use crate::detect::{self, Interval};
use crate::error::{Error, Result};
use crate::lsq::{self, Loss, Residuals};
use crate::normfit::{self, NormFit};
use crate::observability::{self, Observability};
use crate::stats::ResidualStats;
use crate::triad::Triad;

/// Names of the 12 parameters of the full model (correction C row-major, offset B).
pub const FULL_NAMES: [&str; 12] = [
    "C_xx", "C_xy", "C_xz", "C_yx", "C_yy", "C_yz", "C_zx", "C_zy", "C_zz", "B_x", "B_y", "B_z",
];

/// Result of a gyroscope fit with a full 3×3 S (rotation table with reference vector, or imu_tk).
#[derive(Debug, Clone)]
pub struct FullFit {
    /// Model `measured = S (true + B)`.
    pub triad: Triad,
    /// Standard errors of S.
    pub s_std: Matrix3<f64>,
    /// Standard errors of B.
    pub b_std: Vector3<f64>,
    /// Residuals after the fit (unit: rad/s for the table, rad for imu_tk's direction residuals).
    pub after: ResidualStats,
    /// The same residuals with the identity correction (bias removed for imu_tk).
    pub before: ResidualStats,
    /// Observability of the parameters; unobservable ones held at nominal.
    pub observability: Observability,
    /// Parameters held at nominal.
    pub fixed: Vec<String>,
    /// Per segment / transition error after the fit (table: ‖corrected − reference‖ rad/s;
    /// imu_tk: gravity-direction angle, rad).
    pub per_item_after: Vec<f64>,
    /// Same before.
    pub per_item_before: Vec<f64>,
}

/// Segments of constant reference rate: maximal runs of an identical reference vector lasting at
/// least `min_len` samples, trimmed by `trim` samples at both ends (table spin-up and settling).
pub fn reference_segments(reference: &[[f64; 3]], min_len: usize, trim: usize) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < reference.len() {
        let r = reference[i];
        if r.iter().any(|v| !v.is_finite()) {
            i += 1;
            continue;
        }
        let s = i;
        while i < reference.len() && reference[i] == r {
            i += 1;
        }
        if i - s >= min_len + 2 * trim {
            out.push(Interval {
                start: s + trim,
                end: i - trim,
            });
        }
    }
    out
}

struct TableProblem<'a> {
    x: &'a [Vector3<f64>],
    r: &'a [Vector3<f64>],
}

fn unpack_full(p: &DVector<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let c = Matrix3::from_row_slice(&p.as_slice()[0..9]);
    (c, Vector3::new(p[9], p[10], p[11]))
}

impl Residuals for TableProblem<'_> {
    fn len(&self) -> usize {
        3 * self.x.len()
    }
    fn eval(&self, p: &DVector<f64>, r: &mut DVector<f64>, mut jac: Option<&mut DMatrix<f64>>) {
        let (c, b) = unpack_full(p);
        for (i, x) in self.x.iter().enumerate() {
            let e = c * x - b - self.r[i];
            for a in 0..3 {
                r[3 * i + a] = e[a];
                if let Some(j) = jac.as_deref_mut() {
                    for k in 0..12 {
                        j[(3 * i + a, k)] = 0.0;
                    }
                    for col in 0..3 {
                        j[(3 * i + a, 3 * a + col)] = x[col];
                    }
                    j[(3 * i + a, 9 + a)] = -1.0;
                }
            }
        }
    }
}

fn nominal_full() -> DVector<f64> {
    let mut p = DVector::zeros(12);
    p[0] = 1.0;
    p[4] = 1.0;
    p[8] = 1.0;
    p
}

fn paper_std(
    sol: &lsq::Solution,
    bias_fixed_raw: Option<Vector3<f64>>,
) -> (Matrix3<f64>, Vector3<f64>) {
    // Map the 12 parameters (C, B) — or 9 (C) with B = C·raw bias — to (S, B).
    let f = |p: &DVector<f64>| {
        let c = Matrix3::from_row_slice(&p.as_slice()[0..9]);
        let b = match bias_fixed_raw {
            Some(m) => c * m,
            None => Vector3::new(p[9], p[10], p[11]),
        };
        let s = c.try_inverse().unwrap_or_else(Matrix3::zeros);
        let mut v: Vec<f64> = s.transpose().iter().copied().collect();
        v.extend(b.iter());
        DVector::from_vec(v)
    };
    let j = lsq::numeric_jacobian(f, &sol.params);
    let cov = &j * &sol.covariance * j.transpose();
    let mut s_std = Matrix3::zeros();
    for i in 0..3 {
        for k in 0..3 {
            s_std[(i, k)] = cov[(3 * i + k, 3 * i + k)].max(0.0).sqrt();
        }
    }
    let b_std = Vector3::new(cov[(9, 9)], cov[(10, 10)], cov[(11, 11)]).map(|v| v.max(0.0).sqrt());
    (s_std, b_std)
}

/// Covariance of the table fit with one residual scale per output axis. Residual component a
/// depends only on row a of C and on B_a, so the problem is three separate regressions; the three
/// gyro axes have different noise (Table IV), and one pooled scale would make the standard errors
/// of the noisiest axis too small and of the quietest too large.
fn per_axis_covariance(sol: &lsq::Solution, fixed: &[String], loss: Loss) -> DMatrix<f64> {
    let mut cov = DMatrix::zeros(12, 12);
    let m = sol.residuals.len() / 3;
    for a in 0..3 {
        let idx: Vec<usize> = [3 * a, 3 * a + 1, 3 * a + 2, 9 + a]
            .into_iter()
            .filter(|&k| !fixed.iter().any(|f| f == FULL_NAMES[k]))
            .collect();
        let rows: Vec<usize> = (0..m).map(|i| 3 * i + a).collect();
        let r = sol.residuals.select_rows(&rows);
        let j = sol.jacobian.select_rows(&rows).select_columns(&idx);
        let Some(inv) = (j.transpose() * &j).try_inverse() else {
            continue;
        };
        let scale = lsq::scale_for(&r, idx.len(), loss);
        let factor = lsq::covariance_factor(&r, idx.len(), loss, scale);
        for (p, &ip) in idx.iter().enumerate() {
            for (q, &iq) in idx.iter().enumerate() {
                cov[(ip, iq)] = factor * inv[(p, q)];
            }
        }
    }
    cov
}

type ErrFn<'a> = dyn Fn(&Vector3<f64>, &Vector3<f64>) -> Vector3<f64> + 'a;

/// Rotation-table fit with the reference rate vector (in the IMU mount frame) per segment:
/// C·Ω̄ᵢ − B = ω_refᵢ, full 3×3 C (scale, misalignment and mount rotation) and B: 12 parameters.
/// `means[i]` is the mean measured rate of segment i, rad/s.
pub fn fit_table_vector(means: &[[f64; 3]], reference: &[[f64; 3]], loss: Loss) -> Result<FullFit> {
    if means.len() != reference.len() {
        return Err(Error::Invalid(
            "segment means and references differ in length".into(),
        ));
    }
    if means.len() < 6 {
        return Err(Error::TooFew {
            what: "rate segments",
            found: means.len(),
            need: 6,
        });
    }
    crate::error::check_finite("gyroscope segment means", means)?;
    crate::error::check_finite("reference rates", reference)?;
    let x: Vec<Vector3<f64>> = means.iter().map(|v| Vector3::from(*v)).collect();
    let r: Vec<Vector3<f64>> = reference.iter().map(|v| Vector3::from(*v)).collect();
    let prob = TableProblem { x: &x, r: &r };
    let nom = nominal_full();
    let (sol, obs, fixed) = observability::solve_observable(&prob, &nom, &FULL_NAMES, loss)?;
    let (c, b) = unpack_full(&sol.params);
    let triad = Triad::from_correction(&c, b)
        .ok_or_else(|| Error::Degenerate("singular gyro correction".into()))?;
    let sol = lsq::Solution {
        covariance: per_axis_covariance(&sol, &fixed, loss),
        ..sol
    };
    let (s_std, b_std) = paper_std(&sol, None);
    let per_after: Vec<f64> = x
        .iter()
        .zip(&r)
        .map(|(x, r)| (c * x - b - r).norm())
        .collect();
    let per_before: Vec<f64> = x.iter().zip(&r).map(|(x, r)| (x - r).norm()).collect();
    let comp = |f: &ErrFn| {
        ResidualStats::of(x.iter().zip(&r).flat_map(|(x, r)| {
            let e = f(x, r);
            [e[0], e[1], e[2]]
        }))
    };
    Ok(FullFit {
        triad,
        s_std,
        b_std,
        after: comp(&|x, r| c * x - b - r),
        before: comp(&|x, r| x - r),
        observability: obs,
        fixed,
        per_item_after: per_after,
        per_item_before: per_before,
    })
}

/// Rotation-table fit with only the table's rate magnitude per segment (paper eq. 8): the norm
/// criterion, so S is lower-triangular like the accelerometer's (nine parameters).
pub fn fit_table_scalar(means: &[[f64; 3]], rate_abs: &[f64], loss: Loss) -> Result<NormFit> {
    if means.len() < 12 {
        return Err(Error::TooFew {
            what: "rate segments",
            found: means.len(),
            need: 12,
        });
    }
    normfit::fit(means, rate_abs, loss)
}

/// One transition between consecutive static poses.
struct Transition {
    /// Gravity direction (unit, calibrated accelerometer) at the pose before and after.
    g0: Vector3<f64>,
    g1: Vector3<f64>,
    /// Raw rates (bias removed) and time steps of the samples between the poses.
    w: Vec<Vector3<f64>>,
    dt: Vec<f64>,
}

struct ImuTkProblem {
    tr: Vec<Transition>,
}

impl ImuTkProblem {
    fn rotation(tr: &Transition, c: &Matrix3<f64>) -> UnitQuaternion<f64> {
        // Exponential-map integration of the midpoint rate (second order, like RK4 with a linearly
        // interpolated rate): q ← q ⊗ exp(ω̄ dt).
        let mut q = UnitQuaternion::identity();
        for k in 0..tr.dt.len() {
            let wm = c * (0.5 * (tr.w[k] + tr.w[k + 1]));
            q *= UnitQuaternion::from_scaled_axis(wm * tr.dt[k]);
        }
        q
    }
    fn residual(&self, p: &DVector<f64>, out: &mut DVector<f64>) {
        let c = Matrix3::from_row_slice(p.as_slice());
        for (i, tr) in self.tr.iter().enumerate() {
            let q = Self::rotation(tr, &c);
            let e = q.inverse_transform_vector(&tr.g0) - tr.g1;
            for a in 0..3 {
                out[3 * i + a] = e[a];
            }
        }
    }
}

impl Residuals for ImuTkProblem {
    fn len(&self) -> usize {
        3 * self.tr.len()
    }
    fn eval(&self, p: &DVector<f64>, r: &mut DVector<f64>, jac: Option<&mut DMatrix<f64>>) {
        self.residual(p, r);
        if let Some(j) = jac {
            let mut a = DVector::zeros(r.len());
            let mut b = DVector::zeros(r.len());
            for k in 0..p.len() {
                let h = 1e-6;
                let mut pp = p.clone();
                pp[k] += h;
                self.residual(&pp, &mut a);
                pp[k] -= 2.0 * h;
                self.residual(&pp, &mut b);
                j.set_column(k, &((&a - &b) / (2.0 * h)));
            }
        }
    }
}

fn transitions(
    gyro: &[[f64; 3]],
    t: &[f64],
    acc_cal: &[[f64; 3]],
    intervals: &[Interval],
    bias: &Vector3<f64>,
) -> Result<Vec<Transition>> {
    let gdir: Vec<Vector3<f64>> = intervals
        .iter()
        .map(|iv| Vector3::from(detect::interval_mean(acc_cal, iv)).normalize())
        .collect();
    let mut tr = Vec::new();
    for k in 0..intervals.len().saturating_sub(1) {
        let (a, b) = (intervals[k].end.saturating_sub(1), intervals[k + 1].start);
        if b <= a + 1 || b >= gyro.len() {
            continue;
        }
        let w: Vec<Vector3<f64>> = (a..=b).map(|i| Vector3::from(gyro[i]) - bias).collect();
        let dt: Vec<f64> = (a..b).map(|i| t[i + 1] - t[i]).collect();
        if dt.iter().any(|d| *d < 0.0) {
            return Err(Error::Invalid(format!(
                "time goes backwards near sample {a}"
            )));
        }
        tr.push(Transition {
            g0: gdir[k],
            g1: gdir[k + 1],
            w,
            dt,
        });
    }
    Ok(tr)
}

/// Gravity-direction error (rad) of every transition between consecutive static poses for a given
/// gyro correction `true = c · (raw − bias_raw)`: the angle between the calibrated gravity
/// direction after the transition and the direction before it rotated by the integrated gyro.
/// This is the metric of imu_tk's gyro calibration.
pub fn transition_angles(
    gyro: &[[f64; 3]],
    t: &[f64],
    acc_cal: &[[f64; 3]],
    intervals: &[Interval],
    c: &Matrix3<f64>,
    bias_raw: &Vector3<f64>,
) -> Result<Vec<f64>> {
    let tr = transitions(gyro, t, acc_cal, intervals, bias_raw)?;
    Ok(tr
        .iter()
        .map(|tr| {
            ImuTkProblem::rotation(tr, c)
                .inverse_transform_vector(&tr.g0)
                .angle(&tr.g1)
        })
        .collect())
}

/// imu_tk-style calibration without a rotation table.
///
/// `gyro` rad/s (temperature bias removed), `t` s, `acc_cal` the *calibrated* accelerometer
/// (m/s²), `intervals` the static poses in time order. The static bias is the mean rate over all
/// static intervals; C (full 3×3) is fitted so that the integrated rotation between consecutive
/// poses maps the gravity direction of one pose onto the next.
pub fn fit_imu_tk(
    gyro: &[[f64; 3]],
    t: &[f64],
    acc_cal: &[[f64; 3]],
    intervals: &[Interval],
    loss: Loss,
) -> Result<FullFit> {
    let n = gyro.len();
    if t.len() != n || acc_cal.len() != n {
        return Err(Error::Invalid(
            "gyro, time and accelerometer columns differ in length".into(),
        ));
    }
    crate::error::check_finite("gyroscope", gyro)?;
    if let Some(i) = t.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: "time",
            index: i,
        });
    }
    if intervals.len() < 5 {
        return Err(Error::TooFew {
            what: "static poses (for 9 gyro parameters)",
            found: intervals.len(),
            need: 5,
        });
    }
    let mut bias = Vector3::zeros();
    let mut cnt = 0usize;
    for iv in intervals {
        for s in &gyro[iv.start..iv.end] {
            bias += Vector3::from(*s);
        }
        cnt += iv.len();
    }
    bias /= cnt.max(1) as f64;
    let tr = transitions(gyro, t, acc_cal, intervals, &bias)?;
    if tr.len() < 4 {
        return Err(Error::TooFew {
            what: "transitions between static poses",
            found: tr.len(),
            need: 4,
        });
    }
    let prob = ImuTkProblem { tr };
    let nom = DVector::from_row_slice(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let names = &FULL_NAMES[..9];
    let (sol, obs, fixed) = observability::solve_observable(&prob, &nom, names, loss)?;
    let c = Matrix3::from_row_slice(sol.params.as_slice());
    let triad = Triad::from_correction(&c, c * bias)
        .ok_or_else(|| Error::Degenerate("singular gyro correction".into()))?;
    let angle = |p: &DVector<f64>| -> Vec<f64> {
        let c = Matrix3::from_row_slice(p.as_slice());
        prob.tr
            .iter()
            .map(|tr| {
                let g = ImuTkProblem::rotation(tr, &c).inverse_transform_vector(&tr.g0);
                g.angle(&tr.g1)
            })
            .collect()
    };
    let per_after = angle(&sol.params);
    let per_before = angle(&nom);
    let mut p12 = DVector::zeros(12);
    p12.rows_mut(0, 9).copy_from(&sol.params);
    let sol12 = lsq::Solution {
        params: p12,
        covariance: {
            let mut cv = DMatrix::zeros(12, 12);
            cv.view_mut((0, 0), (9, 9)).copy_from(&sol.covariance);
            cv
        },
        ..sol.clone()
    };
    let (s_std, b_std) = paper_std(&sol12, Some(bias));
    Ok(FullFit {
        triad,
        s_std,
        b_std,
        after: ResidualStats::of(per_after.iter().copied()),
        before: ResidualStats::of(per_before.iter().copied()),
        observability: obs,
        fixed,
        per_item_after: per_after,
        per_item_before: per_before,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// Axes with 10× different noise: each output axis's parameters get their own scale, so z is
    /// calibrated per row (with one pooled scale, row x would be ~1.65× too confident and row z
    /// ~6× too cautious). 27 segments − 4 parameters per row: t with 23 degrees of freedom,
    /// mean z² 23/21; 200 seeds × 4 parameters, bounds ±3·√(2/200) around it.
    #[test]
    fn table_errors_use_one_scale_per_axis() {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let s = Matrix3::new(1.02, 0.01, -0.004, 0.003, 0.97, 0.008, -0.006, 0.002, 1.01);
        let b = Vector3::new(0.01, -0.02, 0.005);
        let sigma = [1e-3, 3e-4, 1e-4];
        let seeds = 200;
        let mut z2 = [0.0; 3];
        for _ in 0..seeds {
            let mut means = Vec::new();
            let mut refs = Vec::new();
            for axis in 0..3 {
                for k in -4..=4 {
                    let mut w = Vector3::zeros();
                    w[axis] = f64::from(k) * 1.75;
                    let mut m = s * (w + b);
                    for a in 0..3 {
                        let e: f64 = StandardNormal.sample(&mut r);
                        m[a] += sigma[a] * e;
                    }
                    means.push(m.into());
                    refs.push(w.into());
                }
            }
            let f = fit_table_vector(&means, &refs, Loss::L2).unwrap();
            for a in 0..3 {
                for c in 0..3 {
                    z2[a] += ((f.triad.s[(a, c)] - s[(a, c)]) / f.s_std[(a, c)]).powi(2);
                }
                z2[a] += ((f.triad.b[a] - b[a]) / f.b_std[a]).powi(2);
            }
        }
        let want = 23.0 / 21.0;
        for a in 0..3 {
            let m = z2[a] / (4 * seeds) as f64;
            assert!(
                (m - want).abs() < 3.0 * (2.0 / seeds as f64).sqrt(),
                "row {a}: mean z² {m}"
            );
        }
    }
}
