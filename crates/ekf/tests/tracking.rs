//! Properties a user of the tracker relies on, on synthetic data with exact truth and on two
//! real PyShoe VICON trials (tests/data, see its README).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{WalkSpec, walk};
use ekf::detect::Detector;
use ekf::metrics;
use ekf::track::{self, Filter, TrackConfig};
use ekf::{Error, ImuSample};
use nalgebra::{UnitQuaternion, Vector3};

fn final_error(tr: &track::Track, truth: &[common::Truth]) -> f64 {
    let (Some(a), Some(b)) = (tr.states.last(), truth.last()) else {
        return f64::INFINITY;
    };
    (a.pos - b.pos).norm()
}

/// Ten minutes at rest with MEMS-grade noise: the position must stay within a bound derived
/// from the noise (see the comment), for both filters.
#[test]
fn static_ten_minutes_stays_put() {
    let spec = WalkSpec {
        strides: 0,
        ..WalkSpec::default()
    };
    // walk() with no strides gives 2 s of rest; build 10 min by repeating the generator's rest
    // with fresh noise.
    let rate = spec.rate_hz;
    let n = (600.0 * rate) as usize;
    let mut imu = Vec::with_capacity(n);
    let mut seed = 1;
    while imu.len() < n {
        let (chunk, _) = walk(&WalkSpec {
            seed,
            ..WalkSpec {
                strides: 0,
                ..WalkSpec::default()
            }
        });
        let t0 = imu.len() as f64 / rate;
        imu.extend(chunk.into_iter().map(|s| ImuSample { t: s.t + t0, ..s }));
        seed += 1;
    }
    imu.truncate(n);
    // Each ZUPT leaves a velocity error of order σ_zupt·(small) and the accelerometer noise adds
    // 0.02 m/s² · dt = 1e-4 m/s per step, so the position walks by ~dt·1e-4 m per step:
    // √120000 · 5e-7 ≈ 2e-4 m after 10 minutes. 0.01 m is a 50× margin; without ZUPT the same
    // data drift by metres.
    for cfg in [TrackConfig::default(), TrackConfig::paper()] {
        let tr = track::track(&imu, &cfg).unwrap();
        let worst = tr.states.iter().map(|s| s.pos.norm()).fold(0.0, f64::max);
        assert!(worst < 0.01, "{:?}: drifted {worst} m", cfg.filter);
        assert!(
            tr.report.stance_fraction > 0.999,
            "{}",
            tr.report.stance_fraction
        );
    }
    let no_zupt = TrackConfig {
        detector: Detector::GyroNorm { threshold: 1e-9 },
        ..TrackConfig::default()
    };
    let tr = track::track(&imu, &no_zupt).unwrap();
    let drift = tr.states.last().map(|s| s.pos.norm()).unwrap_or(0.0);
    assert!(
        drift > 1.0,
        "without ZUPT the noise alone should drift metres, got {drift}"
    );
}

