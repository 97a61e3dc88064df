//! The optional ESKF aids: the zero-angular-rate update (ZARU) and magnetometer heading updates
//! with the magnetic disturbance test. Each must visibly help where it should, and a disturbed
//! field must be rejected rather than followed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{G, WalkSpec, walk};
use ekf::eskf::{Eskf, EskfConfig};
use ekf::mag::{MagConfig, MagReference};
use ekf::track::{self, Filter, TrackConfig};
use ekf::{ImuSample, align};
use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const RATE: f64 = 200.0;

/// `seconds` at rest, sensor z axis down, gyro bias `bias` (rad/s), white noise as the
/// synthetic walk's defaults.
fn at_rest(seconds: f64, bias: Vector3<f64>, seed: u64) -> Vec<ImuSample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (na, ng) = (
        Normal::new(0.0, 0.02).unwrap(),
        Normal::new(0.0, 0.005).unwrap(),
    );
    let mut v =
        |d: &Normal<f64>| Vector3::new(d.sample(&mut rng), d.sample(&mut rng), d.sample(&mut rng));
    (0..(seconds * RATE) as usize)
        .map(|k| {
            let acc = Vector3::new(0.0, 0.0, -G) + v(&na);
            let gyro = bias + v(&ng);
            ImuSample::new(k as f64 / RATE, acc, gyro)
        })
        .collect()
}

fn yaw(q: &UnitQuaternion<f64>) -> f64 {
    q.euler_angles().2
}

fn eskf_cfg(zaru: Option<f64>, mag: Option<MagConfig>) -> TrackConfig {
    TrackConfig {
        filter: Filter::Eskf(EskfConfig {
            zaru_std: zaru,
            mag,
            ..EskfConfig::default()
        }),
        ..TrackConfig::default()
    }
}

/// At rest a z-gyro bias is invisible to ZUPT (gravity is vertical, so heading does not couple
/// into velocity): the heading drifts by bias·time. ZARU measures the bias directly.
#[test]
fn zaru_estimates_the_gyro_bias_and_stops_heading_drift_at_rest() {
    let bias = Vector3::new(0.004, -0.003, 0.005);
    let t_end = 120.0;
    let imu = at_rest(t_end, bias, 3);

    let run = |zaru: Option<f64>| track::track(&imu, &eskf_cfg(zaru, None)).unwrap();
    let (plain, aided) = (run(None), run(Some(0.01)));
    let drift = |tr: &track::Track| {
        let q0 = tr.states[0].q_nb;
        yaw(&(tr.states.last().unwrap().q_nb * q0.inverse())).abs()
    };
    let (d_plain, d_aided) = (drift(&plain), drift(&aided));
    eprintln!("heading drift over {t_end} s: without ZARU {d_plain:.4} rad, with {d_aided:.4} rad");
    // Without ZARU: the full bias·time (0.6 rad), up to the noise (σ_g·√(T/rate) ≈ 4e-3 rad).
    assert!(
        (d_plain - bias.z * t_end).abs() < 0.05 * bias.z * t_end,
        "{d_plain}"
    );
    assert!(
        d_aided < 0.1 * d_plain,
        "with ZARU {d_aided} rad vs {d_plain} rad"
    );

    // The bias estimate itself, with the filter driven directly.
    let cfg = EskfConfig {
        zaru_std: Some(0.01),
        ..EskfConfig::default()
    };
    let mut e = Eskf::new(align::from_gravity(&imu[0].acc).unwrap(), G, cfg);
    let mut plain_e = Eskf::new(e.q_nb, G, EskfConfig::default());
    for w in imu.windows(2) {
        let dt = w[1].t - w[0].t;
        for f in [&mut e, &mut plain_e] {
            f.propagate_from(Some((&w[0].acc, &w[0].gyro)), &w[1].acc, &w[1].gyro, dt);
            f.zupt();
            f.zaru(&w[1].gyro);
        }
    }
    let err = (e.gyro_bias - bias).norm();
    eprintln!(
        "bias estimate {:?} (truth {:?}), error {err:.2e}",
        e.gyro_bias, bias
    );
    // The tight bias prior (3e-4 rad/s) against 24,000 ZARUs of σ 0.01 rad/s leaves a few %
    // of the bias unestimated; 20 % is a wide margin that still fails an absent update.
    assert!(err < 0.2 * bias.norm(), "ZARU bias error {err}");
    assert!(
        plain_e.gyro_bias.z.abs() < 1e-4,
        "ZUPT alone cannot see the z bias"
    );
}

