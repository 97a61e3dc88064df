//! Equivalent degrees of freedom and chi-square confidence intervals.
//!
//! EDF for ADEV/OADEV/MDEV/HDEV/OHDEV: C. A. Greenhall and W. J. Riley, "Uncertainty of stability
//! variances based on finite differences", Proc. 35th PTTI (2003), eqs. (7)–(13) and Tables 1–3 —
//! the algorithm Stable32 uses for its Min/Max Sigma. TOTDEV: NIST SP 1065 Table 7
//! (edf = b·N/m − c). Interval: NIST SP 1065 eq. (45), σ·√(edf/χ²(1−p, edf)) … σ·√(edf/χ²(p, edf)).

use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::estimators::Deviation;

/// Two-sided 1-σ confidence level, erf(1/√2) = 0.682689…
pub const ONE_SIGMA: f64 = 0.682_689_492_137_085_9;

/// Greenhall's eq. (7): the generalised autocovariance kernel for noise exponent `alpha`.
fn sw(t: f64, alpha: i32) -> f64 {
    let lnabs = |t: f64| if t == 0.0 { 0.0 } else { t.abs().ln() };
    match alpha {
        2 => -t.abs(),
        1 => t * t * lnabs(t),
        0 => t.abs().powi(3),
        -1 => t.powi(4) * lnabs(t),
        -2 => t.abs().powi(5),
        -3 => t.powi(6) * lnabs(t),
        _ => t.abs().powi(7),
    }
}

/// Eq. (8): the kernel after the averaging filter with factor `f` (`None` = F → ∞).
fn sx(t: f64, f: Option<f64>, alpha: i32) -> f64 {
    match f {
        None => sw(t, alpha + 2),
        Some(f) => f * f * (2.0 * sw(t, alpha) - sw(t - 1.0 / f, alpha) - sw(t + 1.0 / f, alpha)),
    }
}

/// Eq. (9): after the d-th difference (binomial weights).
fn sz(t: f64, f: Option<f64>, alpha: i32, d: u32) -> f64 {
    let w: &[f64] = match d {
        1 => &[2.0, -1.0],
        2 => &[6.0, -4.0, 1.0],
        _ => &[20.0, -15.0, 6.0, -1.0],
    };
    let mut s = w[0] * sx(t, f, alpha);
    for (k, &wk) in w.iter().enumerate().skip(1) {
        let k = k as f64;
        s += wk * (sx(t - k, f, alpha) + sx(t + k, f, alpha));
    }
    s
}

/// Eq. (10).
fn basic_sum(j: f64, m_big: f64, s: f64, f: Option<f64>, alpha: i32, d: u32) -> f64 {
    let first = sz(0.0, f, alpha, d).powi(2);
    let second = (1.0 - j / m_big) * sz(j / s, f, alpha, d).powi(2);
    let third: f64 = (1..j as i64)
        .map(|jj| {
            let jj = jj as f64;
            2.0 * (1.0 - jj / m_big) * sz(jj / s, f, alpha, d).powi(2)
        })
        .sum();
    first + second + third
}

/// Table 1 (modified variances): (a0, a1) by α (+2 … −4) and d (1 … 3).
fn table1(alpha: i32, d: u32) -> (f64, f64) {
    const T: [[(f64, f64); 3]; 7] = [
        [
            (2.0 / 3.0, 1.0 / 3.0),
            (7.0 / 9.0, 0.5),
            (22.0 / 25.0, 2.0 / 3.0),
        ],
        [(0.840, 0.345), (0.997, 0.616), (1.141, 0.843)],
        [(1.079, 0.368), (1.033, 0.607), (1.184, 0.848)],
        [(f64::NAN, f64::NAN), (1.048, 0.534), (1.180, 0.816)],
        [(f64::NAN, f64::NAN), (1.302, 0.535), (1.175, 0.777)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.194, 0.703)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.489, 0.702)],
    ];
    T[(2 - alpha) as usize][(d - 1) as usize]
}

/// Table 2 (unmodified variances).
fn table2(alpha: i32, d: u32) -> (f64, f64) {
    const T: [[(f64, f64); 3]; 7] = [
        [(1.5, 0.5), (35.0 / 18.0, 1.0), (231.0 / 100.0, 1.5)],
        [(78.6, 25.2), (790.0, 410.0), (9950.0, 6520.0)],
        [
            (2.0 / 3.0, 1.0 / 6.0),
            (2.0 / 3.0, 1.0 / 3.0),
            (7.0 / 9.0, 0.5),
        ],
        [(f64::NAN, f64::NAN), (0.852, 0.375), (0.997, 0.617)],
        [(f64::NAN, f64::NAN), (1.079, 0.368), (1.033, 0.607)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.053, 0.553)],
        [(f64::NAN, f64::NAN), (f64::NAN, f64::NAN), (1.302, 0.535)],
    ];
    T[(2 - alpha) as usize][(d - 1) as usize]
}

