//! Magnetometer calibration (paper eqs. 9–10): ellipsoid fits mapping the measurements onto a
//! sphere of radius 1 (or a given field strength).
//!
//! * [`fit_svd`]: the paper's algebraic fit — the quadric coefficients are the right singular
//!   vector of the design matrix with the smallest singular value (computed from the 10×10 scatter
//!   matrix in one pass, so a million samples need no big matrix).
//! * [`fit_l1`]: the same algebraic residual under an L1 criterion, a linear program solved by
//!   clarabel; it survives gross outliers (isolated spikes) that ruin every L2 fit.
//!
//! Both return a proper ellipsoid or an error: the soft-iron correction is the symmetric
//! positive-definite square root of the quadric matrix, so det > 0 and no reflection can flip the
//! heading. If the L1 optimum is not an ellipsoid, the LP is re-solved with M constrained to be
//! diagonally dominant (a linear sufficient condition for positive definiteness: no SDP cone and
//! no LAPACK needed).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

use crate::error::{Error, Result};
use crate::lsq::{self, Loss, Residuals};
use crate::stats::ResidualStats;
use crate::triad::Triad;

/// The smallest-to-largest standard-deviation ratio of the samples' spread below which the data
/// count as planar (rotated about one axis only): 0.1.
pub const PLANAR_RATIO: f64 = 0.1;
/// Minimum number of samples.
pub const MIN_SAMPLES: usize = 20;

/// Which criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Paper: algebraic least squares by SVD.
    Svd,
    /// Algebraic L1 by linear programming (clarabel).
    L1,
}

/// Result of a magnetometer fit.
#[derive(Debug, Clone)]
pub struct MagFit {
    /// Model `measured = S (true + B)`; true field has norm 1 or `field_ut`.
    pub triad: Triad,
    /// Standard errors of S.
    pub s_std: Matrix3<f64>,
    /// Standard errors of B.
    pub b_std: Vector3<f64>,
    /// Field strength the output is scaled to (µT), or None for ‖M'‖ = 1.
    pub field_ut: Option<f64>,
    /// Relative norm residuals ‖M'ᵢ‖/F − 1 after the fit.
    pub after: ResidualStats,
    /// Relative norm residuals ‖Mᵢ‖/mean‖M‖ − 1 of the raw data.
    pub before: ResidualStats,
    /// std(‖M'‖)/mean(‖M'‖) after the fit (the peers' metric), dimensionless.
    pub spread: f64,
    /// Same for the raw data.
    pub spread_before: f64,
    /// Method used.
    pub method: Method,
    /// True when the L1 fit needed the diagonal-dominance constraint to stay an ellipsoid.
    pub constrained: bool,
    /// Number of samples.
    pub n: usize,
    /// Loss of the geometric refinement, if one was applied ([`refine`]).
    pub refined: Option<Loss>,
    /// Samples left out of the final refinement as gross outliers ([`fit_robust`]).
    pub rejected: usize,
}

type V10 = SVector<f64, 10>;

fn row(y: &Vector3<f64>) -> V10 {
    V10::from_column_slice(&[
        y.x * y.x,
        y.y * y.y,
        y.z * y.z,
        2.0 * y.x * y.y,
        2.0 * y.x * y.z,
        2.0 * y.y * y.z,
        2.0 * y.x,
        2.0 * y.y,
        2.0 * y.z,
        1.0,
    ])
}

/// Normalisation: centre and scale so the quadric coefficients are well conditioned.
struct Norm {
    mu: Vector3<f64>,
    sigma: f64,
}

fn check(samples: &[[f64; 3]]) -> Result<()> {
    if samples.len() < MIN_SAMPLES {
        return Err(Error::TooFew {
            what: "magnetometer samples",
            found: samples.len(),
            need: MIN_SAMPLES,
        });
    }
    crate::error::check_finite("magnetometer", samples)
}

