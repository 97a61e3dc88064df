//! Tracking of the device model's walk (three laps, ~60 m): with the calibration fitted on the
//! same unit's cube experiment, the trajectory follows the true path to centimetres; without it
//! the uncalibrated gyro bias makes it drift by metres.

mod common;

use std::path::Path;

use calib::file::CalibrationFile;
use common::{quiet, sim};
use offline::calibrate::{self, CalibrateOptions, GyroMethod, Kind};
use offline::track::{self, DetectorKind, FilterKind, TrackOptions};

const SEED: u64 = 41;

fn calibration() -> CalibrationFile {
    let (_, cube) = sim("cube", SEED, &[]);
    let rec = &cube.simulated.recording;
    let mut cal = CalibrationFile::default();
    let name = Path::new("cube");
    for (kind, gyro_method) in [
        (Kind::Accel, GyroMethod::Auto),
        (Kind::Gyro, GyroMethod::ImuTk),
    ] {
        let opts = CalibrateOptions {
            gyro_method,
            ..Default::default()
        };
        let c = calibrate::calibrate(kind, rec, name, &cal, Path::new("cal"), &opts, &mut quiet())
            .unwrap();
        c.merge_into(&mut cal);
    }
    cal
}

#[test]
fn the_calibrated_walk_follows_the_truth() {
    let (_, walk) = sim("walk", SEED, &[]);
    let mut rec = walk.simulated.recording.clone();
    // Lost packets are jumps in t; the truth is taken at each row's own sample instant.
    assert!(rec.meta("samples_missing").unwrap() != "0");
    let truth = walk.truth_positions();
    assert!(truth.iter().all(|p| p.iter().all(|x| x.is_finite())));
    for (a, name) in ["x", "y", "z"].into_iter().enumerate() {
        rec.push_column(name, truth.iter().map(|p| p[a]).collect())
            .unwrap();
    }
    let cal = calibration();
    let input = Path::new("walk.csv");
    let opts = TrackOptions::default();
    let tracked = track::track(&rec, input, Some(&cal), &opts, &mut quiet()).unwrap();
    assert_eq!(tracked.samples, rec.len());
    assert_eq!(tracked.track.states.len(), rec.len());
    assert!(!tracked.footfalls().is_empty());
    // The input's own x y z columns are the reference.
    let reference = track::reference(&rec, None).unwrap().unwrap();
    let e = track::evaluate(&tracked, &reference).unwrap();
    let m = e.metrics;
    assert!((m.path_length_2d - tracked.path_length_2d()).abs() < 0.02 * m.path_length_2d);
    assert!(m.path_length_2d > 50.0, "{m:?}");
    assert!(m.armse_2d < 0.05 && m.final_error_2d < 0.2, "{m:?}");
    assert_eq!(e.aligned_estimate.len(), rec.len());

    // Uncalibrated, the same walk is off by far more.
    let raw = track::track(&rec, input, None, &opts, &mut quiet()).unwrap();
    let m_raw = track::evaluate(&raw, &reference).unwrap().metrics;
    assert!(m_raw.armse_2d > 10.0 * m.armse_2d, "{m_raw:?} vs {m:?}");

    // The paper's filter runs on the same input with its own detector.
    let paper = TrackOptions {
        filter: FilterKind::Paper,
        ..Default::default()
    };
    let p = track::track(&rec, input, Some(&cal), &paper, &mut quiet()).unwrap();
    assert_eq!(p.filter_label(), "paper filter");
    assert!(matches!(
        p.config.detector,
        ekf::detect::Detector::GyroNorm { .. }
    ));
}

#[test]
fn the_trajectory_file_reads_back_and_options_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (_, walk) = sim("walk", SEED, &["duration_s=10"]);
    let rec = &walk.simulated.recording;
    let tracked = track::track(
        rec,
        Path::new("w"),
        None,
        &TrackOptions::default(),
        &mut quiet(),
    )
    .unwrap();
    let out = dir.path().join("traj.csv");
    track::write_trajectory(&out, &tracked).unwrap();
    let back = recording::Recording::read_csv(&out, &Default::default()).unwrap();
    assert_eq!(back.len(), rec.len());
    let x = back.column("x").unwrap();
    for (s, x) in tracked.track.states.iter().zip(x) {
        assert_eq!(s.pos.x.to_bits(), x.to_bits());
    }
    assert_eq!(back.meta("smoothed"), Some("false"));
    // A reference with its own time line is interpolated onto the input's.
    let mut r = recording::Recording::new();
    r.push_column("t", vec![0.0, 100.0]).unwrap();
    for c in ["x", "y", "z"] {
        r.push_column(c, vec![0.0, 100.0]).unwrap();
    }
    let p = track::reference(rec, Some(&r)).unwrap().unwrap();
    let t = rec.column("t").unwrap();
    assert_eq!(p.len(), rec.len());
    assert!((p[1000][0] - t[1000]).abs() < 1e-12);
    // Option combinations the filters do not have are refused before any work.
    let bad = TrackOptions {
        filter: FilterKind::Paper,
        zaru: Some(0.01),
        ..Default::default()
    };
    assert!(track::config(&bad).is_err());
    let bad = TrackOptions {
        detector: Some(DetectorKind::Adaptive),
        threshold: Some(1.0),
        ..Default::default()
    };
    assert!(track::config(&bad).is_err());
    assert_eq!("mv".parse::<DetectorKind>().unwrap(), DetectorKind::Mv);
    assert_eq!(FilterKind::Eskf.to_string(), "eskf");
}
