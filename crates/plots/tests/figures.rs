//! Every figure draws from offline's results to SVG and PNG; other extensions are refused.

use std::path::Path;

use offline::allan::{AllanOptions, TauGrid};
use offline::calibrate::Report;
use plots::TrackFigure;

/// The drawn file: an SVG document with text in it, or a PNG image.
fn check(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => {
            let text = String::from_utf8(bytes).unwrap();
            assert!(
                text.contains("<svg") && text.contains("<text"),
                "{}",
                path.display()
            );
            assert!(text.matches("<path").count() + text.matches("<polyline").count() > 2);
        }
        _ => assert!(
            bytes.starts_with(b"\x89PNG") && bytes.len() > 5000,
            "{}",
            path.display()
        ),
    }
}

#[test]
fn allan_figure_draws_the_columns() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("y.csv");
    let mut s = String::from("t,gx,gy\n");
    let mut state: u64 = 7;
    for i in 0..20_000 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        s += &format!("{},{},{}\n", i as f64 * 0.01, 1e-3 * u, 2e-3 * u);
    }
    std::fs::write(&csv, s).unwrap();
    let opts = AllanOptions {
        taus: TauGrid::Octave,
        ..Default::default()
    };
    let r = offline::allan::run(&csv, &opts, &mut (), &mut |_| {}).unwrap();
    for name in ["a.svg", "a.png"] {
        let p = dir.path().join(name);
        plots::save_allan(&p, "Allan deviation", &r).unwrap();
        check(&p);
    }
    let e = plots::save_allan(&dir.path().join("a.pdf"), "x", &r).unwrap_err();
    assert!(e.to_string().contains("use .png or .svg"), "{e}");
}

#[test]
fn trajectory_figure_draws_estimate_reference_and_footfalls() {
    let dir = tempfile::tempdir().unwrap();
    let est: Vec<[f64; 3]> = (0..200)
        .map(|i| {
            let a = i as f64 * 0.05;
            [5.0 * a.cos(), 3.0 * a.sin(), 0.0]
        })
        .collect();
    let reference = est.iter().map(|p| [p[0] * 1.01, p[1], 0.0]).collect();
    let fig = TrackFigure {
        title: "walk: ESKF".into(),
        est,
        reference: Some(reference),
        steps: vec![0, 50, 100, 150],
    };
    let p = dir.path().join("t.svg");
    plots::save_trajectory(&p, &fig).unwrap();
    check(&p);
    let still = TrackFigure {
        est: vec![[1.0, 1.0, 0.0]; 10],
        reference: None,
        ..fig
    };
    let e = plots::save_trajectory(&dir.path().join("s.svg"), &still).unwrap_err();
    assert!(e.to_string().contains("does not move"), "{e}");
}

#[test]
fn every_calibration_report_draws() {
    let dir = tempfile::tempdir().unwrap();
    let v: Vec<f64> = (0..12).map(|i| 0.01 * f64::from(i) - 0.05).collect();
    let cloud: Vec<[f64; 3]> = (0..300)
        .map(|i| {
            let (a, b) = (i as f64 * 0.1, i as f64 * 0.037);
            [
                40.0 * a.cos() * b.cos() + 5.0,
                30.0 * a.sin() * b.cos(),
                35.0 * b.sin(),
            ]
        })
        .collect();
    let reports = [
        Report::Accel {
            before: v.clone(),
            after: v.iter().map(|x| x * 0.01).collect(),
        },
        Report::GyroTable {
            reference: v.iter().map(|x| x.abs() * 100.0).collect(),
            before: v.clone(),
            after: v.iter().map(|x| x * 0.01).collect(),
        },
        Report::GyroTransitions {
            before: v.clone(),
            after: v.iter().map(|x| x * 0.1).collect(),
        },
        Report::Mag {
            calibrated: cloud
                .iter()
                .map(|m| [m[0] / 40.0, m[1] / 30.0, m[2] / 35.0])
                .collect(),
            raw: cloud,
        },
        {
            let t: Vec<f64> = (0..20_000)
                .map(|i| 5.0 + 50.0 * f64::from(i) / 20_000.0)
                .collect();
            let v: Vec<[f64; 3]> = t
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    let wiggle = 1e-4 * ((i * 7919) % 101) as f64 / 101.0;
                    let d = t - 25.0;
                    [1e-3 * d + wiggle, 2e-5 * d * d + wiggle, -5e-4 * d + wiggle]
                })
                .collect();
            let fit = calib::temperature::fit(&t, &v, false).unwrap();
            Report::Temp {
                fit: Box::new(fit),
                unit: "rad/s".into(),
            }
        },
    ];
    for (k, r) in reports.iter().enumerate() {
        let p = dir.path().join(format!("r{k}.svg"));
        plots::save_report(&p, r).unwrap();
        check(&p);
    }
}
