//! Accelerometer fit on synthetic poses from known parameters (paper eqs. 2–6).

mod common;

use calib::accel::{self, AccelOptions};
use calib::normfit;
use calib::{Error, Loss};
use common::*;
use nalgebra::{Matrix3, Vector3};

const G: f64 = 9.81;
/// Noise of one pose mean, m/s² (MMA8451Q ≈ 1.3 mg/√Hz·… averaged over ~1 s).
const SIGMA: f64 = 0.002;

fn poses(
    seed: u64,
    n: usize,
    s: &Matrix3<f64>,
    b: &Vector3<f64>,
) -> (Vec<[f64; 3]>, Vec<Vector3<f64>>) {
    let mut r = rng(seed);
    let mut meas = Vec::new();
    let mut truth = Vec::new();
    for _ in 0..n {
        let a = unit(&mut r) * G;
        meas.push(noisy(&mut r, s * (a + b), SIGMA));
        truth.push(a);
    }
    (meas, truth)
}

fn correct(f: &normfit::NormFit, m: &[f64; 3]) -> Vector3<f64> {
    f.triad.correction().unwrap() * Vector3::from(*m) - f.triad.b
}

#[test]
fn recovers_lower_triangular_parameters() {
    let mut r = rng(1);
    let s = lower_s(&mut r);
    let b = offset(&mut r, 0.3);
    let (m, _) = poses(2, 40, &s, &b);
    let f = normfit::fit(&m, &vec![G; m.len()], Loss::Huber).unwrap();
    assert!(f.fixed.is_empty(), "{:?}", f.fixed);
    for i in 0..3 {
        for j in 0..3 {
            let e = (f.triad.s[(i, j)] - s[(i, j)]).abs();
            assert!(
                e < 5.0 * f.s_std[(i, j)] + 1e-12,
                "S[{i}{j}] err {e} std {}",
                f.s_std[(i, j)]
            );
        }
        assert!((f.triad.b[i] - b[i]).abs() < 5.0 * f.b_std[i]);
    }
    // In-sample RMS close to the noise: a norm residual has the noise of one component.
    assert!(
        f.after.rms < 1.5 * SIGMA && f.after.rms > 0.5 * SIGMA,
        "rms {}",
        f.after.rms
    );
    assert!(f.before.rms > 10.0 * f.after.rms);
}

/// Recovered parameters lie within ±1 and ±2 reported standard errors as often as a
/// t-distribution with m − 9 degrees of freedom says (≈ 0.68 / 0.95 for 60 poses).
#[test]
fn standard_errors_are_calibrated() {
    let seeds = 300;
    let (mut in1, mut in2, mut total) = (0usize, 0usize, 0usize);
    for seed in 0..seeds {
        let mut r = rng(1000 + seed);
        let s = lower_s(&mut r);
        let b = offset(&mut r, 0.3);
        let (m, _) = poses(5000 + seed, 60, &s, &b);
        let f = normfit::fit(&m, &vec![G; m.len()], Loss::L2).unwrap();
        let mut check = |est: f64, truth: f64, se: f64| {
            let z = (est - truth).abs() / se;
            total += 1;
            in1 += usize::from(z <= 1.0);
            in2 += usize::from(z <= 2.0);
        };
        for (i, j) in [(0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2)] {
            check(f.triad.s[(i, j)], s[(i, j)], f.s_std[(i, j)]);
        }
        for i in 0..3 {
            check(f.triad.b[i], b[i], f.b_std[i]);
        }
    }
    let p1 = in1 as f64 / total as f64;
    let p2 = in2 as f64 / total as f64;
    // Tolerances: 3 binomial standard deviations with n = seeds (the 9 parameters of one seed are
    // correlated, so the effective sample size is taken as the number of seeds).
    let (e1, e2) = (0.678, 0.949);
    assert!(
        (p1 - e1).abs() < binomial_tol(e1, seeds as usize, 3.0),
        "1-sigma coverage {p1}"
    );
    assert!(
        (p2 - e2).abs() < binomial_tol(e2, seeds as usize, 3.0),
        "2-sigma coverage {p2}"
    );
}

