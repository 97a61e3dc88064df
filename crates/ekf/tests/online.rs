//! The online tracker gives the batch driver's states, sample for sample, after its stated
//! delay; bad samples are rejected without disturbing it.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{WalkSpec, walk};
use ekf::detect::Detector;
use ekf::track::{self, OnlineTracker, TrackConfig};
use ekf::{Error, ImuSample, NavState};
use nalgebra::Vector3;

/// Pushes every sample, checks the delay, drains, and returns the states in sample order.
fn run_online(samples: &[ImuSample], cfg: &TrackConfig, rate: f64) -> Vec<NavState> {
    let mut trk = OnlineTracker::new(cfg, rate).unwrap();
    let lat = trk.latency_samples();
    let mut out = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let r = trk.push_sample(s).unwrap();
        assert_eq!(r.is_some(), i >= lat, "sample {i}, latency {lat}");
        if let Some(st) = r {
            assert_eq!(
                st.t,
                samples[i - lat].t,
                "output is the delayed sample's state"
            );
            out.push(st);
        }
    }
    while let Some(st) = trk.finish().unwrap() {
        out.push(st);
    }
    assert!(trk.finish().unwrap().is_none());
    out
}

/// A synthetic walk with a turn and a gyro bias, with an exact duplicate row and a 0.2 s gap
/// (lost packets) inserted so that every branch of the per-sample driver runs.
fn walk_with_glitches(rate_hz: f64) -> Vec<ImuSample> {
    let (mut imu, _) = walk(&WalkSpec {
        rate_hz,
        strides: 8,
        turn: 0.3,
        gyro_bias: Vector3::new(0.002, -0.001, 0.003),
        mag_field: Some(Vector3::new(20.0, 0.0, -45.0)),
        ..WalkSpec::default()
    });
    let d = imu[500];
    imu.insert(501, d);
    let gap = (0.2 * rate_hz) as usize;
    imu.drain(1500..1500 + gap);
    imu
}

fn configs() -> Vec<(&'static str, TrackConfig)> {
    let mut v = vec![
        ("eskf+adaptive", TrackConfig::default()),
        ("paper+gyro", TrackConfig::paper()),
    ];
    for (name, det) in [
        ("eskf+shoe", Detector::shoe_default()),
        ("eskf+gyro", Detector::paper_default()),
        (
            "eskf+are",
            Detector::Are {
                window: 0.05,
                threshold: 0.55,
            },
        ),
        (
            "eskf+mv",
            Detector::Mv {
                window: 0.05,
                threshold: 0.5,
            },
        ),
    ] {
        v.push((
            name,
            TrackConfig {
                detector: det,
                ..TrackConfig::default()
            },
        ));
    }
    v.push((
        "eskf+zaru+mag",
        TrackConfig {
            filter: ekf::track::Filter::Eskf(ekf::eskf::EskfConfig {
                zaru_std: Some(0.01),
                mag: Some(ekf::mag::MagConfig::default()),
                ..Default::default()
            }),
            ..TrackConfig::default()
        },
    ));
    v.push((
        "paper+adaptive",
        TrackConfig {
            detector: Detector::default(),
            ..TrackConfig::paper()
        },
    ));
    v
}

#[test]
fn online_matches_batch_on_synthetic_walk_for_every_detector_and_filter() {
    for rate in [200.0, 640.0] {
        let imu = walk_with_glitches(rate);
        let nominal = track::nominal_rate(&imu).unwrap();
        assert!((nominal - rate).abs() < 1e-6 * rate);
        for (name, cfg) in configs() {
            let batch = track::track(&imu, &cfg).unwrap();
            assert_eq!(batch.report.gaps, 1, "{name}");
            let online = run_online(&imu, &cfg, rate);
            assert_eq!(online.len(), imu.len(), "{name} at {rate} Hz");
            // Same arithmetic in the same order: identical, not merely close.
            for (k, (a, b)) in online.iter().zip(&batch.states).enumerate() {
                assert_eq!(a, b, "{name} at {rate} Hz, sample {k}");
            }
        }
    }
}

#[test]
fn online_matches_batch_on_a_real_pyshoe_trial() {
    let (imu, _) = common::load_pyshoe("2017-11-22-11-28-39");
    let rate = track::nominal_rate(&imu).unwrap();
    let cfg = TrackConfig::default();
    let batch = track::track(&imu, &cfg).unwrap();
    let online = run_online(&imu, &cfg, rate);
    assert_eq!(online, batch.states);
}