/// Rotating the sensor about its own origin (turning it over by hand) must not move it.
#[test]
fn rotations_at_rest_keep_position() {
    let rate = 200.0;
    let dt = 1.0 / rate;
    let g = common::G;
    // 1 s still, then 3 s of rotation about a slowly changing axis at up to 2 rad/s, 1 s still.
    let mut q = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 2.5); // arbitrary mounting
    let mut imu = Vec::new();
    for k in 0..(5.0 * rate) as usize {
        let t = k as f64 * dt;
        let w = if (1.0..4.0).contains(&t) {
            let u = (t - 1.0) / 3.0;
            let mag = 2.0 * (std::f64::consts::PI * u).sin().powi(2);
            Vector3::new((3.0 * t).cos(), (2.0 * t).sin(), 0.7).normalize() * mag
        } else {
            Vector3::zeros()
        };
        // Rate constant over each step and sampled at its end; the attitude at the sample is
        // exact, and the specific force is the gravity reaction seen in the body frame.
        if k > 0 {
            q *= UnitQuaternion::from_scaled_axis(w * dt);
        }
        let f = q.inverse() * Vector3::new(0.0, 0.0, g);
        imu.push(ImuSample::new(t, f, w));
    }
    // The rotating phase is not stance, so only correct mechanisation keeps the position. The
    // rate is piecewise constant here, so the sample-and-hold step is the exact one.
    let hold = |mut c: TrackConfig| {
        c.trapezoid = false;
        c
    };
    for cfg in [hold(TrackConfig::default()), hold(TrackConfig::paper())] {
        let tr = track::track(&imu, &cfg).unwrap();
        let worst = tr.states.iter().map(|s| s.pos.norm()).fold(0.0, f64::max);
        assert!(worst < 0.02, "{:?}: moved {worst} m", cfg.filter);
        let last = tr.states.last().unwrap();
        // Attitude tracked: final up direction equals the measured specific force direction.
        let up = last.q_nb * imu.last().unwrap().acc.normalize();
        assert!((up - Vector3::z()).norm() < 1e-3, "{up}");
    }
}

/// Every field, NaN and both infinities, is named; the largest finite values pass. (The check
/// sums x · 0 over the fields before it looks for a culprit, so this covers both of its paths.)
#[test]
fn every_non_finite_field_is_named_and_large_finite_values_pass() {
    let (imu, _) = walk(&WalkSpec {
        strides: 1,
        ..WalkSpec::default()
    });
    let fields = ["t", "ax", "ay", "az", "gx", "gy", "gz", "mx", "my", "mz"];
    let set = |s: &mut ImuSample, k: usize, v: f64| match k {
        0 => s.t = v,
        1..=3 => s.acc[k - 1] = v,
        4..=6 => s.gyro[k - 4] = v,
        _ => {
            let mut m = s.mag.unwrap_or_else(Vector3::zeros);
            m[k - 7] = v;
            s.mag = Some(m);
        }
    };
    for (k, name) in fields.iter().enumerate() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut v = imu[..40].to_vec();
            set(&mut v[20], k, bad);
            match track::validate(&v) {
                Err(Error::NonFinite { index, field, .. }) => {
                    assert_eq!((index, field), (20, *name), "{bad}")
                }
                other => panic!("{name} = {bad}: {other:?}"),
            }
        }
    }
    // ±f64::MAX in every value but time (which must increase): x · 0 is still 0.
    let mut v = imu[..40].to_vec();
    for k in 1..fields.len() {
        set(&mut v[20], k, if k % 2 == 0 { f64::MAX } else { -f64::MAX });
    }
    assert_eq!(track::validate(&v).ok(), Some(0));
}

#[test]
fn nan_gets_a_clear_error() {
    let (mut imu, _) = walk(&WalkSpec {
        strides: 1,
        ..WalkSpec::default()
    });
    imu[17].gyro.y = f64::NAN;
    let e = track::track(&imu, &TrackConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                index: 17,
                field: "gy",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("sample 17: gy"), "{e}");
}

#[test]
fn non_increasing_time_gets_a_clear_error() {
    let (mut imu, _) = walk(&WalkSpec {
        strides: 1,
        ..WalkSpec::default()
    });
    imu[40].t = imu[39].t; // same time, different values
    let e = track::track(&imu, &TrackConfig::default()).unwrap_err();
    assert!(
        matches!(e, Error::NonIncreasingTime { index: 40, .. }),
        "{e:?}"
    );
    imu[40].t = imu[39].t - 0.001;
    let e = track::track(&imu, &TrackConfig::default()).unwrap_err();
    assert!(e.to_string().contains("does not increase"), "{e}");
    assert!(matches!(
        track::track(&[], &TrackConfig::default()),
        Err(Error::Empty)
    ));
}