/// Held-out orientations (not used by the fit) reach the noise floor in frame-free quantities:
/// norms and angles between pairs of corrected vectors. The truth here has a general S (with a
/// mounting rotation the norm criterion cannot see), so only frame-free checks are meaningful.
#[test]
fn held_out_poses_reach_noise_floor() {
    let mut r = rng(7);
    let s = general_s(&mut r);
    let b = offset(&mut r, 0.4);
    let (fit_m, _) = poses(8, 30, &s, &b);
    let f = normfit::fit(&fit_m, &vec![G; 30], Loss::Huber).unwrap();
    let (test_m, test_t) = poses(9, 200, &s, &b);
    let corr: Vec<Vector3<f64>> = test_m.iter().map(|m| correct(&f, m)).collect();
    let norm_rms = (corr.iter().map(|c| (c.norm() - G).powi(2)).sum::<f64>() / 200.0).sqrt();
    // Noise floor SIGMA plus the parameter error propagated to new poses (≈ √(9/30) SIGMA).
    assert!(norm_rms < 1.6 * SIGMA, "held-out norm rms {norm_rms}");
    let (mut se, mut sr) = (0.0, 0.0);
    for i in 0..199 {
        let ang_c = corr[i].angle(&corr[i + 1]);
        let ang_t = test_t[i].angle(&test_t[i + 1]);
        let ang_r = Vector3::from(test_m[i]).angle(&Vector3::from(test_m[i + 1]));
        se += (ang_c - ang_t).powi(2);
        sr += (ang_r - ang_t).powi(2);
    }
    let ang_rms = (se / 199.0).sqrt();
    // Angle noise of two vectors of length g with per-component noise SIGMA: ≈ SIGMA/g·√2 per
    // relevant component pair; allow 2× for parameter error.
    assert!(
        ang_rms < 2.0 * SIGMA / G * 2f64.sqrt(),
        "angle rms {ang_rms} rad"
    );
    assert!(
        (sr / 199.0).sqrt() > 5.0 * ang_rms,
        "raw angles must be clearly worse"
    );
}

/// The paper's 12 positions: 6 faces plus 45° tilts about x and y only. The x–y coupling has no
/// pose with both x and y gravity components, so the fit must name it and hold it at nominal.
#[test]
fn paper_twelve_positions_flag_xy_coupling() {
    let mut r = rng(11);
    let s = lower_s(&mut r);
    let b = offset(&mut r, 0.2);
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let dirs = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [0.0, h, h],
        [0.0, -h, h],
        [0.0, h, -h],
        [h, 0.0, h],
        [-h, 0.0, h],
        [h, 0.0, -h],
    ];
    let m: Vec<[f64; 3]> = dirs
        .iter()
        .map(|d| noisy(&mut r, s * (Vector3::from(*d) * G + b), SIGMA))
        .collect();
    let f = normfit::fit(&m, &[G; 12], Loss::L1).unwrap();
    assert_eq!(
        f.observability.unobservable,
        vec![normfit::PARAM_NAMES[1].to_string()]
    );
    assert_eq!(f.fixed, vec![normfit::PARAM_NAMES[1].to_string()]);
    assert_eq!(f.triad.s[(1, 0)], 0.0);
    assert!(f.s_std.iter().all(|v| v.is_finite()));
}

/// One bumped pose (0.3 m/s² off) barely moves the Huber and L1 fits but spoils L2.
#[test]
fn robust_losses_survive_a_bumped_pose() {
    let mut r = rng(21);
    let s = lower_s(&mut r);
    let b = offset(&mut r, 0.3);
    let (mut m, _) = poses(22, 30, &s, &b);
    m[5][0] += 0.3;
    let (clean, clean_t) = poses(23, 200, &s, &b);
    let _ = clean_t;
    let held_out = |f: &normfit::NormFit| {
        (clean
            .iter()
            .map(|c| (correct(f, c).norm() - G).powi(2))
            .sum::<f64>()
            / clean.len() as f64)
            .sqrt()
    };
    let l2 = held_out(&normfit::fit(&m, &[G; 30], Loss::L2).unwrap());
    for loss in [Loss::Huber, Loss::Cauchy, Loss::L1] {
        let e = held_out(&normfit::fit(&m, &[G; 30], loss).unwrap());
        assert!(e < 2.0 * SIGMA, "{loss:?} held-out {e}");
        assert!(e < 0.6 * l2, "{loss:?} {e} vs L2 {l2}");
    }
}