fn normalisation(samples: &[[f64; 3]], robust: bool) -> Result<Norm> {
    let n = samples.len() as f64;
    let mu = if robust {
        let med = |a: usize| {
            let mut v: Vec<f64> = samples.iter().map(|s| s[a]).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        Vector3::new(med(0), med(1), med(2))
    } else {
        samples
            .iter()
            .fold(Vector3::zeros(), |a, s| a + Vector3::from(*s))
            / n
    };
    let mut cov = Matrix3::zeros();
    for s in samples {
        let d = Vector3::from(*s) - mu;
        cov += d * d.transpose();
    }
    cov /= n;
    let ev = cov.symmetric_eigenvalues();
    let (lmin, lmax) = (ev.min(), ev.max());
    if !(lmax > 0.0) || (lmin.max(0.0) / lmax).sqrt() < PLANAR_RATIO {
        return Err(Error::Degenerate(format!(
            "magnetometer samples span a plane or a line (spread ratio {:.3} < {PLANAR_RATIO}): rotate the sensor about all three axes",
            (lmin.max(0.0) / lmax.max(f64::MIN_POSITIVE)).sqrt()
        )));
    }
    let sigma = if robust {
        let mut d: Vec<f64> = samples
            .iter()
            .map(|s| (Vector3::from(*s) - mu).norm())
            .collect();
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    } else {
        (cov.trace()).sqrt()
    };
    Ok(Norm {
        mu,
        sigma: sigma.max(f64::MIN_POSITIVE),
    })
}

/// Symmetric square root of a symmetric positive-definite matrix (None if not PD).
fn sqrtm_spd(q: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let e = q.symmetric_eigen();
    if e.eigenvalues.iter().any(|l| !(*l > 0.0)) {
        return None;
    }
    let d = Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt));
    Some(e.eigenvectors * d * e.eigenvectors.transpose())
}

/// Converts quadric coefficients (in normalised coordinates) into (L, b) with h = L (x − b), ‖h‖ = 1,
/// L symmetric positive definite; None if the quadric is not a real ellipsoid.
fn ellipsoid(v: &V10, nm: &Norm) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let m = Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2]);
    let nvec = Vector3::new(v[6], v[7], v[8]);
    let minv = m.try_inverse()?;
    let c = -minv * nvec;
    let k = (c.transpose() * m * c)[0] - v[9];
    if !(k.abs() > 0.0) {
        return None;
    }
    let q = m / k;
    let l_y = sqrtm_spd(&q)?;
    let b = nm.mu + nm.sigma * c;
    let l = l_y / nm.sigma;
    if l.iter().all(|x| x.is_finite()) && b.iter().all(|x| x.is_finite()) && l.determinant() > 0.0 {
        Some((l, b))
    } else {
        None
    }
}

/// The paper's algebraic SVD fit.
pub fn fit_svd(samples: &[[f64; 3]], field_ut: Option<f64>) -> Result<MagFit> {
    check(samples)?;
    let nm = normalisation(samples, false)?;
    let mut scatter = SMatrix::<f64, 10, 10>::zeros();
    for s in samples {
        let d = row(&((Vector3::from(*s) - nm.mu) / nm.sigma));
        scatter.syger(1.0, &d, &d, 1.0);
    }
    scatter.fill_upper_triangle_with_lower_triangle();
    let e = scatter.symmetric_eigen();
    let imin = e.eigenvalues.imin();
    let v: V10 = e.eigenvectors.column(imin).into_owned();
    let (l, b) = ellipsoid(&v, &nm).ok_or_else(|| {
        Error::Degenerate(
            "the least-squares quadric is not an ellipsoid (outliers or too little rotation); try the L1 fit".into(),
        )
    })?;
    finish(samples, l, b, field_ut, Method::Svd, false, Loss::L2)
}

