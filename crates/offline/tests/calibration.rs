//! Each calibration on the device model's experiments, compared with the simulated unit's true
//! error parameters (brought to the fit's frame where a norm criterion cannot see the frame, as
//! in tests/tests/calib_coverage_on_model.rs), then applied to the recording.

mod common;

use std::path::Path;

use calib::file::CalibrationFile;
use common::{quiet, sim, triples};
use nalgebra::{Matrix3, Vector3};
use offline::calibrate::{self, CalibrateOptions, GyroMethod, Kind, Section, TempSensor};

/// The accelerometer truth in the norm fit's frame: `Sᵀ = Q R` → fit S = Rᵀ, B = Qᵀ B.
fn accel_truth(s: &Matrix3<f64>, b: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let qr = s.transpose().qr();
    let (mut q, mut r) = (qr.q(), qr.r());
    for i in 0..3 {
        if r[(i, i)] < 0.0 {
            r.row_mut(i).neg_mut();
            q.column_mut(i).neg_mut();
        }
    }
    (r.transpose(), q.transpose() * b)
}

/// The magnetometer truth in the ellipsoid fit's frame: `S⁻¹ = Q P` → fit S = P⁻¹, B = Qᵀ B.
fn mag_truth(s: &Matrix3<f64>, b: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    let c = s.try_inverse().unwrap();
    let e = (c.transpose() * c).symmetric_eigen();
    let p = e.eigenvectors
        * Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt))
        * e.eigenvectors.transpose();
    let q = c * p.try_inverse().unwrap();
    (p.try_inverse().unwrap(), q.transpose() * b)
}

fn triad(c: &calibrate::Calibration) -> &calib::file::TriadSection {
    match &c.section {
        Section::Accel(s) | Section::Gyro(s) | Section::Mag(s) => s,
        Section::Temp(..) => panic!("not a triad"),
    }
}

/// Every entry of the fitted S within `k` standard errors of the truth; the offsets within
/// `b_tol` (absolute, u), since the slow bias processes make the offset of the run differ from
/// the drawn bias by more than its standard error.
fn assert_near(
    sec: &calib::file::TriadSection,
    s: &Matrix3<f64>,
    b: &Vector3<f64>,
    k: f64,
    b_tol: f64,
) {
    for i in 0..3 {
        for j in 0..3 {
            let (got, se) = (sec.s[i][j], sec.s_std[i][j]);
            if se == 0.0 {
                // Held by the parametrisation (a triangular S): exactly the truth's form.
                assert!(
                    (got - s[(i, j)]).abs() < 1e-12,
                    "S[{i}][{j}] {got} vs {}",
                    s[(i, j)]
                );
                continue;
            }
            assert!(
                (got - s[(i, j)]).abs() <= k * se,
                "S[{i}][{j}] {got:.6} vs true {:.6} (SE {se:.2e})",
                s[(i, j)]
            );
        }
        assert!(
            (sec.b[i] - b[i]).abs() <= b_tol,
            "B[{i}] {:.5} vs true {:.5}",
            sec.b[i],
            b[i]
        );
    }
}

