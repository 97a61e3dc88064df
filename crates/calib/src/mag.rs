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
    /// Number of samples given (statistics are over the `n − rejected` kept).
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
    let (l, b) = svd_ellipsoid(samples)?.ok_or_else(|| {
        Error::Degenerate(
            "the least-squares quadric is not an ellipsoid (outliers or too little rotation); try the L1 fit".into(),
        )
    })?;
    finish(samples, l, b, field_ut, Method::Svd, false, Loss::L2)
}

/// The paper's algebraic least-squares ellipsoid (unit sphere after `L (x − b)`), or None when
/// the quadric is not an ellipsoid.
fn svd_ellipsoid(samples: &[[f64; 3]]) -> Result<Option<(Matrix3<f64>, Vector3<f64>)>> {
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
    Ok(ellipsoid(&v, &nm))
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

/// Largest share of samples [`fit_robust`] sets aside as gross outliers; past it, it refuses
/// (tested with 1 %, 5 % and 10 % spikes in `tests/mag_outliers.rs`).
pub const MAX_OUTLIER_FRACTION: f64 = 0.2;

/// Smallest spread of the calibrated samples' directions (√(2 λ₂) of their second moment, λ₂ its
/// middle eigenvalue: 1 for a full circle, √(2/3) all over the sphere, ≈ θ/√2 for a cap of
/// half-angle θ, 0 for directions along one line) that
/// [`fit_robust`] accepts. A collapsed correction (the ellipsoid fitted to a few spikes, a sphere
/// far away through the data) maps every sample to nearly one vector, with a tiny norm spread
/// that looks like a perfect fit.
pub const MIN_DIRECTION_SPREAD: f64 = 0.05;

/// Random subsets tried by [`consensus`], and their size.
const CONSENSUS_TRIALS: usize = 1000;
const CONSENSUS_SUBSET: usize = 12;
/// Samples [`consensus`] scores each candidate on (a fixed stride through larger recordings).
const CONSENSUS_SCORED: usize = 5000;

/// Least-median-of-squares consensus: the ellipsoid through random subsets of
/// [`CONSENSUS_SUBSET`] samples with the smallest median norm residual, and the samples within
/// [`OUTLIER_SIGMAS`] robust standard deviations of it. Subsets are drawn from, and scored on,
/// `pool` (the [`spread_out`] samples). A fifth of the samples being spikes still leaves about
/// one subset in fifteen clean, and one clean subset is enough; the L1 fit alone is moved by a
/// few percent of moderate spikes. Deterministic (fixed seed).
fn consensus(samples: &[[f64; 3]], pool: &[usize]) -> Vec<[f64; 3]> {
    // splitmix64: a dozen lines instead of a random-number dependency for index picking.
    let mut state = 0x006d_6167_5f66_6974_u64;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    if pool.len() < 2 * CONSENSUS_SUBSET {
        return samples.to_vec();
    }
    let stride = pool.len().div_ceil(CONSENSUS_SCORED).max(1);
    let scored: Vec<Vector3<f64>> = pool
        .iter()
        .step_by(stride)
        .map(|&i| Vector3::from(samples[i]))
        .collect();
    let residuals = |l: &Matrix3<f64>, b: &Vector3<f64>, x: &[Vector3<f64>]| -> DVector<f64> {
        DVector::from_iterator(x.len(), x.iter().map(|m| (l * (m - b)).norm() - 1.0))
    };
    let mut best: Option<(f64, Matrix3<f64>, Vector3<f64>)> = None;
    let mut subset = Vec::with_capacity(CONSENSUS_SUBSET);
    let mut chosen: Vec<usize> = Vec::with_capacity(CONSENSUS_SUBSET);
    for _ in 0..CONSENSUS_TRIALS {
        chosen.clear();
        while chosen.len() < CONSENSUS_SUBSET {
            let i = pool[(next() % pool.len() as u64) as usize];
            if !chosen.contains(&i) {
                chosen.push(i);
            }
        }
        subset.clear();
        subset.extend(chosen.iter().map(|&i| samples[i]));
        let Ok(Some((l, b))) = svd_ellipsoid(&subset) else {
            continue;
        };
        // Scored in the data's units (the relative residual times the ellipsoid's mean radius,
        // det(L)^(-1/3)): a relative residual favours huge ellipsoids, which a subset holding a
        // spike gives, with the good samples a small, nearly flat patch of their surface, all
        // calibrated to about one direction. Such a candidate is no candidate either.
        let score =
            lsq::robust_scale(&residuals(&l, &b, &scored)) * l.determinant().abs().powf(-1.0 / 3.0);
        if score.is_finite()
            && best.as_ref().is_none_or(|(s, _, _)| score < *s)
            && direction_spread(scored.iter().map(|m| l * (m - b))) >= MIN_DIRECTION_SPREAD
        {
            best = Some((score, l, b));
        }
    }
    let Some((_, mut l, mut b)) = best else {
        return samples.to_vec();
    };
    let all: Vec<Vector3<f64>> = samples.iter().map(|s| Vector3::from(*s)).collect();
    let within = |l: &Matrix3<f64>, b: &Vector3<f64>| -> Vec<[f64; 3]> {
        let r = residuals(l, b, &all);
        let lim = OUTLIER_SIGMAS * scale_over(&r, pool);
        samples
            .iter()
            .zip(r.iter())
            .filter(|(_, e)| e.abs() <= lim)
            .map(|(m, _)| *m)
            .collect()
    };
    // Concentration steps: the best subset's ellipsoid fits the median well but may be off at
    // the edges of the data it never saw (a fit through 20 samples of a partial rotation); the
    // fit through all its inliers is not, and choosing the inliers again from that fit brings
    // back the good samples the first choice missed.
    let mut kept = within(&l, &b);
    for _ in 0..CONCENTRATION_STEPS {
        let Ok(Some((l2, b2))) = svd_ellipsoid(&kept) else {
            break;
        };
        (l, b) = (l2, b2);
        let again = within(&l, &b);
        let done = again.len() == kept.len();
        kept = again;
        if done {
            break;
        }
    }
    kept
}

/// Cells per axis of the grid [`spread_out`] thins the samples on, over the widest axis's
/// interquartile range.
const THIN_CELLS: f64 = 10.0;

/// Indices of one sample per grid cell (the first): the consensus must weigh the rotation's
/// shape, not where the sensor rested longest. A recording resting in one pose for most of its
/// length puts most samples on one spot, and any ellipsoid through that spot would have a
/// median residual of nearly nothing. Spikes keep a cell each, so their share grows a little.
fn spread_out(samples: &[[f64; 3]]) -> Vec<usize> {
    let quartiles = |a: usize| {
        let mut v: Vec<f64> = samples.iter().map(|s| s[a]).collect();
        v.sort_by(f64::total_cmp);
        v[3 * v.len() / 4] - v[v.len() / 4]
    };
    let cell = (0..3).map(quartiles).fold(0.0, f64::max) / THIN_CELLS;
    if !(cell > 0.0 && cell.is_finite()) {
        return (0..samples.len()).collect();
    }
    let mut seen = std::collections::HashSet::new();
    (0..samples.len())
        .filter(|&i| {
            // Cells far outside any sensor's range saturate; they stay distinct from the data.
            let key: [i64; 3] = std::array::from_fn(|a| (samples[i][a] / cell).floor() as i64);
            seen.insert(key)
        })
        .collect()
}

/// The robust scale of the residuals `r` at the samples `at` (see [`spread_out`]).
fn scale_over(r: &DVector<f64>, at: &[usize]) -> f64 {
    lsq::robust_scale(&DVector::from_iterator(at.len(), at.iter().map(|&i| r[i])))
}

/// Refits of [`consensus`] on its own inliers (it stops earlier once they no longer change).
const CONCENTRATION_STEPS: usize = 5;

/// √(2 λ₂) of the directions' second moment E[u uᵀ], λ₂ its middle eigenvalue (see
/// [`MIN_DIRECTION_SPREAD`]). Axial, so that a correction that maps every sample to ± one
/// vector (rank one) counts as collapsed although its directions average to zero.
fn direction_spread(v: impl Iterator<Item = Vector3<f64>>) -> f64 {
    let (mut m, mut n) = (Matrix3::zeros(), 0.0);
    for u in v.filter_map(|x| x.try_normalize(f64::MIN_POSITIVE)) {
        m += u * u.transpose();
        n += 1.0;
    }
    if n == 0.0 {
        return 0.0;
    }
    let mut e: Vec<f64> = (m / n).symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(f64::total_cmp);
    (2.0 * e[1].max(0.0)).sqrt()
}

/// The default magnetometer fit: robust first, efficient last. A least-median consensus over
/// random subsets (scored in the data's units, collapsed candidates refused) picks the samples
/// that seed the fit, so that no spike, however large, reaches it; the L1 algebraic LP on them
/// gives a start; a geometric Huber refinement follows; every sample whose
/// norm residual then exceeds 10 robust standard deviations are set aside too (gross spikes only:
/// hand-rotated real data has heavier tails than Gaussian noise, so a tighter cut drops good
/// samples) and a final geometric least-squares refinement on the rest minimises the norm spread
/// itself. Statistics in the result are over the samples kept; [`MagFit::rejected`] counts the
/// others. Refuses (rather than report a collapsed correction as a good one) when more than
/// [`MAX_OUTLIER_FRACTION`] of the samples are outliers or the calibrated directions collapse
/// ([`MIN_DIRECTION_SPREAD`]).
pub fn fit_robust(samples: &[[f64; 3]], field_ut: Option<f64>) -> Result<MagFit> {
    check(samples)?;
    let total = samples.len();
    let too_many = |kept: usize| {
        let out = total - kept;
        Error::Degenerate(format!(
            "{out} of {total} magnetometer samples ({:.1} %) are gross outliers, more than the robust fit tolerates ({:.0} %): remove the spikes or check the sensor and its connection",
            100.0 * out as f64 / total as f64,
            100.0 * MAX_OUTLIER_FRACTION
        ))
    };
    let tolerated = |kept: usize| (total - kept) as f64 <= MAX_OUTLIER_FRACTION * total as f64;
    // The consensus only seeds the fit: the final cut below looks at every sample again, with
    // the refined fit. (A cut by distance from the median before any fit would be cheaper, but
    // a recording that rests in one pose for most of its length has a median distance of a few
    // noise widths, and such a cut drops the whole rotation.)
    let pool = spread_out(samples);
    let seed = consensus(samples, &pool);
    if seed.len() < MIN_SAMPLES {
        return Err(too_many(seed.len()));
    }
    let start = fit_l1(&seed, field_ut)?;
    let hub = refine(&seed, &start, Loss::Huber)?;
    let c = hub
        .triad
        .correction()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?;
    let f = field_ut.unwrap_or(1.0);
    let r: DVector<f64> = DVector::from_iterator(
        total,
        samples
            .iter()
            .map(|m| (c * Vector3::from(*m) - hub.triad.b).norm() / f - 1.0),
    );
    let lim = OUTLIER_SIGMAS * scale_over(&r, &pool);
    let inliers: Vec<[f64; 3]> = samples
        .iter()
        .zip(r.iter())
        .filter(|(_, e)| e.abs() <= lim)
        .map(|(m, _)| *m)
        .collect();
    if !tolerated(inliers.len()) {
        return Err(too_many(inliers.len()));
    }
    let fin = if inliers.len() < MIN_SAMPLES {
        hub
    } else {
        refine(&inliers, &hub, Loss::L2)?
    };
    let c = fin
        .triad
        .correction()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?;
    let spread = direction_spread(inliers.iter().map(|m| c * Vector3::from(*m) - fin.triad.b));
    if spread < MIN_DIRECTION_SPREAD {
        return Err(Error::Degenerate(format!(
            "the fit collapsed: the calibrated samples all point nearly the same way (direction spread {spread:.4} < {MIN_DIRECTION_SPREAD}); the data hold more gross outliers than the fit can set aside, or the sensor was hardly rotated"
        )));
    }
    let l = c / f;
    let b = c
        .try_inverse()
        .ok_or_else(|| Error::Degenerate("singular soft-iron matrix".into()))?
        * fin.triad.b;
    let mut out = finish(
        &inliers,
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
    out.n = total;
    out.rejected = total - inliers.len();
    Ok(out)
}

/// std(v)/mean(v): the peers' magnetometer metric.
pub fn relative_spread(v: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    if m != 0.0 { var.sqrt() / m } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direction_spread_tells_a_sphere_from_a_collapsed_map() {
        // Directions over the whole sphere (the 14 face and corner directions of a cube).
        let mut v = Vec::new();
        for a in 0..3 {
            for s in [-1.0, 1.0] {
                let mut u = Vector3::zeros();
                u[a] = s;
                v.push(u);
            }
        }
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    v.push(Vector3::new(x, y, z));
                }
            }
        }
        assert!((direction_spread(v.iter().copied()) - (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
        // What a collapsed correction gives: every sample mapped to nearly one vector.
        let collapsed = v.iter().map(|u| Vector3::new(1.0, 0.0, 0.0) + 1e-3 * u);
        assert!(direction_spread(collapsed) < 1e-2 && MIN_DIRECTION_SPREAD > 1e-2);
        // And to ± one vector (a rank-one correction), which averages to zero.
        let signed = v
            .iter()
            .map(|u| u[0].signum().max(0.0) * 2.0 - 1.0)
            .map(|s| Vector3::new(s, 1e-3, 0.0));
        assert!(direction_spread(signed) < 1e-2);
        // A full circle (a rotation about one axis only) is not collapsed.
        let ring = (0..36).map(|k| {
            let a = f64::from(k) * std::f64::consts::PI / 18.0;
            Vector3::new(a.cos(), a.sin(), 0.0)
        });
        assert!((direction_spread(ring) - 1.0).abs() < 1e-12);
    }
}