#[test]
fn exact_duplicate_rows_are_tolerated_and_keep_one_row_per_sample() {
    let (mut imu, _) = walk(&WalkSpec {
        strides: 2,
        ..WalkSpec::default()
    });
    let dup = imu[100];
    imu.insert(101, dup);
    let tr = track::track(&imu, &TrackConfig::default()).unwrap();
    assert_eq!(tr.states.len(), imu.len());
    assert_eq!(tr.report.duplicates, 1);
    assert_eq!(tr.states[100].pos, tr.states[101].pos);
}

/// A gap (lost packets) is not integrated over: the track continues and is counted.
#[test]
fn gaps_are_reported_and_do_not_blow_up() {
    let (imu, truth) = walk(&WalkSpec {
        strides: 10,
        ..WalkSpec::default()
    });
    // Drop 0.3 s in the middle of a stance phase (stride 5 starts at 1 + 5·1.1 s).
    let t0 = 1.0 + 5.0 * 1.1 + 0.05;
    let (kept, kept_truth): (Vec<_>, Vec<_>) = imu
        .iter()
        .zip(&truth)
        .filter(|(s, _)| !(s.t > t0 && s.t < t0 + 0.3))
        .map(|(s, t)| (*s, *t))
        .unzip();
    let tr = track::track(&kept, &TrackConfig::default()).unwrap();
    assert_eq!(tr.report.gaps, 1);
    assert!(
        (tr.report.gap_time - 0.305).abs() < 0.011,
        "{}",
        tr.report.gap_time
    );
    let e = final_error(&tr, &kept_truth);
    assert!(e < 0.25, "final error {e} m after a gap in stance");
}

/// Fixed-seed synthetic walk, PyShoe-like mounting, gyro bias: the default ESKF and the paper's
/// filter end within 1 % of the 24 m distance; turning off ZUPT (Fig. 29) is far worse.
#[test]
fn synthetic_walk_with_truth() {
    let spec = WalkSpec {
        strides: 20,
        turn: 0.15,
        gyro_bias: Vector3::new(0.002, -0.001, 0.0015),
        ..WalkSpec::default()
    };
    let (imu, truth) = walk(&spec);
    let dist = 20.0 * spec.stride_len;

    // The z-gyro bias is unobservable from ZUPTs (heading drifts with it), so it is taken from
    // the initial 1 s rest, as a user with an uncalibrated gyro would.
    let with_rest_bias = |mut c: TrackConfig| {
        c.gyro_bias_from_rest = true;
        c
    };
    let eskf = track::track(&imu, &with_rest_bias(TrackConfig::default())).unwrap();
    let e_eskf = final_error(&eskf, &truth);
    assert!(e_eskf < 0.01 * dist, "ESKF final error {e_eskf} m");

    // The paper's filter, with a stance detector that does not clip lift-off and landing. (Its
    // own ‖ω‖ < 0.6 rad/s rule ends 0.8 m off here: in this synthetic gait the foot starts to
    // translate as it starts to rotate, so low-rate samples are still moving; a real heel-off
    // rotates first.)
    let paper_cfg = TrackConfig {
        detector: Detector::default(),
        ..with_rest_bias(TrackConfig::paper())
    };
    let paper = track::track(&imu, &paper_cfg).unwrap();
    let e_paper = final_error(&paper, &truth);
    assert!(
        e_paper < 0.01 * dist,
        "paper filter final error {e_paper} m"
    );

    let no_zupt = TrackConfig {
        detector: Detector::GyroNorm { threshold: 1e-9 },
        ..paper_cfg
    };
    let free = track::track(&imu, &no_zupt).unwrap();
    let e_free = final_error(&free, &truth);
    assert!(
        e_free > 10.0 * e_paper.max(0.05),
        "no-ZUPT {e_free} m vs ZUPT {e_paper} m"
    );

    // ARMSE-2D against the truth is small too (metric plumbing on a known answer).
    let t: Vec<f64> = eskf.states.iter().map(|s| s.t).collect();
    let p: Vec<Vector3<f64>> = eskf.states.iter().map(|s| s.pos).collect();
    let v: Vec<Vector3<f64>> = eskf.states.iter().map(|s| s.vel).collect();
    let r: Vec<Vector3<f64>> = truth.iter().map(|s| s.pos).collect();
    let m = metrics::evaluate(&t, &p, &v, &r).unwrap();
    assert!(m.armse_2d < 0.1, "{m:?}");
    assert!((m.path_length_2d - dist).abs() < 0.01 * dist, "{m:?}");
}