fn mag_walk(disturbance: Option<(f64, f64, Vector3<f64>)>) -> (Vec<ImuSample>, Vec<common::Truth>) {
    walk(&WalkSpec {
        strides: 60,
        turn: 0.05,
        gyro_bias: Vector3::new(0.0, 0.0, 0.004),
        mag_field: Some(Vector3::new(20.0, 0.0, -45.0)),
        mag_disturbance: disturbance,
        seed: 5,
        ..WalkSpec::default()
    })
}

fn final_error(tr: &track::Track, truth: &[common::Truth]) -> f64 {
    (tr.states.last().unwrap().pos - truth.last().unwrap().pos).norm()
}

/// A long walk with an uncorrected z-gyro bias: the heading, hence the track, drifts; heading
/// updates from an undisturbed field hold it.
#[test]
fn mag_heading_stops_heading_drift_in_an_undisturbed_field() {
    let (imu, truth) = mag_walk(None);
    let plain = track::track(&imu, &eskf_cfg(None, None)).unwrap();
    let aided = track::track(&imu, &eskf_cfg(None, Some(MagConfig::default()))).unwrap();
    let (ep, ea) = (final_error(&plain, &truth), final_error(&aided, &truth));
    eprintln!("final error over 72 m: without mag {ep:.3} m, with {ea:.3} m");
    // docs/tracking.md: 7.3 m without, 0.06 m with (fixed seeds, so the figures repeat; the
    // bounds leave 0.04 m and 1 m for floating-point differences between platforms).
    assert!(
        ep > 6.3,
        "the bias must matter without the magnetometer: {ep} m"
    );
    assert!(
        ea < 0.1,
        "with mag {ea} m (documented 0.06 m) vs without {ep} m"
    );
}

/// A disturbance (a +25 µT field, e.g. steel nearby, for 40 s) changes the field norm by more
/// than 5 %: the test rejects those samples and the heading keeps to the gyro, while the same
/// filter without the test follows the disturbed field far off course.
#[test]
fn disturbed_field_is_rejected() {
    let d = Some((20.0, 60.0, Vector3::new(0.0, 25.0, 0.0)));
    let (imu, truth) = mag_walk(d);
    let (clean, _) = mag_walk(None);
    let mag = MagConfig::default();
    let no_test = MagConfig {
        norm_tol: f64::INFINITY,
        dip_tol: f64::INFINITY,
        ..mag
    };
    let guarded = track::track(&imu, &eskf_cfg(None, Some(mag))).unwrap();
    let blind = track::track(&imu, &eskf_cfg(None, Some(no_test))).unwrap();
    let clean_tr = track::track(&clean, &eskf_cfg(None, Some(mag))).unwrap();
    let (eg, eb, ec) = (
        final_error(&guarded, &truth),
        final_error(&blind, &truth),
        final_error(&clean_tr, &truth),
    );
    eprintln!("final error: guarded {eg:.3} m, no test {eb:.3} m, undisturbed {ec:.3} m");
    // docs/tracking.md: 0.035 m guarded, 31 m without the test (same margins as above).
    assert!(
        eb > 20.0,
        "the disturbance must matter without the test: {eb} m"
    );
    assert!(eg < 0.075, "guarded {eg} m (documented 0.035 m)");
    // Rejecting the field for 40 s leaves the heading to the (biased) gyro meanwhile; the
    // later clean samples pull it back, so the walk ends about as well as an undisturbed one.
    assert!(
        eg < 3.0 * ec.max(0.05),
        "guarded {eg} m vs undisturbed {ec} m"
    );

    // The test itself: every disturbed sample is rejected, undisturbed ones pass.
    let q0 = align::from_gravity(&imu[0].acc).unwrap();
    let r = MagReference::new(&imu[0].mag.unwrap(), &q0).unwrap();
    let mut rejected_in = 0;
    let mut passed_out = 0;
    let (mut n_in, mut n_out) = (0, 0);
    for (s, st) in imu.iter().zip(&guarded.states) {
        let ok = r.undisturbed(&s.mag.unwrap(), &st.q_nb, &mag);
        if s.t >= 20.0 && s.t < 60.0 {
            n_in += 1;
            rejected_in += usize::from(!ok);
        } else {
            n_out += 1;
            passed_out += usize::from(ok);
        }
    }
    eprintln!("rejected {rejected_in}/{n_in} disturbed, passed {passed_out}/{n_out} clean");
    assert_eq!(rejected_in, n_in);
    assert!(passed_out as f64 > 0.95 * n_out as f64);
}
