//! Real recordings (tests/data, see its README) against the peers' results, measured the same way.
//! The peer figures are recomputed here from the peers' published parameters on the same data, so
//! the comparison does not depend on numbers typed into the test.

mod common;

use calib::accel::{self, AccelOptions};
use calib::{Loss, gyro, mag};
use common::*;
use nalgebra::{Matrix3, Vector3};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
/// imu_tk's test app uses g = 9.81744.
const G_IMU_TK: f64 = 9.81744;

fn xsens() -> (Vec<f64>, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let (h, c) = read_csv(&format!("{DATA}xsens_imu_tk_50hz.csv"));
    (
        col(&h, &c, "t").to_vec(),
        triples(&h, &c, ["ax", "ay", "az"]),
        triples(&h, &c, ["gx", "gy", "gz"]),
    )
}

/// imu_tk's published accelerometer calibration on this recording, converted to act on the
/// nominal-scale SI values in the file (a = (counts − 32768)/414).
fn imu_tk_accel(a: &[f64; 3]) -> Vector3<f64> {
    let t = Matrix3::new(
        1.0,
        -0.0033593,
        -0.00890639,
        0.0,
        1.0,
        -0.0213341,
        0.0,
        0.0,
        1.0,
    );
    let k = Matrix3::from_diagonal(&Vector3::new(0.00241278, 0.00242712, 0.00241168));
    let b = Vector3::new(33124.2, 33275.2, 32364.4);
    let counts = Vector3::from(*a) * 414.0 + Vector3::repeat(32768.0);
    t * k * (counts - b)
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for x in v {
        s += x * x;
        n += 1;
    }
    (s / n as f64).sqrt()
}

#[test]
fn xsens_accelerometer_at_least_as_good_as_imu_tk() {
    let (_t, acc, _g) = xsens();
    let opt = AccelOptions {
        gravity: G_IMU_TK,
        ..Default::default()
    };
    let cal = accel::calibrate(&acc, 50.0, None, &opt).unwrap();
    let n = cal.intervals.len();
    // imu_tk found 38 intervals at its best threshold.
    assert!((36..=42).contains(&n), "{n} intervals");
    let ours = cal.fit.after.rms;
    let peer = rms(cal.means.iter().map(|m| imu_tk_accel(m).norm() - G_IMU_TK));
    eprintln!(
        "xsens accel: {n} intervals, ours {ours:.5} (LOO {:.5}), imu_tk {peer:.5}, before {:.4}",
        cal.loo_rms, cal.fit.before.rms
    );
    assert!(ours <= peer, "ours {ours} vs imu_tk {peer}");
    // Paper's L1 criterion, also available.
    let l1 = accel::calibrate(
        &acc,
        50.0,
        None,
        &AccelOptions {
            loss: Loss::L1,
            ..opt.clone()
        },
    )
    .unwrap();
    assert!(l1.fit.after.rms <= 1.2 * peer, "L1 {}", l1.fit.after.rms);
    assert!(cal.fit.fixed.is_empty(), "{:?}", cal.fit.observability);
}