/// The detectors all find the stance phases of the synthetic walk.
#[test]
fn every_detector_finds_stance() {
    let spec = WalkSpec {
        strides: 10,
        ..WalkSpec::default()
    };
    let (imu, truth) = walk(&spec);
    // Within ~20 ms of lift-off and landing the foot moves slower than 0.2 m/s and hardly
    // rotates: calling that stance is harmless and every detector does it.
    let moving: Vec<bool> = truth.iter().map(|t| t.vel.norm() > 0.2).collect();
    for det in [
        Detector::default(),
        Detector::paper_default(),
        Detector::shoe_default(),
        Detector::Are {
            window: 0.025,
            threshold: 0.05,
        },
        Detector::Mv {
            window: 0.05,
            threshold: 0.5,
        },
    ] {
        let mut st = Vec::new();
        ekf::detect::detect(&imu, 200.0, common::G, &det, &mut st).unwrap();
        let false_stance = st.iter().zip(&moving).filter(|(s, m)| **s && **m).count();
        let true_rest = truth.iter().filter(|t| t.vel.norm() == 0.0).count();
        let found_rest = st
            .iter()
            .zip(&truth)
            .filter(|(s, t)| **s && t.vel.norm() == 0.0)
            .count();
        assert!(
            false_stance < imu.len() / 100,
            "{det:?}: {false_stance} moving samples called stance"
        );
        assert!(
            found_rest as f64 > 0.8 * true_rest as f64,
            "{det:?}: found {found_rest} of {true_rest}"
        );
    }
}

fn pyshoe_armse(name: &str, cfg: &TrackConfig) -> f64 {
    let (imu, reference) = common::load_pyshoe(name);
    let tr = track::track(&imu, cfg).unwrap();
    let t: Vec<f64> = tr.states.iter().map(|s| s.t).collect();
    let p: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.pos).collect();
    let v: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.vel).collect();
    metrics::evaluate(&t, &p, &v, &reference).unwrap().armse_2d
}

/// Real data: the default configuration on two PyShoe VICON trials. 2017-12-15-18-00-13 is an
/// easy walk (pyshoe oracle 0.027 m, fixed threshold 0.044 m); on 2017-11-22-11-28-39 every
/// fixed threshold fails (pyshoe fixed 0.295 m, gaitmap 0.286 m; oracle 0.014 m) and the
/// adaptive detector must not.
#[test]
fn pyshoe_trials_meet_bounds_with_defaults() {
    let cfg = TrackConfig::default();
    let easy = pyshoe_armse("2017-12-15-18-00-13", &cfg);
    let hard = pyshoe_armse("2017-11-22-11-28-39", &cfg);
    eprintln!("ARMSE-2D easy {easy:.4} m, hard {hard:.4} m");
    // docs/tracking.md's table: 0.030 m and 0.026 m; the bounds allow 5 mm for floating-point
    // differences between platforms (the run is deterministic).
    assert!(
        easy < 0.035,
        "easy trial ARMSE-2D {easy} m (documented 0.030 m)"
    );
    assert!(
        hard < 0.031,
        "hard trial ARMSE-2D {hard} m (documented 0.026 m)"
    );
    // The fixed pyshoe threshold in the same filter fails the hard trial: the bound is one that
    // a non-adaptive detector does not meet.
    let fixed = TrackConfig {
        detector: Detector::shoe_default(),
        ..TrackConfig::default()
    };
    assert!(pyshoe_armse("2017-11-22-11-28-39", &fixed) > 0.15);
    let _ = Filter::Eskf(Default::default());
}