/// Solves min Σ|Dᵢv| s.t. trace(M) = 1 (and diagonal dominance of M when `dd`).
fn l1_lp(d: &[V10], dd: bool) -> Result<V10> {
    let n = d.len();
    // Variables: v (10), t (n), and with dd: u (3) bounding |M_xy|, |M_xz|, |M_yz|.
    let nu = if dd { 3 } else { 0 };
    let nv = 10 + n + nu;
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    let mut rowi = 0usize;
    // Equality: v0 + v1 + v2 = 1.
    for k in 0..3 {
        ii.push(rowi);
        jj.push(k);
        vv.push(1.0);
    }
    b.push(1.0);
    rowi += 1;
    // ±Dᵢv − tᵢ ≤ 0.
    for sign in [1.0, -1.0] {
        for (i, di) in d.iter().enumerate() {
            for k in 0..10 {
                if di[k] != 0.0 {
                    ii.push(rowi);
                    jj.push(k);
                    vv.push(sign * di[k]);
                }
            }
            ii.push(rowi);
            jj.push(10 + i);
            vv.push(-1.0);
            b.push(0.0);
            rowi += 1;
        }
    }
    if dd {
        let u0 = 10 + n;
        // ±v_{3+k} − u_k ≤ 0
        for k in 0..3 {
            for sign in [1.0, -1.0] {
                ii.extend([rowi, rowi]);
                jj.extend([3 + k, u0 + k]);
                vv.extend([sign, -1.0]);
                b.push(0.0);
                rowi += 1;
            }
        }
        // −M_ii + Σ u ≤ −ε: rows (xx: u_xy, u_xz), (yy: u_xy, u_yz), (zz: u_xz, u_yz).
        let eps = 1e-3;
        for (diag, us) in [(0usize, [0usize, 1]), (1, [0, 2]), (2, [1, 2])] {
            ii.extend([rowi, rowi, rowi]);
            jj.extend([diag, u0 + us[0], u0 + us[1]]);
            vv.extend([-1.0, 1.0, 1.0]);
            b.push(-eps);
            rowi += 1;
        }
    }
    let a = CscMatrix::new_from_triplets(rowi, nv, ii, jj, vv);
    let p = CscMatrix::<f64>::zeros((nv, nv));
    let mut q = vec![0.0; nv];
    for qi in q.iter_mut().skip(10).take(n) {
        *qi = 1.0;
    }
    let cones = [
        SupportedConeT::ZeroConeT(1),
        SupportedConeT::NonnegativeConeT(rowi - 1),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .map_err(|e| Error::Solver(format!("clarabel settings: {e:?}")))?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| Error::Solver(format!("clarabel setup: {e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => {
            return Err(Error::Solver(format!(
                "clarabel: L1 ellipsoid LP ended with {s:?}"
            )));
        }
    }
    Ok(V10::from_column_slice(&solver.solution.x[0..10]))
}

/// Robust algebraic L1 fit (linear program, clarabel).
pub fn fit_l1(samples: &[[f64; 3]], field_ut: Option<f64>) -> Result<MagFit> {
    check(samples)?;
    let nm = normalisation(samples, true)?;
    let d: Vec<V10> = samples
        .iter()
        .map(|s| row(&((Vector3::from(*s) - nm.mu) / nm.sigma)))
        .collect();
    let v = l1_lp(&d, false)?;
    if let Some((l, b)) = ellipsoid(&v, &nm) {
        return finish(samples, l, b, field_ut, Method::L1, false, Loss::L1);
    }
    let v = l1_lp(&d, true)?;
    let (l, b) = ellipsoid(&v, &nm).ok_or_else(|| {
        Error::Degenerate(
            "no ellipsoid fits the magnetometer data even with M constrained definite".into(),
        )
    })?;
    finish(samples, l, b, field_ut, Method::L1, true, Loss::L1)
}

/// Geometric residual ‖L(x − b)‖ − 1 with parameters (b, upper triangle of symmetric L).
struct Geometric<'a> {
    x: &'a [Vector3<f64>],
}

const SYM: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

fn unpack_geo(p: &DVector<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let mut l = Matrix3::zeros();
    for (k, &(i, j)) in SYM.iter().enumerate() {
        l[(i, j)] = p[3 + k];
        l[(j, i)] = p[3 + k];
    }
    (l, Vector3::new(p[0], p[1], p[2]))
}