#[test]
fn xsens_gyroscope_at_least_as_good_as_imu_tk() {
    let (t, acc, g) = xsens();
    let opt = AccelOptions {
        gravity: G_IMU_TK,
        ..Default::default()
    };
    let cal = accel::calibrate(&acc, 50.0, None, &opt).unwrap();
    let c = cal.fit.triad.correction().unwrap();
    let acc_cal: Vec<[f64; 3]> = acc
        .iter()
        .map(|a| (c * Vector3::from(*a) - cal.fit.triad.b).into())
        .collect();
    let fit = gyro::fit_imu_tk(&g, &t, &acc_cal, &cal.intervals, Loss::Huber).unwrap();
    let ours = fit.after.rms.to_degrees();
    // imu_tk's gyro parameters with imu_tk's accel calibration for the gravity directions.
    let tg = Matrix3::new(
        1.0, 0.00593634, 0.00111101, 0.00808812, 1.0, -0.0535569, 0.0253067, -0.0025513, 1.0,
    );
    let kg = Matrix3::from_diagonal(&Vector3::new(0.000209295, 0.000209899, 0.000209483));
    let bg = (Vector3::new(32777.1, 32459.8, 32511.8) - Vector3::repeat(32768.0)) / 4770.0;
    let cg = tg * kg * 4770.0;
    let acc_peer: Vec<[f64; 3]> = acc.iter().map(|a| imu_tk_accel(a).into()).collect();
    let peer_angles = gyro::transition_angles(&g, &t, &acc_peer, &cal.intervals, &cg, &bg).unwrap();
    let peer = rms(peer_angles.iter().map(|a| a.to_degrees()));
    eprintln!(
        "xsens gyro: {} transitions, ours {ours:.3}° (max {:.3}°), imu_tk {peer:.3}°, before {:.2}°",
        fit.per_item_after.len(),
        fit.after.max_abs.to_degrees(),
        fit.before.rms.to_degrees()
    );
    assert!(ours <= peer, "ours {ours}° vs imu_tk {peer}°");
}

fn mag_file(name: &str) -> Vec<[f64; 3]> {
    let (h, c) = read_csv(&format!("{DATA}{name}"));
    triples(&h, &c, ["mx", "my", "mz"])
}

fn spread_with(f: &mag::MagFit, x: &[[f64; 3]]) -> f64 {
    let c = f.triad.correction().unwrap();
    let n: Vec<f64> = x
        .iter()
        .map(|m| (c * Vector3::from(*m) - f.triad.b).norm())
        .collect();
    mag::relative_spread(&n)
}

/// Magneto (Li–Griffiths) in-sample and hold-out spreads (README of the data) versus ours.
/// Magneto's own correction is evaluated here on the ICM file to check the metric.
#[test]
fn magnetometer_at_least_as_good_as_magneto() {
    let icm = mag_file("mag_icm20948.csv");
    let ainv = Matrix3::new(
        1.12848, -0.01155, 0.00972, -0.01155, 1.09540, 0.00913, 0.00972, 0.00913, 1.10610,
    );
    let off = Vector3::new(-156.70, -52.78, -141.06);
    let magneto: Vec<f64> = icm
        .iter()
        .map(|m| (ainv * (Vector3::from(*m) - off)).norm())
        .collect();
    let magneto_spread = mag::relative_spread(&magneto);
    assert!(
        (magneto_spread - 0.02751).abs() < 5e-5,
        "metric check {magneto_spread}"
    );
    // (file, Magneto in-sample %, Magneto hold-out %)
    for (file, peer_in, peer_out) in [
        ("mag_icm20948.csv", 2.751, 2.896),
        ("mag_lsm9ds1.csv", 1.998, 2.089),
    ] {
        let x = mag_file(file);
        let even: Vec<[f64; 3]> = x.iter().step_by(2).copied().collect();
        let odd: Vec<[f64; 3]> = x.iter().skip(1).step_by(2).copied().collect();
        let robust = |v: &[[f64; 3]]| mag::fit_robust(v, None).unwrap();
        for (name, fit, fit_even) in [
            (
                "svd",
                mag::fit_svd(&x, None).unwrap(),
                mag::fit_svd(&even, None).unwrap(),
            ),
            (
                "l1",
                mag::fit_l1(&x, None).unwrap(),
                mag::fit_l1(&even, None).unwrap(),
            ),
            ("robust (default)", robust(&x), robust(&even)),
        ] {
            let ins = 100.0 * fit.spread;
            let out = 100.0 * spread_with(&fit_even, &odd);
            eprintln!(
                "{file} {name}: in-sample {ins:.4} % (Magneto {peer_in}), hold-out {out:.4} % (Magneto {peer_out}), rejected {}",
                fit.rejected
            );
            assert!(fit.triad.s.determinant() > 0.0);
            if name == "robust (default)" {
                // The default method: at least as good as Magneto in and out of sample, at the
                // precision the peer figures are given (3 decimals: ± 0.0005 percentage points).
                assert!(
                    ins <= peer_in + 0.0005 && out <= peer_out + 0.0005,
                    "{file} {name}"
                );
            } else {
                // Pure algebraic fits minimise a residual other than the norm spread: allow 2 %
                // relative (the paper's SVD fit matches Magneto to 0.1 %).
                assert!(
                    ins <= 1.02 * peer_in && out <= 1.02 * peer_out,
                    "{file} {name}"
                );
            }
        }
    }
}

