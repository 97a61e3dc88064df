//! Calibration file: round trip, version check, never NaN, no reflections.

use calib::file::{CalibrationFile, FileError, Provenance, Table3, TriadSection};
use calib::stats::ResidualStats;

fn section(s: [[f64; 3]; 3]) -> TriadSection {
    TriadSection {
        model: "m".into(),
        method: "x".into(),
        unit: "uT".into(),
        s,
        b: [1.0, 2.0, 3.0],
        s_std: [[0.0; 3]; 3],
        b_std: [0.1; 3],
        axis_scale: [1.0; 3],
        nonorthogonality_rad: [0.0; 3],
        field_ut: Some(48.0),
        fixed: vec![],
        observability: Default::default(),
        residuals: ResidualStats::default(),
        table3: Table3::default(),
        provenance: Provenance::default(),
    }
}

#[test]
fn round_trip_and_validation() {
    let f = CalibrationFile {
        mag: Some(section([
            [1.1, 0.01, 0.0],
            [0.01, 0.9, 0.0],
            [0.0, 0.0, 1.0],
        ])),
        ..Default::default()
    };
    let text = f.to_toml().unwrap();
    assert_eq!(CalibrationFile::parse(&text).unwrap(), f);
    // Never NaN in a file.
    let mut bad = f.clone();
    bad.mag.as_mut().unwrap().b[1] = f64::NAN;
    assert!(matches!(bad.to_toml(), Err(FileError::Invalid(_))));
    assert!(CalibrationFile::parse(&text.replace("2.0", "nan")).is_err());
    // A reflection is refused for the magnetometer.
    let mut refl = f.clone();
    refl.mag.as_mut().unwrap().s = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert!(refl.to_toml().is_err());
    // Versioned.
    assert!(matches!(
        CalibrationFile::parse(&text.replace("version = 1", "version = 2")),
        Err(FileError::Format(_))
    ));
    let e = CalibrationFile::parse("format = \"microimu-calibration\"\nversion = \n").unwrap_err();
    assert!(e.to_string().contains("line"), "{e}");
}

#[test]
fn timestamps_are_rfc3339() {
    assert_eq!(calib::file::rfc3339_utc(0), "1970-01-01T00:00:00Z");
    assert_eq!(
        calib::file::rfc3339_utc(1_700_000_000),
        "2023-11-14T22:13:20Z"
    );
}