/// A continuous recording: static poses joined by smooth motion; the detector finds every pose.
#[test]
fn detector_finds_poses_in_continuous_recording() {
    let rate = 100.0;
    let mut r = rng(31);
    let s = lower_s(&mut r);
    let b = offset(&mut r, 0.3);
    let mut acc = Vec::new();
    let n_poses = 15;
    let mut dir = unit(&mut r);
    for k in 0..n_poses {
        for _ in 0..(3.0 * rate) as usize {
            acc.push(noisy(&mut r, s * (dir * G + b), 0.01));
        }
        if k + 1 < n_poses {
            let next = unit(&mut r);
            // 1.5 s transition with hand-like shaking (specific force is not gravity while moving).
            for i in 0..(1.5 * rate) as usize {
                let u = i as f64 / (1.5 * rate);
                let d = (dir * (1.0 - u) + next * u).normalize();
                let shake =
                    Vector3::new((20.0 * u).sin(), (17.0 * u).cos(), (23.0 * u).sin()) * 1.5;
                acc.push(noisy(&mut r, s * (d * G + shake + b), 0.01));
            }
            dir = next;
        }
    }
    let cal = accel::calibrate(
        &acc,
        rate,
        None,
        &AccelOptions {
            gravity: G,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(cal.intervals.len(), n_poses);
    assert!(cal.fit.after.rms < 0.003, "rms {}", cal.fit.after.rms);
    assert!(cal.loo_rms >= cal.fit.after.rms);
}

#[test]
fn bad_input_gets_clear_errors() {
    let mut r = rng(41);
    let (m, _) = poses(42, 8, &Matrix3::identity(), &Vector3::zeros());
    // Too few poses: a continuous recording with 8 poses.
    let mut acc = Vec::new();
    for p in &m {
        for _ in 0..300 {
            acc.push(noisy(&mut r, Vector3::from(*p), 0.01));
        }
        for i in 0..100 {
            acc.push([5.0 * (i as f64).sin(), 3.0, 9.0]);
        }
    }
    let e = accel::calibrate(&acc, 100.0, None, &AccelOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::TooFew {
                what: "static poses",
                found: 8,
                ..
            }
        ),
        "{e}"
    );
    acc[10][1] = f64::NAN;
    let e = accel::calibrate(&acc, 100.0, None, &AccelOptions::default()).unwrap_err();
    assert_eq!(
        e,
        Error::NonFinite {
            what: "accelerometer",
            index: 10
        }
    );
    // Saturation: a pose whose z reading sits at the 2 g full scale.
    let (m, _) = poses(43, 14, &Matrix3::identity(), &Vector3::zeros());
    let mut acc = Vec::new();
    let mut pose = Vec::new();
    for (k, p) in m.iter().enumerate() {
        for _ in 0..50 {
            let mut v = *p;
            if k == 3 {
                v[2] = 19.62;
            }
            acc.push(v);
            pose.push(k as f64);
        }
    }
    let opt = AccelOptions {
        full_scale: Some(19.62),
        ..Default::default()
    };
    let e = accel::calibrate(&acc, 100.0, Some(&pose), &opt).unwrap_err();
    assert!(matches!(e, Error::Saturated { axis: 2, .. }), "{e}");
    // Pose labels give the intervals directly.
    let ok = accel::calibrate(&acc[..], 100.0, Some(&pose), &AccelOptions::default());
    assert_eq!(ok.unwrap().intervals.len(), 14);
}