/// Full-rate (100 Hz) comparison on the original file, which is too big for the repository.
/// Run with `MICROIMU_CALIB_DATA=DIR cargo test -p calib --test real_data
/// -- --ignored --nocapture`; the figures go into docs/calibration.md.
#[test]
#[ignore = "needs the full-rate xsens_imu_tk.csv from the project's reference data"]
fn xsens_full_rate_against_imu_tk() {
    // Default: the reference data beside the repository (`../shared/data/calib`).
    let dir = std::env::var("MICROIMU_CALIB_DATA")
        .unwrap_or_else(|_| format!("{}/../../../shared/data/calib", env!("CARGO_MANIFEST_DIR")));
    let (h, c) = read_csv(&format!("{dir}/xsens_imu_tk.csv"));
    let t = col(&h, &c, "t").to_vec();
    let acc = triples(&h, &c, ["ax", "ay", "az"]);
    let g = triples(&h, &c, ["gx", "gy", "gz"]);
    let opt = AccelOptions {
        gravity: G_IMU_TK,
        ..Default::default()
    };
    let cal = accel::calibrate(&acc, 100.0, None, &opt).unwrap();
    let peer = rms(cal.means.iter().map(|m| imu_tk_accel(m).norm() - G_IMU_TK));
    let l1 = accel::calibrate(
        &acc,
        100.0,
        None,
        &AccelOptions {
            loss: Loss::L1,
            ..opt.clone()
        },
    )
    .unwrap();
    eprintln!(
        "full-rate accel: {} intervals, huber {:.5} (LOO {:.5}), L1 {:.5} (LOO {:.5}), imu_tk {peer:.5}, before {:.4}",
        cal.intervals.len(),
        cal.fit.after.rms,
        cal.loo_rms,
        l1.fit.after.rms,
        l1.loo_rms,
        cal.fit.before.rms
    );
    let cm = cal.fit.triad.correction().unwrap();
    let acc_cal: Vec<[f64; 3]> = acc
        .iter()
        .map(|a| (cm * Vector3::from(*a) - cal.fit.triad.b).into())
        .collect();
    let fit = gyro::fit_imu_tk(&g, &t, &acc_cal, &cal.intervals, Loss::Huber).unwrap();
    let tg = Matrix3::new(
        1.0, 0.00593634, 0.00111101, 0.00808812, 1.0, -0.0535569, 0.0253067, -0.0025513, 1.0,
    );
    let kg = Matrix3::from_diagonal(&Vector3::new(0.000209295, 0.000209899, 0.000209483));
    let bg = (Vector3::new(32777.1, 32459.8, 32511.8) - Vector3::repeat(32768.0)) / 4770.0;
    let acc_peer: Vec<[f64; 3]> = acc.iter().map(|a| imu_tk_accel(a).into()).collect();
    let pa = gyro::transition_angles(&g, &t, &acc_peer, &cal.intervals, &(tg * kg * 4770.0), &bg)
        .unwrap();
    let peer_g = rms(pa.iter().map(|a| a.to_degrees()));
    eprintln!(
        "full-rate gyro: {} transitions, ours {:.3}° (max {:.3}°), imu_tk {peer_g:.3}° (max {:.3}°), before {:.2}°",
        fit.per_item_after.len(),
        fit.after.rms.to_degrees(),
        fit.after.max_abs.to_degrees(),
        pa.iter().fold(0.0f64, |m, a| m.max(a.to_degrees())),
        fit.before.rms.to_degrees()
    );
    assert!(cal.fit.after.rms <= peer);
    assert!(fit.after.rms.to_degrees() <= peer_g);
}