/// Table 3 (α = +1, unmodified): (b0, b1) by d.
fn table3(d: u32) -> (f64, f64) {
    [(6.0, 4.0), (15.23, 12.0), (47.8, 40.0)][(d - 1) as usize]
}

fn binom(n: u32, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * f64::from(n - i) / f64::from(i + 1))
}

/// Greenhall–Riley EDF for a variance built from d-th differences (d = 2 Allan, 3 Hadamard) with
/// averaging factor `m` on `n_phase` phase points and noise exponent `alpha` (S_y(f) ∝ f^α,
/// −4 … +2). `None` when the combination is outside the method (α + 2d ≤ 1, or α = +2 unmodified
/// with fewer than d+1 strides, where the published closed form is not implemented).
pub fn greenhall(
    alpha: i32,
    d: u32,
    m: usize,
    n_phase: usize,
    overlapping: bool,
    modified: bool,
) -> Option<f64> {
    if !(1..=3).contains(&d) || !(-4..=2).contains(&alpha) || alpha + 2 * d as i32 <= 1 {
        return None;
    }
    let mf = m as f64;
    let df = f64::from(d);
    let f = if modified { 1.0 } else { mf };
    let s = if overlapping { mf } else { 1.0 };
    let l = mf / f + mf * df;
    let n = n_phase as f64;
    if n < l {
        return None;
    }
    let m_big = 1.0 + (s * (n - l) / mf).floor();
    let j = m_big.min((df + 1.0) * s);
    const J_MAX: f64 = 100.0;
    let r = m_big / s;
    let inv = if modified {
        if j <= J_MAX {
            basic_sum(j, m_big, s, Some(1.0), alpha, d)
                / (sz(0.0, Some(1.0), alpha, d).powi(2) * m_big)
        } else if r > df + 1.0 {
            let (a0, a1) = table1(alpha, d);
            (a0 - a1 / r) / r
        } else {
            let mp = J_MAX / r;
            basic_sum(J_MAX, J_MAX, mp, Some(1.0), alpha, d)
                / (sz(0.0, Some(1.0), alpha, d).powi(2) * J_MAX)
        }
    } else if alpha <= 0 {
        if j <= J_MAX {
            let mp = if mf * (df + 1.0) <= J_MAX {
                Some(mf)
            } else {
                None
            };
            basic_sum(j, m_big, s, mp, alpha, d) / (sz(0.0, mp, alpha, d).powi(2) * m_big)
        } else if r > df + 1.0 {
            let (a0, a1) = table2(alpha, d);
            (a0 - a1 / r) / r
        } else {
            let mp = J_MAX / r;
            basic_sum(J_MAX, J_MAX, mp, None, alpha, d) / (sz(0.0, None, alpha, d).powi(2) * J_MAX)
        }
    } else if alpha == 1 {
        if j <= J_MAX {
            basic_sum(j, m_big, s, Some(mf), 1, d) / (sz(0.0, Some(mf), 1, d).powi(2) * m_big)
        } else if r > df + 1.0 {
            let (a0, a1) = table2(1, d);
            let (b0, b1) = table3(d);
            (a0 - a1 / r) / ((b0 + b1 * mf.ln()).powi(2) * r)
        } else {
            let mp = J_MAX / r;
            let (b0, b1) = table3(d);
            basic_sum(J_MAX, J_MAX, mp, Some(mp), 1, d) / ((b0 + b1 * mf.ln()).powi(2) * J_MAX)
        }
    } else {
        // α = +2, unmodified.
        if r.ceil() <= df {
            return None;
        }
        let a0 = binom(4 * d, 2 * d) / binom(2 * d, d).powi(2);
        let a1 = df / 2.0;
        (a0 - a1 / r) / m_big
    };
    (inv > 0.0 && inv.is_finite()).then(|| 1.0 / inv)
}

/// NIST SP 1065 Table 5 (Stein 1985) approximations for the overlapping Allan variance: the
/// fallback when Greenhall's method does not apply.
pub fn simple(n_phase: usize, m: usize, alpha: i32) -> f64 {
    let n = n_phase as f64;
    let m = m as f64;
    match alpha {
        2 => (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m)),
        1 => {
            let a = (n - 1.0) / (2.0 * m);
            let b = (2.0 * m + 1.0) * (n - 1.0) / 4.0;
            (a.ln() * b.ln()).sqrt().exp()
        }
        0 => {
            (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n)
                * (4.0 * m * m / (4.0 * m * m + 5.0))
        }
        -1 if m == 1.0 => 2.0 * (n - 2.0) / (2.3 * n - 4.9),
        -1 => 5.0 * n * n / (4.0 * m * (n + 3.0 * m)),
        -2 => {
            (n - 2.0) / (m * (n - 3.0).powi(2))
                * ((n - 1.0).powi(2) - 3.0 * m * (n - 1.0) + 4.0 * m * m)
        }
        _ => n - 1.0,
    }
}