#[test]
fn recordings_shorter_than_the_delay_come_out_at_finish() {
    let imu = walk_with_glitches(200.0);
    for n in [1, 2, 7, 30, 150] {
        let short = &imu[..n];
        let cfg = TrackConfig::default();
        let batch = track::track(short, &cfg).unwrap();
        let online = run_online(short, &cfg, 200.0);
        assert_eq!(online, batch.states, "{n} samples");
    }
}

#[test]
fn latency_is_the_detector_look_ahead() {
    // Adaptive at 640 Hz: span 1.25 s -> ±400 samples, SHOE window 16 -> +7.
    let t = OnlineTracker::new(&TrackConfig::default(), 640.0).unwrap();
    assert_eq!(t.latency_samples(), 407);
    // Gyro norm has no look-ahead: only the 0.1 s alignment window (64 samples) delays.
    let t = OnlineTracker::new(&TrackConfig::paper(), 640.0).unwrap();
    assert_eq!(t.latency_samples(), 63);
}

#[test]
fn bad_samples_are_rejected_and_the_tracker_goes_on() {
    let imu = walk_with_glitches(200.0);
    let cfg = TrackConfig::default();
    let mut trk = OnlineTracker::new(&cfg, 200.0).unwrap();
    let mut out = Vec::new();
    for (i, s) in imu.iter().enumerate() {
        if i == 300 {
            let bad = ImuSample {
                acc: Vector3::new(0.0, f64::NAN, 9.8),
                ..*s
            };
            let e = trk.push_sample(&bad).unwrap_err();
            assert!(matches!(
                e,
                Error::NonFinite {
                    index: 300,
                    field: "ay",
                    ..
                }
            ));
            let back = ImuSample { t: s.t - 1.0, ..*s };
            let e = trk.push_sample(&back).unwrap_err();
            assert!(matches!(e, Error::NonIncreasingTime { index: 300, .. }));
            assert!(e.to_string().contains("sample 300"), "{e}");
        }
        if let Some(st) = trk
            .push(
                s.t,
                [s.acc.x, s.acc.y, s.acc.z],
                [s.gyro.x, s.gyro.y, s.gyro.z],
                None,
            )
            .unwrap()
        {
            out.push(st);
        }
    }
    while let Some(st) = trk.finish().unwrap() {
        out.push(st);
    }
    assert!(trk.push_sample(&imu[0]).is_err(), "push after finish");
    let batch = track::track(&imu, &cfg).unwrap();
    assert_eq!(out, batch.states);
    assert_eq!(trk.report().gaps, 1);
    assert_eq!(trk.report().duplicates, 1);
}

#[test]
fn offline_only_options_and_bad_rates_are_refused() {
    let cfg = TrackConfig {
        gyro_bias_from_rest: true,
        ..TrackConfig::default()
    };
    assert!(matches!(
        OnlineTracker::new(&cfg, 640.0),
        Err(Error::Config(_))
    ));
    for r in [0.0, -1.0, f64::NAN] {
        assert!(OnlineTracker::new(&TrackConfig::default(), r).is_err());
    }
}

#[test]
fn zero_specific_force_at_start_is_an_error_not_a_panic() {
    let z = Vector3::zeros();
    let mut trk = OnlineTracker::new(&TrackConfig::paper(), 100.0).unwrap();
    let mut err = None;
    for k in 0..200 {
        if let Err(e) = trk.push_sample(&ImuSample::new(k as f64 * 0.01, z, z)) {
            err = Some(e);
            break;
        }
    }
    assert!(matches!(err, Some(Error::Config(_))), "{err:?}");
}

#[test]
fn spans_longer_than_the_online_limit_are_refused_not_allocated() {
    use ekf::detect::AdaptiveConfig;
    let adaptive = |span: f64| TrackConfig {
        detector: Detector::Adaptive(AdaptiveConfig {
            span,
            ..AdaptiveConfig::default()
        }),
        ..TrackConfig::default()
    };
    let e = OnlineTracker::new(&adaptive(1e12), 640.0)
        .err()
        .expect("refused");
    assert!(matches!(e, Error::Config(_)), "{e}");
    assert!(e.to_string().contains("adaptive span"), "{e}");
    let cfg = TrackConfig {
        align_window: 1e300,
        ..TrackConfig::default()
    };
    let e = OnlineTracker::new(&cfg, 640.0).err().expect("refused");
    assert!(e.to_string().contains("alignment window"), "{e}");
    // A long but sane span still builds (the limit is in samples, not seconds).
    assert!(OnlineTracker::new(&adaptive(60.0), 640.0).is_ok());
}