impl Residuals for Geometric<'_> {
    fn len(&self) -> usize {
        self.x.len()
    }
    fn eval(&self, p: &DVector<f64>, r: &mut DVector<f64>, mut jac: Option<&mut DMatrix<f64>>) {
        let (l, b) = unpack_geo(p);
        for (i, x) in self.x.iter().enumerate() {
            let d = x - b;
            let u = l * d;
            let n = u.norm().max(f64::MIN_POSITIVE);
            r[i] = n - 1.0;
            if let Some(j) = jac.as_deref_mut() {
                let gb = -(l * u) / n;
                for a in 0..3 {
                    j[(i, a)] = gb[a];
                }
                for (k, &(a, c)) in SYM.iter().enumerate() {
                    j[(i, 3 + k)] = if a == c {
                        u[a] * d[a] / n
                    } else {
                        (u[a] * d[c] + u[c] * d[a]) / n
                    };
                }
            }
        }
    }
}

fn finish(
    samples: &[[f64; 3]],
    l: Matrix3<f64>,
    b: Vector3<f64>,
    field_ut: Option<f64>,
    method: Method,
    constrained: bool,
    loss: Loss,
) -> Result<MagFit> {
    let xs: Vec<Vector3<f64>> = samples.iter().map(|s| Vector3::from(*s)).collect();
    // Standard errors from the geometric residual at the algebraic solution (unit sphere).
    let mut p = DVector::zeros(9);
    p.rows_mut(0, 3).copy_from(&b);
    for (k, &(i, j)) in SYM.iter().enumerate() {
        p[3 + k] = l[(i, j)];
    }
    // Streamed JᵀJ (9×9, stack) instead of a samples × 9 Jacobian: a million samples stay cheap.
    let mut jtj = SMatrix::<f64, 9, 9>::zeros();
    let mut r = DVector::zeros(xs.len());
    for (i, x) in xs.iter().enumerate() {
        let d = x - b;
        let u = l * d;
        let n = u.norm().max(f64::MIN_POSITIVE);
        r[i] = n - 1.0;
        let gb = -(l * u) / n;
        let mut row = SVector::<f64, 9>::zeros();
        for a in 0..3 {
            row[a] = gb[a];
        }
        for (k, &(a, c)) in SYM.iter().enumerate() {
            row[3 + k] = if a == c {
                u[a] * d[a] / n
            } else {
                (u[a] * d[c] + u[c] * d[a]) / n
            };
        }
        jtj.syger(1.0, &row, &row, 1.0);
    }
    jtj.fill_upper_triangle_with_lower_triangle();
    let scale = lsq::scale_for(&r, 9, loss);
    let factor = lsq::covariance_factor(&r, 9, loss, scale);
    let cov: DMatrix<f64> = match jtj.try_inverse() {
        Some(inv) => DMatrix::from_fn(9, 9, |i, j| factor * inv[(i, j)]),
        None => DMatrix::zeros(9, 9),
    };
    let f = field_ut.unwrap_or(1.0);
    let to_paper = |p: &DVector<f64>| {
        let (l, b) = unpack_geo(p);
        let lf = l * f;
        let s = lf.try_inverse().unwrap_or_else(Matrix3::zeros);
        let bb = lf * b;
        let mut v: Vec<f64> = s.transpose().iter().copied().collect();
        v.extend(bb.iter());
        DVector::from_vec(v)
    };
    let jp = lsq::numeric_jacobian(to_paper, &p);
    let cp = &jp * &cov * jp.transpose();
    let mut s_std = Matrix3::zeros();
    for i in 0..3 {
        for k in 0..3 {
            s_std[(i, k)] = cp[(3 * i + k, 3 * i + k)].max(0.0).sqrt();
        }
    }
    let b_std = Vector3::new(cp[(9, 9)], cp[(10, 10)], cp[(11, 11)]).map(|v| v.max(0.0).sqrt());
    let lf = l * f;
    let triad = Triad::from_correction(&lf, lf * b)
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?;
    let norms: Vec<f64> = r.iter().map(|v| v + 1.0).collect();
    let raw: Vec<f64> = xs.iter().map(|x| x.norm()).collect();
    let mean_raw = raw.iter().sum::<f64>() / raw.len() as f64;
    Ok(MagFit {
        triad,
        s_std,
        b_std,
        field_ut,
        after: ResidualStats::of(norms.iter().map(|v| v - 1.0)),
        before: ResidualStats::of(raw.iter().map(|v| v / mean_raw - 1.0)),
        spread: relative_spread(&norms),
        spread_before: relative_spread(&raw),
        method,
        constrained,
        n: samples.len(),
        refined: None,
        rejected: 0,
    })
}