/// EDF for `dev` at averaging factor `m` on `n_phase` phase points with noise exponent `alpha`.
pub fn edf(dev: Deviation, alpha: i32, m: usize, n_phase: usize) -> Option<f64> {
    let e = match dev {
        Deviation::Adev => greenhall(alpha, 2, m, n_phase, false, false),
        Deviation::Oadev => greenhall(alpha, 2, m, n_phase, true, false),
        Deviation::Mdev => greenhall(alpha, 2, m, n_phase, true, true),
        Deviation::Hdev => greenhall(alpha, 3, m, n_phase, false, false),
        Deviation::Ohdev => greenhall(alpha, 3, m, n_phase, true, false),
        Deviation::Totdev => {
            // Table 7 covers white, flicker and random-walk FM; T/τ = (N − 1)/m phase intervals.
            let ratio = (n_phase as f64 - 1.0) / m as f64;
            match alpha {
                0 => Some(1.50 * ratio),
                -1 => Some(1.17 * ratio - 0.22),
                -2 => Some(0.93 * ratio - 0.36),
                _ => Some(simple(n_phase, m, alpha)),
            }
        }
    };
    e.or_else(|| {
        matches!(dev, Deviation::Oadev | Deviation::Adev).then(|| simple(n_phase, m, alpha))
    })
    .filter(|e| e.is_finite() && *e > 0.0)
}

/// Chi-square quantile; Wilson–Hilferty for very large edf where the incomplete-gamma inversion
/// gains nothing (its relative error there is < 1e-9).
fn chi2_quantile(p: f64, k: f64) -> Option<f64> {
    if k > 1e5 {
        let z = statrs::function::erf::erfc_inv(2.0 * p) * -std::f64::consts::SQRT_2;
        let h = 2.0 / (9.0 * k);
        return Some(k * (1.0 - h + z * h.sqrt()).powi(3));
    }
    ChiSquared::new(k).ok().map(|c| c.inverse_cdf(p))
}

/// Confidence interval (lo, hi) of a deviation `dev` with `edf` degrees of freedom at two-sided
/// confidence `ci` (e.g. [`ONE_SIGMA`]).
pub fn interval(dev: f64, edf: f64, ci: f64) -> Option<(f64, f64)> {
    let p = (1.0 - ci).abs().min(ci.abs()) / 2.0;
    let lo_q = chi2_quantile(p, edf)?;
    let hi_q = chi2_quantile(1.0 - p, edf)?;
    if !(lo_q > 0.0 && hi_q > 0.0) {
        return None;
    }
    Some((dev * (edf / hi_q).sqrt(), dev * (edf / lo_q).sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_quantiles_are_accurate() {
        // For even k the CDF is closed form: P(χ² ≤ x) = 1 − e^{−x/2} Σ_{j<k/2} (x/2)^j / j!,
        // so the quantiles can be checked exactly.
        let cdf10 = |x: f64| {
            let h = x / 2.0;
            let mut term = 1.0;
            let mut s = 0.0;
            for j in 0..5 {
                if j > 0 {
                    term *= h / j as f64;
                }
                s += term;
            }
            1.0 - (-h).exp() * s
        };
        for p in [0.1587, 0.5, 0.8413] {
            let q = chi2_quantile(p, 10.0).unwrap();
            assert!((cdf10(q) - p).abs() < 1e-9, "{p} {q}");
        }
        // Large-k branch agrees with the exact inversion where both work.
        let k = 9e4;
        let exact = ChiSquared::new(k).unwrap().inverse_cdf(0.1587);
        let z = statrs::function::erf::erfc_inv(2.0 * 0.1587) * -std::f64::consts::SQRT_2;
        let h = 2.0 / (9.0 * k);
        let wh = k * (1.0 - h + z * h.sqrt()).powi(3);
        assert!(((exact - wh) / exact).abs() < 1e-8, "{exact} {wh}");
    }

    #[test]
    fn white_fm_oadev_edf_is_plausible() {
        // Large r: Table 2 asymptote 1/edf ≈ (a0 − a1/r)/r with a0 = 2/3 → edf ≈ 1.5 r.
        let e = greenhall(0, 2, 340, 4_896_001, true, false).unwrap();
        let r = (1.0 + (340.0 * (4_896_001.0 - 1020.0) / 340.0f64).floor()) / 340.0;
        assert!((e / (1.5 * r) - 1.0).abs() < 0.01, "{e}");
    }
}
