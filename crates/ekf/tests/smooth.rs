//! The offline RTS smoother: it must beat the forward filter where the filter drifts between
//! zero-velocity updates, on synthetic data with exact truth and on real PyShoe trials.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Truth, WalkSpec, walk};
use ekf::metrics;
use ekf::track::{self, TrackConfig};
use nalgebra::Vector3;

fn rms(
    states: &[ekf::NavState],
    truth: &[Truth],
    f: impl Fn(&ekf::NavState, &Truth) -> f64,
) -> f64 {
    let s: f64 = states.iter().zip(truth).map(|(a, b)| f(a, b).powi(2)).sum();
    (s / states.len() as f64).sqrt()
}

/// Fixed-seed synthetic walks whose error is dominated by accelerometer noise integrated over
/// each swing (0.3 m/s² per sample at 200 Hz, about ten times a good MEMS part): the smoother
/// uses the ZUPT at the end of each swing to correct the whole swing, so the smoothed position
/// and velocity are closer to the truth than the filtered ones. (The heading and position
/// random walk that no ZUPT observes stays: the position gain is modest, 5–15 %, the velocity
/// gain large, ≈ 40 %.)
#[test]
fn smoothing_lowers_the_error_on_simulated_walks() {
    let cfg = TrackConfig::default();
    for seed in [1, 2, 3] {
        let (imu, truth) = walk(&WalkSpec {
            strides: 20,
            turn: 0.15,
            gyro_noise: 0.005,
            acc_noise: 0.3,
            seed,
            ..WalkSpec::default()
        });
        let filt = track::track(&imu, &cfg).unwrap();
        let smooth = track::track_smoothed(&imu, &cfg).unwrap();
        assert_eq!(smooth.states.len(), imu.len());
        assert_eq!(smooth.stance, filt.stance);
        let pos = |a: &ekf::NavState, b: &Truth| (a.pos - b.pos).norm();
        let vel = |a: &ekf::NavState, b: &Truth| (a.vel - b.vel).norm();
        let (pf, ps) = (
            rms(&filt.states, &truth, pos),
            rms(&smooth.states, &truth, pos),
        );
        let (vf, vs) = (
            rms(&filt.states, &truth, vel),
            rms(&smooth.states, &truth, vel),
        );
        eprintln!(
            "seed {seed}: position RMS {pf:.4} -> {ps:.4} m, velocity {vf:.4} -> {vs:.4} m/s"
        );
        assert!(ps < pf, "seed {seed}: smoothed {ps} m vs filtered {pf} m");
        assert!(
            vs < 0.8 * vf,
            "seed {seed}: smoothed {vs} m/s vs filtered {vf} m/s"
        );
        // The last state has seen all the data in both passes: identical.
        assert_eq!(smooth.states.last(), filt.states.last());
    }
}

fn armse(name: &str, smooth: bool) -> f64 {
    let (imu, reference) = common::load_pyshoe(name);
    let cfg = TrackConfig::default();
    let tr = if smooth {
        track::track_smoothed(&imu, &cfg).unwrap()
    } else {
        track::track(&imu, &cfg).unwrap()
    };
    let t: Vec<f64> = tr.states.iter().map(|s| s.t).collect();
    let p: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.pos).collect();
    let v: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.vel).collect();
    metrics::evaluate(&t, &p, &v, &reference).unwrap().armse_2d
}

/// Real data. On the easy walk the smoother lowers ARMSE-2D (0.030 → 0.028 m); on the hard
/// trial, already at 0.026 m, it changes it by well under a millimetre (measured: +0.16 mm) —
/// a guard that smoothing does not break a good run. On the full 14-trial set it is NOT
/// uniformly better (docs/tracking.md: better median, worse mean, from missed stance phases).
#[test]
fn smoothing_on_pyshoe_trials() {
    let (f, s) = (
        armse("2017-12-15-18-00-13", false),
        armse("2017-12-15-18-00-13", true),
    );
    assert!(s < 0.95 * f, "easy trial: smoothed {s} m vs filtered {f} m");
    let (f, s) = (
        armse("2017-11-22-11-28-39", false),
        armse("2017-11-22-11-28-39", true),
    );
    assert!(
        (s - f).abs() < 0.001,
        "hard trial: smoothed {s} m vs filtered {f} m"
    );
}

#[test]
fn smoothing_the_paper_filter_is_refused() {
    let (imu, _) = walk(&WalkSpec {
        strides: 2,
        ..WalkSpec::default()
    });
    assert!(matches!(
        track::track_smoothed(&imu, &TrackConfig::paper()),
        Err(ekf::Error::Config(_))
    ));
}

/// A repeated row and a 0.2 s gap (lost packets) in mid-swing: the repeated row keeps its
/// twin's smoothed state, every state stays finite, and the part before the gap (smoothed on
/// its own: nothing is carried back across a gap) is still improved. After the gap the
/// smoother is NOT better here (docs/tracking.md): the filter holds its state over a gap, and
/// the first ZUPT after it misplaces the position, which the smoother then carries back to the
/// gap.
#[test]
fn smoothing_handles_gaps_and_repeated_rows() {
    let (mut imu, mut truth) = walk(&WalkSpec {
        strides: 20,
        turn: 0.15,
        gyro_noise: 0.005,
        acc_noise: 0.3,
        seed: 1,
        ..WalkSpec::default()
    });
    let d = imu[700];
    imu.insert(701, d);
    truth.insert(701, truth[700]);
    imu.drain(1500..1540);
    truth.drain(1500..1540);
    let cfg = TrackConfig::default();
    let filt = track::track(&imu, &cfg).unwrap();
    let smooth = track::track_smoothed(&imu, &cfg).unwrap();
    assert_eq!(filt.report.gaps, 1);
    assert_eq!(smooth.states[701], smooth.states[700]);
    assert!(
        smooth
            .states
            .iter()
            .all(|s| s.pos.iter().all(|x| x.is_finite()))
    );
    let pos = |a: &ekf::NavState, b: &Truth| (a.pos - b.pos).norm();
    let (pf, ps) = (
        rms(&filt.states[..1500], &truth[..1500], pos),
        rms(&smooth.states[..1500], &truth[..1500], pos),
    );
    assert!(
        ps < pf,
        "before the gap: smoothed {ps} m vs filtered {pf} m"
    );
}
