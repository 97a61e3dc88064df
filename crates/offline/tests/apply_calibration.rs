//! A calibration applied to a recording: the inverse model per sample (what the daemon's live
//! correction computes too), sections without their columns noted, nothing applied an error.

mod common;

use std::path::Path;

use calib::file::{CalibrationFile, TriadSection};
use calib::triad::Triad;
use common::quiet;
use nalgebra::{Matrix3, Vector3};
use offline::apply::{self, ApplyOptions};
use offline::notice::{Level, Notice};
use recording::Recording;

fn section(t: &Triad) -> TriadSection {
    TriadSection::from_triad(t)
}

fn imu_recording(raw: [f64; 3]) -> Recording {
    let mut rec = Recording::new();
    rec.push_column("t", vec![0.0, 0.01, 0.02]).unwrap();
    for (a, c) in ["ax", "ay", "az"].into_iter().enumerate() {
        // The middle row is "no sample": it stays empty.
        rec.push_column(c, vec![raw[a], f64::NAN, raw[a]]).unwrap();
    }
    rec
}

#[test]
fn the_inverse_model_is_applied_per_sample_and_empty_cells_stay_empty() {
    let t = Triad {
        s: Matrix3::new(1.02, 0.01, -0.003, 0.0, 0.98, 0.004, 0.0, 0.0, 1.01),
        b: Vector3::new(0.1, -0.2, 0.05),
    };
    let truth = Vector3::new(0.3, -9.7, 1.2);
    let raw: [f64; 3] = t.measure(&truth).into();
    let cal = CalibrationFile {
        accel: Some(section(&t)),
        mag: Some(section(&t)),
        ..Default::default()
    };
    let mut notices: Vec<Notice> = Vec::new();
    let out = apply::apply(
        &cal,
        Path::new("cal.toml"),
        imu_recording(raw),
        Path::new("rec.csv"),
        &ApplyOptions::default(),
        &mut |n| notices.push(n),
    )
    .unwrap();
    assert_eq!(out.sections, ["accel"]);
    for (a, c) in ["ax", "ay", "az"].into_iter().enumerate() {
        let v = out.recording.column(c).unwrap();
        assert!((v[0] - truth[a]).abs() < 1e-12 && (v[2] - truth[a]).abs() < 1e-12);
        assert!(v[1].is_nan());
    }
    assert_eq!(out.recording.meta("calibrated"), Some("cal.toml (accel)"));
    assert_eq!(
        notices,
        [Notice::note(
            "cal.toml has a [mag] section but rec.csv has no mx/my/mz columns"
        )]
    );
    assert_eq!(notices[0].to_string(), format!("note: {}", notices[0].text));
    // The shared helper is the same arithmetic.
    let mut v = vec![raw];
    apply::correct(&section(&t), &mut v).unwrap();
    let col = |c: &str| out.recording.column(c).unwrap()[0];
    assert_eq!(v[0], [col("ax"), col("ay"), col("az")]);
}

#[test]
fn a_calibration_that_matches_no_column_is_an_error_after_its_notes() {
    let t = Triad {
        s: Matrix3::identity(),
        b: Vector3::zeros(),
    };
    let cal = CalibrationFile {
        mag: Some(section(&t)),
        ..Default::default()
    };
    let mut notices = Vec::new();
    let e = apply::apply(
        &cal,
        Path::new("cal.toml"),
        imu_recording([0.0, 0.0, 9.8]),
        Path::new("rec.csv"),
        &ApplyOptions::default(),
        &mut |n: Notice| notices.push(n),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("none of the calibration's sections matches"),
        "{e}"
    );
    assert_eq!(notices.len(), 1);
    assert_eq!(notices[0].level, Level::Note);
}

#[test]
fn apply_file_refuses_its_input_as_output_and_writes_a_new_file_whole() {
    let dir = tempfile::tempdir().unwrap();
    let t = Triad {
        s: Matrix3::from_diagonal_element(2.0),
        b: Vector3::new(1.0, 0.0, 0.0),
    };
    let cal_path = dir.path().join("cal.toml");
    let cal = CalibrationFile {
        accel: Some(section(&t)),
        ..Default::default()
    };
    std::fs::write(&cal_path, cal.to_toml().unwrap()).unwrap();
    let rec_path = dir.path().join("rec.csv");
    imu_recording([4.0, 2.0, 2.0]).write_csv(&rec_path).unwrap();
    let before = std::fs::read(&rec_path).unwrap();
    let e = apply::apply_file(
        &cal_path,
        &rec_path,
        &dir.path().join(".").join("rec.csv"),
        &ApplyOptions::default(),
        &mut quiet(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("same file as the input"), "{e}");
    assert_eq!(std::fs::read(&rec_path).unwrap(), before);
    let out = dir.path().join("out.csv");
    apply::apply_file(
        &cal_path,
        &rec_path,
        &out,
        &ApplyOptions::default(),
        &mut quiet(),
    )
    .unwrap();
    let back = offline::input::read_csv(&out, None).unwrap();
    // A' = S⁻¹ A − B = (2, 1, 1) − (1, 0, 0).
    assert_eq!(back.column("ax").unwrap()[0], 1.0);
    assert_eq!(back.column("ay").unwrap()[0], 1.0);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        3,
        "no temporary file left"
    );
    let e = apply::apply_file(
        &dir.path().join("missing.toml"),
        &rec_path,
        &out,
        &ApplyOptions::default(),
        &mut quiet(),
    )
    .unwrap_err();
    assert!(format!("{e:#}").starts_with("reading "), "{e:#}");
}