#[test]
fn accel_then_imu_tk_gyro_on_the_cube_then_apply() {
    let dir = tempfile::tempdir().unwrap();
    let (sc, all) = sim("cube", 31, &[]);
    let cube = dir.path().join("cube.csv");
    all.simulated.recording.write_csv(&cube).unwrap();
    let out = dir.path().join("cal.toml");
    let opts = CalibrateOptions::default();
    let acc = calibrate::calibrate_file(Kind::Accel, &cube, &out, &opts, &mut quiet()).unwrap();
    let unit = &sc.experiment.params;
    // The cube runs at the drift polynomial's reference temperature: the offset is B.
    let (s, b) = accel_truth(&unit.accel.s_matrix(), &unit.accel.offset(25.0));
    assert_near(triad(&acc), &s, &b, 5.0, 5e-3);
    assert!(
        acc.summary.starts_with("accel: 12 static poses"),
        "{}",
        acc.summary
    );

    // The gyro without a table uses the [accel] section of the file being updated.
    let gyro_opts = CalibrateOptions {
        gyro_method: GyroMethod::ImuTk,
        ..Default::default()
    };
    let gyr = calibrate::calibrate_file(Kind::Gyro, &cube, &out, &gyro_opts, &mut quiet()).unwrap();
    let g = triad(&gyr);
    assert!(
        g.table3.rms_after < 0.05 * g.table3.rms_before,
        "{:?}",
        g.table3
    );
    assert!(matches!(
        gyr.report,
        calibrate::Report::GyroTransitions { .. }
    ));
    let file = CalibrationFile::parse(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(file.accel.is_some() && file.gyro.is_some() && file.mag.is_none());

    // Applied, the static poses' specific force has the norm g to the noise floor.
    let fixed = dir.path().join("fixed.csv");
    let applied =
        offline::apply::apply_file(&out, &cube, &fixed, &Default::default(), &mut quiet()).unwrap();
    assert_eq!(applied.sections, ["accel", "gyro"]);
    let rec = offline::input::read_csv(&fixed, None).unwrap();
    let a = triples(&rec, recording::columns::ACCEL);
    let raw = triples(&all.simulated.recording, recording::columns::ACCEL);
    let pose = rec.column("pose").unwrap();
    let norm_err = |v: &[[f64; 3]]| -> f64 {
        // Per pose label, the mean vector's norm error against g.
        let mut worst: f64 = 0.0;
        for p in 0..12 {
            let rows: Vec<&[f64; 3]> = v
                .iter()
                .zip(pose)
                .filter(|(_, l)| **l == f64::from(p))
                .map(|(s, _)| s)
                .collect();
            let n = rows.len() as f64;
            let m = rows
                .iter()
                .fold(Vector3::zeros(), |m, s| m + Vector3::from(**s))
                / n;
            worst = worst.max((m.norm() - 9.80665).abs());
        }
        worst
    };
    let (after, before) = (norm_err(&a), norm_err(&raw));
    assert!(after < 5e-3, "calibrated pose norm error {after} m/s²");
    assert!(after < 0.1 * before, "{after} vs uncalibrated {before}");
}

#[test]
fn gyro_on_the_rotation_table_matches_the_unit() {
    let (sc, all) = sim("turntable", 32, &[]);
    let rec = &all.simulated.recording;
    assert!(rec.has(&recording::columns::W_REF));
    let c = calibrate::calibrate(
        Kind::Gyro,
        rec,
        Path::new("turntable"),
        &CalibrationFile::default(),
        Path::new("cal.toml"),
        &CalibrateOptions::default(),
        &mut quiet(),
    )
    .unwrap();
    assert!(
        c.summary
            .starts_with("gyro (table, reference vector): 27 segments"),
        "{}",
        c.summary
    );
    let unit = &sc.experiment.params.gyro;
    // The reference fixes the frame: the truth needs no canonical form.
    assert_near(triad(&c), &unit.s_matrix(), &unit.offset(25.0), 5.0, 2e-3);
}

#[test]
fn magnetometer_ellipsoid_matches_the_unit() {
    let (sc, all) = sim("mag-rotation", 33, &[]);
    let opts = CalibrateOptions {
        field_ut: Some(49.0),
        ..Default::default()
    };
    let c = calibrate::mag(&all.simulated.recording, Path::new("magr"), &opts).unwrap();
    let unit = &sc.experiment.params.mag;
    let (s, b) = mag_truth(&unit.s_matrix(), &Vector3::from(unit.hard_iron_ut));
    let sec = triad(&c);
    assert_eq!(sec.unit, "uT");
    assert_near(
        sec,
        &s,
        &b,
        5.0,
        5.0 * sec.b_std.iter().fold(0.0, |m: f64, x| m.max(*x)),
    );
    let calibrate::Report::Mag { calibrated, .. } = &c.report else {
        panic!("a magnetometer report");
    };
    let norms: Vec<f64> = calibrated
        .iter()
        .map(|m| Vector3::from(*m).norm())
        .collect();
    let mean = norms.iter().sum::<f64>() / norms.len() as f64;
    assert!((mean - 49.0).abs() < 0.2, "mean calibrated field {mean} µT");
}

/// The climate chamber, shortened (a 200 s ramp), without radio losses so that a row's sample
/// index is its time × rate. The decoded temperature is empty until the first 10 Hz reading;
/// those rows are dropped (the fit needs a temperature per sample).
#[test]
fn gyro_temperature_drift_follows_the_unit() {
    let sets = [
        "motion.hold_start_s=10",
        "motion.ramp_s=200",
        "motion.hold_end_s=10",
        "channel.loss=0",
        "channel.ge_p_good_bad=0",
        "channel.ber=0",
    ];
    let (sc, all) = sim("climate-chamber", 34, &sets);
    let full = &all.simulated.recording;
    let first = full
        .column("temp")
        .unwrap()
        .iter()
        .position(|t| t.is_finite())
        .unwrap();
    let mut rec = recording::Recording::new();
    for name in ["t", "gx", "gy", "gz", "temp"] {
        rec.push_column(name, full.column(name).unwrap()[first..].to_vec())
            .unwrap();
    }
    let opts = CalibrateOptions {
        sensor: Some(TempSensor::Gyro),
        ..Default::default()
    };
    let c = calibrate::calibrate(
        Kind::Temp,
        &rec,
        Path::new("climate"),
        &CalibrationFile::default(),
        Path::new("cal.toml"),
        &opts,
        &mut quiet(),
    )
    .unwrap();
    let Section::Temp(TempSensor::Gyro, sec) = &c.section else {
        panic!("a [temp.gyro] section");
    };
    // The simulator's own file, as it is: the rows before the first reading are skipped, said
    // so, and the fit is the one on the rest.
    let whole = calibrate::calibrate(
        Kind::Temp,
        full,
        Path::new("climate"),
        &CalibrationFile::default(),
        Path::new("cal.toml"),
        &opts,
        &mut quiet(),
    )
    .unwrap();
    assert!(first > 0);
    assert!(
        whole.summary.contains(&format!(
            "{first} rows before the first temperature reading skipped"
        )),
        "{}",
        whole.summary
    );
    let Section::Temp(TempSensor::Gyro, again) = &whole.section else {
        panic!("a [temp.gyro] section");
    };
    for tc in [20.0, 35.0, 50.0] {
        assert_eq!(again.bias(tc).0, sec.bias(tc).0);
    }
    // The spline at each row's diode temperature against the unit's true static output there.
    let unit = &sc.experiment.params.gyro;
    let (t, temp) = (rec.column("t").unwrap(), rec.column("temp").unwrap());
    let (mut err2, mut var2, mut n) = (0.0, 0.0, 0.0);
    let truth0 = {
        let s = &all.truth[(t[0] * 640.0).round() as usize];
        unit.deterministic(&s.omega_b, &s.f_b, s.temp_c)
    };
    for (ti, tc) in t.iter().zip(temp) {
        let s = &all.truth[(ti * 640.0).round() as usize];
        let want = unit.deterministic(&s.omega_b, &s.f_b, s.temp_c);
        let (got, _) = sec.bias(*tc);
        for a in 0..3 {
            err2 += (got[a] - want[a]).powi(2);
            var2 += (want[a] - truth0[a]).powi(2);
        }
        n += 3.0;
    }
    let (err, drift) = ((err2 / n).sqrt(), (var2 / n).sqrt());
    assert!(drift > 1e-3, "the unit drifts by {drift} rad/s");
    assert!(
        err < 0.05 * drift,
        "spline error {err:.2e} vs drift {drift:.2e} rad/s"
    );
}
