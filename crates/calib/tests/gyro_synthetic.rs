//! Gyroscope fits on synthetic data from known parameters (paper eqs. 7–8; imu_tk's method).

mod common;

use calib::accel::{self, AccelOptions};
use calib::gyro;
use calib::{Error, Loss};
use common::*;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Rotation-table segments: 9 rates −400…400 °/s about x, y and z (the paper's protocol).
fn table(
    s: &Matrix3<f64>,
    b: &Vector3<f64>,
    sigma: f64,
    seed: u64,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut r = rng(seed);
    let (mut m, mut refs) = (Vec::new(), Vec::new());
    for axis in 0..3 {
        for k in -4..=4 {
            let mut w = Vector3::zeros();
            w[axis] = (k as f64 * 100.0).to_radians();
            m.push(noisy(&mut r, s * (w + b), sigma));
            refs.push([w.x, w.y, w.z]);
        }
    }
    (m, refs)
}

#[test]
fn table_with_reference_vector_recovers_full_matrix() {
    let mut r = rng(1);
    let s = general_s(&mut r);
    let b = offset(&mut r, 0.02);
    let sigma = 1e-3;
    let (m, refs) = table(&s, &b, sigma, 2);
    let f = gyro::fit_table_vector(&m, &refs, Loss::Huber).unwrap();
    assert!(f.fixed.is_empty());
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (f.triad.s[(i, j)] - s[(i, j)]).abs() < 5.0 * f.s_std[(i, j)],
                "S{i}{j}"
            );
        }
        assert!((f.triad.b[i] - b[i]).abs() < 5.0 * f.b_std[i], "B{i}");
    }
    // Table III: component RMS after ≈ noise; before dominated by 3 % scale errors at 400 °/s.
    assert!(f.after.rms < 1.5 * sigma, "after {}", f.after.rms);
    assert!(f.before.rms > 50.0 * f.after.rms);
}

#[test]
fn table_scalar_criterion_names_unobservable_misalignment() {
    let mut r = rng(3);
    let s = lower_s(&mut r);
    let b = offset(&mut r, 0.02);
    let (m, refs) = table(&s, &b, 1e-3, 4);
    let rate: Vec<f64> = refs.iter().map(|v| Vector3::from(*v).norm()).collect();
    let keep: Vec<usize> = (0..m.len()).filter(|&i| rate[i] > 0.0).collect();
    let mk: Vec<[f64; 3]> = keep.iter().map(|&i| m[i]).collect();
    let rk: Vec<f64> = keep.iter().map(|&i| rate[i]).collect();
    let f = gyro::fit_table_scalar(&mk, &rk, Loss::L1).unwrap();
    // Rates only about the axes: no segment excites two axes, so the couplings are not determined.
    for k in [1, 3, 4] {
        assert!(
            f.observability
                .unobservable
                .contains(&calib::normfit::PARAM_NAMES[k].to_string())
                || f.observability
                    .poorly_conditioned
                    .contains(&calib::normfit::PARAM_NAMES[k].to_string()),
            "{:?}",
            f.observability
        );
    }
    for i in 0..3 {
        assert!((f.triad.s[(i, i)] - s[(i, i)]).abs() < 2e-3, "scale {i}");
    }
    let e = gyro::fit_table_scalar(&mk[..8], &rk[..8], Loss::L1).unwrap_err();
    assert!(matches!(
        e,
        Error::TooFew {
            what: "rate segments",
            ..
        }
    ));
}

/// Hand-rotation sequence: static poses joined by smooth rotations about random axes.
struct Session {
    t: Vec<f64>,
    acc: Vec<[f64; 3]>,
    gyro: Vec<[f64; 3]>,
}

fn session(
    sa: &Matrix3<f64>,
    ba: &Vector3<f64>,
    sg: &Matrix3<f64>,
    bg: &Vector3<f64>,
    seed: u64,
) -> Session {
    let rate = 200.0;
    let dt = 1.0 / rate;
    let mut r = rng(seed);
    let gw = Vector3::new(0.0, 0.0, 9.81);
    let mut q = rotation(&mut r);
    let mut out = Session {
        t: Vec::new(),
        acc: Vec::new(),
        gyro: Vec::new(),
    };
    let mut time = 0.0;
    let mut push = |q: &UnitQuaternion<f64>,
                    w: Vector3<f64>,
                    r: &mut rand_chacha::ChaCha8Rng,
                    out: &mut Session| {
        let f = q.inverse_transform_vector(&gw);
        out.acc.push(noisy(r, sa * (f + ba), 0.01));
        out.gyro.push(noisy(r, sg * (w + bg), 0.003));
        out.t.push(time);
        time += dt;
    };
    for k in 0..20 {
        for _ in 0..(2.0 * rate) as usize {
            push(&q, Vector3::zeros(), &mut r, &mut out);
        }
        if k == 19 {
            break;
        }
        let axis = unit(&mut r);
        let angle = r_angle(&mut r);
        let dur = 1.5;
        let n = (dur * rate) as usize;
        for i in 0..n {
            // ω(t) = ω̂ · sin²(π t/T) integrates to `angle` over T; sample at i, integrate finely.
            let w_at =
                |t: f64| axis * angle * 2.0 / dur * (std::f64::consts::PI * t / dur).sin().powi(2);
            push(&q, w_at(i as f64 * dt), &mut r, &mut out);
            for sub in 0..20 {
                let ts = i as f64 * dt + (sub as f64 + 0.5) * dt / 20.0;
                q *= UnitQuaternion::from_scaled_axis(w_at(ts) * dt / 20.0);
            }
        }
    }
    out
}

fn r_angle(r: &mut rand_chacha::ChaCha8Rng) -> f64 {
    use rand::Rng;
    r.random_range(1.2..3.0)
}

#[test]
fn imu_tk_method_recovers_gyro_in_accel_frame() {
    let mut r = rng(5);
    let sa = lower_s(&mut r);
    let ba = offset(&mut r, 0.2);
    let sg = general_s(&mut r);
    let bg = offset(&mut r, 0.03);
    let s = session(&sa, &ba, &sg, &bg, 6);
    let acal = accel::calibrate(
        &s.acc,
        200.0,
        None,
        &AccelOptions {
            gravity: 9.81,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(acal.intervals.len(), 20);
    let c = acal.fit.triad.correction().unwrap();
    let corrected: Vec<[f64; 3]> = s
        .acc
        .iter()
        .map(|a| (c * Vector3::from(*a) - acal.fit.triad.b).into())
        .collect();
    let f = gyro::fit_imu_tk(&s.gyro, &s.t, &corrected, &acal.intervals, Loss::Huber).unwrap();
    let rms_deg = f.after.rms.to_degrees();
    assert!(rms_deg < 0.1, "transition rms {rms_deg}°");
    assert!(f.before.rms.to_degrees() > 10.0 * rms_deg);
    // The accelerometer frame is the true body frame here (lower-triangular truth), so the gyro's
    // full S (scale, misalignment, mounting rotation) must come out.
    let e = (f.triad.s - sg).abs().max();
    assert!(e < 2e-3, "max |S − S_true| = {e}\n{}\n{}", f.triad.s, sg);
    assert!((f.triad.b - bg).abs().max() < 1e-3);
}

#[test]
fn imu_tk_needs_poses() {
    let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
    let z = vec![[0.0, 0.0, 9.81]; 100];
    let iv = vec![calib::detect::Interval { start: 0, end: 10 }];
    let e = gyro::fit_imu_tk(&z, &t, &z, &iv, Loss::L2).unwrap_err();
    assert!(matches!(e, Error::TooFew { .. }));
}
