//! Calibration on the firmware model, end to end: the cube experiment goes through sensors,
//! firmware, radio channel, receiver and the receive pipeline; the fitted accelerometer model
//! then corrects held-out static poses (orientations the fit never saw) of the same unit to the
//! noise floor. Compared in frame-free quantities: vector norms and angles between pairs.

use nalgebra::Vector3;
use sim::scenario::{Experiment, ScenarioFile, builtin};

fn run(scenario: &str, sets: &[String]) -> (recording::Recording, Vector3<f64>) {
    let file = ScenarioFile::resolve(builtin(scenario).unwrap(), scenario, sets).unwrap();
    let exp = Experiment::new(file, scenario).unwrap();
    let mut f_sum = Vector3::zeros();
    let mut n = 0.0;
    let (_, bytes) = exp
        .run(Vec::new(), |_, s| {
            f_sum += s.f_b;
            n += 1.0;
        })
        .unwrap();
    (pipeline::decode_to_recording(&bytes, None).0, f_sum / n)
}

fn mean_accel(rec: &recording::Recording) -> Vector3<f64> {
    let [x, y, z] = rec.require3(recording::columns::ACCEL).unwrap();
    let n = x.len() as f64;
    Vector3::new(
        x.iter().sum::<f64>() / n,
        y.iter().sum::<f64>() / n,
        z.iter().sum::<f64>() / n,
    )
}

#[test]
fn cube_calibration_corrects_held_out_poses_to_the_noise_floor() {
    const G: f64 = 9.80665;
    let held_out = [
        (30.0, 20.0),
        (-50.0, 70.0),
        (120.0, -35.0),
        (10.0, 160.0),
        (-75.0, -110.0),
    ];
    for seed in [3u64, 8, 21] {
        let (cube, _) = run("cube", &[format!("seed={seed}")]);
        let [x, y, z] = cube.require3(recording::columns::ACCEL).unwrap();
        let acc: Vec<[f64; 3]> = (0..x.len()).map(|i| [x[i], y[i], z[i]]).collect();
        let cal =
            calib::accel::calibrate(&acc, 640.0, None, &calib::accel::AccelOptions::default())
                .unwrap();
        assert_eq!(
            cal.intervals.len(),
            12,
            "seed {seed}: the 12 poses of Fig. 13"
        );
        let c = cal.fit.triad.correction().unwrap();
        let b = cal.fit.triad.b;
        let mut corrected = Vec::new();
        let mut truth = Vec::new();
        for (roll, pitch) in held_out {
            let sets = [
                format!("seed={seed}"),
                "duration_s=2".into(),
                format!("motion.roll_deg={roll}"),
                format!("motion.pitch_deg={pitch}"),
            ];
            let (rec, f_true) = run("static", &sets);
            let raw = mean_accel(&rec);
            // The paper's model A = S (A' + B) inverted: A' = S⁻¹ A − B.
            let a = c * raw - b;
            // 2 s at 640 Hz: the mean's noise is ~1e-3 m/s²; uncorrected errors are ~0.1 m/s².
            let err = (a.norm() - G).abs();
            let err_raw = (raw.norm() - G).abs();
            assert!(
                err < 4e-3,
                "seed {seed} pose ({roll},{pitch}): |‖a‖−g| = {err:.5} m/s²"
            );
            assert!(
                err * 5.0 < err_raw.max(0.02),
                "seed {seed}: {err} vs uncorrected {err_raw}"
            );
            corrected.push(a);
            truth.push(f_true);
        }
        for i in 0..corrected.len() {
            for j in i + 1..corrected.len() {
                let got = corrected[i].angle(&corrected[j]).to_degrees();
                let want = truth[i].angle(&truth[j]).to_degrees();
                assert!(
                    (got - want).abs() < 0.05,
                    "seed {seed}: angle between poses {i} and {j}: {got:.4}° vs true {want:.4}°"
                );
            }
        }
    }
}