/// Geometric refinement of an algebraic fit: minimises Σ ρ(‖L(mᵢ − b)‖ − 1) over the hard iron b and
/// the symmetric soft iron L, starting from `start`. The algebraic residual weights samples by the
/// ellipsoid's local scale; the geometric one is the quantity the user cares about (the field
/// norm). With `Loss::Huber` it keeps the L1 start's resistance to gross outliers. If the optimum
/// left the positive-definite set the start is returned unchanged.
pub fn refine(samples: &[[f64; 3]], start: &MagFit, loss: Loss) -> Result<MagFit> {
    check(samples)?;
    let f = start.field_ut.unwrap_or(1.0);
    let c = start
        .triad
        .correction()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?;
    let l = c / f;
    let b = c
        .try_inverse()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?
        * start.triad.b;
    let xs: Vec<Vector3<f64>> = samples.iter().map(|s| Vector3::from(*s)).collect();
    let mut p = DVector::zeros(9);
    p.rows_mut(0, 3).copy_from(&b);
    for (k, &(i, j)) in SYM.iter().enumerate() {
        p[3 + k] = 0.5 * (l[(i, j)] + l[(j, i)]);
    }
    let sol = lsq::solve(&Geometric { x: &xs }, p, &[true; 9], loss)?;
    let (l2, b2) = unpack_geo(&sol.params);
    if l2.symmetric_eigenvalues().min() <= 0.0 || !l2.iter().all(|v| v.is_finite()) {
        return Ok(start.clone());
    }
    let mut out = finish(
        samples,
        l2,
        b2,
        start.field_ut,
        start.method,
        start.constrained,
        loss,
    )?;
    out.refined = Some(loss);
    Ok(out)
}

/// Residuals beyond this many robust standard deviations count as gross outliers in [`fit_robust`].
pub const OUTLIER_SIGMAS: f64 = 10.0;

/// The default magnetometer fit: robust first, efficient last. The L1 algebraic LP gives a start
/// that gross outliers cannot move; a geometric Huber refinement follows; samples whose norm
/// residual then exceeds 10 robust standard deviations are set aside (gross spikes only: hand-rotated real data has heavier tails than Gaussian noise, so a tighter cut drops good samples) and a
/// final geometric least-squares refinement on the rest minimises the norm spread itself.
/// Statistics in the result are over all samples.
pub fn fit_robust(samples: &[[f64; 3]], field_ut: Option<f64>) -> Result<MagFit> {
    let start = fit_l1(samples, field_ut)?;
    let hub = refine(samples, &start, Loss::Huber)?;
    let c = hub
        .triad
        .correction()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?;
    let f = field_ut.unwrap_or(1.0);
    let r: DVector<f64> = DVector::from_iterator(
        samples.len(),
        samples
            .iter()
            .map(|m| (c * Vector3::from(*m) - hub.triad.b).norm() / f - 1.0),
    );
    let lim = OUTLIER_SIGMAS * lsq::robust_scale(&r);
    let inliers: Vec<[f64; 3]> = samples
        .iter()
        .zip(r.iter())
        .filter(|(_, e)| e.abs() <= lim)
        .map(|(m, _)| *m)
        .collect();
    if inliers.len() < MIN_SAMPLES {
        return Ok(hub);
    }
    let fin = refine(&inliers, &hub, Loss::L2)?;
    let c = fin
        .triad
        .correction()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?;
    let l = c / f;
    let b = c
        .try_inverse()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?
        * fin.triad.b;
    let mut out = finish(
        samples,
        l,
        b,
        field_ut,
        Method::L1,
        start.constrained,
        Loss::Huber,
    )?;
    out.s_std = fin.s_std;
    out.b_std = fin.b_std;
    out.refined = Some(Loss::L2);
    out.rejected = samples.len() - inliers.len();
    Ok(out)
}

/// std(v)/mean(v): the peers' magnetometer metric.
pub fn relative_spread(v: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    if m != 0.0 { var.sqrt() / m } else { 0.0 }
}
