//! Magnetometer ellipsoid fits on synthetic data from known parameters (paper eqs. 9–10).

mod common;

use calib::Error;
use calib::mag::{self, MagFit};
use common::*;
use nalgebra::{Matrix3, Vector3};

const F: f64 = 48.0; // µT

fn cloud(
    s: &Matrix3<f64>,
    b: &Vector3<f64>,
    n: usize,
    sigma: f64,
    seed: u64,
) -> (Vec<[f64; 3]>, Vec<Vector3<f64>>) {
    let mut r = rng(seed);
    let mut m = Vec::new();
    let mut t = Vec::new();
    for _ in 0..n {
        let h = unit(&mut r) * F;
        m.push(noisy(&mut r, s * (h + b), sigma));
        t.push(h);
    }
    (m, t)
}

/// A strong soft-iron distortion: scales 0.8–1.25 and rotated axes.
fn soft_iron(seed: u64) -> Matrix3<f64> {
    let mut r = rng(seed);
    let q = rotation(&mut r).to_rotation_matrix().into_inner();
    let d = Matrix3::from_diagonal(&Vector3::new(0.8, 1.05, 1.25));
    q * d * q.transpose() * general_s(&mut r)
}

fn corrected(f: &MagFit, m: &[f64; 3]) -> Vector3<f64> {
    f.triad.correction().unwrap() * Vector3::from(*m) - f.triad.b
}

fn check_frame_free(f: &MagFit, test: &[[f64; 3]], truth: &[Vector3<f64>], sigma: f64) {
    let c: Vec<Vector3<f64>> = test.iter().map(|m| corrected(f, m)).collect();
    let norm_rms = (c.iter().map(|v| (v.norm() - F).powi(2)).sum::<f64>() / c.len() as f64).sqrt();
    assert!(
        norm_rms < 2.0 * sigma,
        "norm rms {norm_rms} µT (noise {sigma})"
    );
    let mut se = 0.0;
    for i in 0..c.len() - 1 {
        se += (c[i].angle(&c[i + 1]) - truth[i].angle(&truth[i + 1])).powi(2);
    }
    let ang = (se / (c.len() - 1) as f64).sqrt();
    assert!(ang < 3.0 * sigma / F, "angle rms {ang} rad");
    // Handedness: the triple product of corrected vectors keeps the sign of the truth's
    // (a reflection would keep norms and angles but flip every heading).
    for i in 0..c.len() - 2 {
        let tc = c[i].cross(&c[i + 1]).dot(&c[i + 2]);
        let tt = truth[i].cross(&truth[i + 1]).dot(&truth[i + 2]);
        if tt.abs() > 0.1 * F.powi(3) {
            assert_eq!(tc.signum(), tt.signum(), "handedness flipped at {i}");
        }
    }
    assert!(f.triad.s.determinant() > 0.0);
    let sym = f.triad.correction().unwrap();
    assert!(
        (sym - sym.transpose()).abs().max() < 1e-9 * sym.abs().max(),
        "soft iron symmetric"
    );
    assert!(
        sym.symmetric_eigenvalues().min() > 0.0,
        "soft iron positive definite"
    );
}

#[test]
fn svd_and_l1_fits_reach_noise_floor_on_held_out_samples() {
    let s = soft_iron(1);
    let b = Vector3::new(30.0, -12.0, 55.0);
    let sigma = 0.3;
    let (m, _) = cloud(&s, &b, 500, sigma, 2);
    let (test, truth) = cloud(&s, &b, 300, sigma, 3);
    for fit in [
        mag::fit_svd(&m, Some(F)).unwrap(),
        mag::fit_l1(&m, Some(F)).unwrap(),
    ] {
        check_frame_free(&fit, &test, &truth, sigma);
        assert!(!fit.constrained);
        assert!(fit.spread < 1.5 * sigma / F && fit.spread_before > 0.1);
    }
}

#[test]
fn normalised_output_has_unit_norm() {
    let s = soft_iron(4);
    let (m, _) = cloud(&s, &Vector3::new(5.0, 6.0, -7.0), 300, 0.2, 5);
    let f = mag::fit_svd(&m, None).unwrap();
    let mean = m.iter().map(|x| corrected(&f, x).norm()).sum::<f64>() / 300.0;
    assert!((mean - 1.0).abs() < 1e-3, "{mean}");
    assert!(f.after.rms < 2.0 * 0.2 / F);
}

/// Gross spikes (a few samples at 4× the field) ruin the L2 fit; the L1 LP keeps the clean spread.
#[test]
fn l1_survives_gross_outliers() {
    let s = soft_iron(6);
    let b = Vector3::new(-20.0, 10.0, 5.0);
    let sigma = 0.3;
    let (mut m, _) = cloud(&s, &b, 1000, sigma, 7);
    for k in [100, 555] {
        m[k] = [200.0, -150.0, 180.0];
    }
    let (test, truth) = cloud(&s, &b, 300, sigma, 8);
    let l1 = mag::fit_l1(&m, Some(F)).unwrap();
    check_frame_free(&l1, &test, &truth, sigma);
    let refined = mag::refine(&m, &l1, calib::Loss::Huber).unwrap();
    check_frame_free(&refined, &test, &truth, sigma);
    let robust = mag::fit_robust(&m, Some(F)).unwrap();
    check_frame_free(&robust, &test, &truth, sigma);
    assert_eq!(robust.rejected, 2, "exactly the two spikes are set aside");
    let l2_spread = match mag::fit_svd(&m, Some(F)) {
        Ok(f) => {
            let c: Vec<f64> = test.iter().map(|x| corrected(&f, x).norm()).collect();
            mag::relative_spread(&c)
        }
        Err(_) => f64::INFINITY,
    };
    let c: Vec<f64> = test.iter().map(|x| corrected(&l1, x).norm()).collect();
    let l1_spread = mag::relative_spread(&c);
    assert!(
        l2_spread > 3.0 * l1_spread,
        "L2 {l2_spread} vs L1 {l1_spread}"
    );
}

#[test]
fn planar_data_is_rejected() {
    let mut r = rng(9);
    let m: Vec<[f64; 3]> = (0..200)
        .map(|i| {
            let a = i as f64 * 0.05;
            noisy(
                &mut r,
                Vector3::new(40.0 * a.cos() + 3.0, 45.0 * a.sin(), 20.0),
                0.3,
            )
        })
        .collect();
    for e in [
        mag::fit_svd(&m, None).unwrap_err(),
        mag::fit_l1(&m, None).unwrap_err(),
    ] {
        assert!(
            matches!(e, Error::Degenerate(ref s) if s.contains("plane")),
            "{e}"
        );
    }
    let e = mag::fit_svd(&m[..10], None).unwrap_err();
    assert!(matches!(e, Error::TooFew { .. }));
    let mut bad = m.clone();
    bad[3][0] = f64::INFINITY;
    assert!(matches!(
        mag::fit_l1(&bad, None).unwrap_err(),
        Error::NonFinite { index: 3, .. }
    ));
}
