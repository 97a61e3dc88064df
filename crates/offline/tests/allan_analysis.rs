//! Allan analysis of recordings: the published NBS14 values through the CSV path, and the white
//! noise of a simulated unit recovered from its static recording.

mod common;

use common::{quiet, sim};
use offline::allan::{self, AllanOptions, Deviation, TauGrid};
use offline::series::{GapOptions, GapPolicy};

/// The committed NBS14 1000-point frequency set (NIST SP 1065 §12) as a one-column CSV.
fn nbs14_csv(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../allan/tests/data/nbs14/nbs14_1000_freq.txt"
    ))
    .unwrap();
    let values: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(values.len(), 1000);
    let path = dir.join("nbs14.csv");
    std::fs::write(&path, format!("y\n{}\n", values.join("\n"))).unwrap();
    path
}

#[test]
fn nbs14_through_the_csv_path_matches_the_published_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = nbs14_csv(dir.path());
    // Riley's published 7-digit values at m = 1, 10, 100.
    let published = [
        (Deviation::Adev, [2.922319e-01, 9.965736e-02, 3.897804e-02]),
        (Deviation::Oadev, [2.922319e-01, 9.159953e-02, 3.241343e-02]),
        (Deviation::Mdev, [2.922319e-01, 6.172376e-02, 2.170921e-02]),
        (
            Deviation::Totdev,
            [2.922319e-01, 9.134743e-02, 3.406530e-02],
        ),
    ];
    for (dev, want) in published {
        let o = AllanOptions {
            rate_hz: Some(1.0),
            taus: TauGrid::Explicit(vec![1.0, 10.0, 100.0]),
            deviation: dev,
            ..Default::default()
        };
        let r = allan::run(&path, &o, &mut (), &mut quiet()).unwrap();
        assert_eq!(r.samples, 1000);
        assert_eq!(r.columns.len(), 1);
        let pts = &r.columns[0].table.points;
        assert_eq!(pts.iter().map(|p| p.m).collect::<Vec<_>>(), [1, 10, 100]);
        for (p, w) in pts.iter().zip(want) {
            // Seven significant digits: within one unit of the last published digit.
            assert!(
                (p.dev - w).abs() <= 1e-6 * w,
                "{} m={}: {} vs {w}",
                dev.name(),
                p.m,
                p.dev
            );
        }
        // The Table IV figures always come from OADEV.
        assert_eq!(r.columns[0].oadev.points[1].dev.to_bits(), {
            let o = AllanOptions {
                deviation: Deviation::Oadev,
                ..o.clone()
            };
            allan::run(&path, &o, &mut (), &mut quiet())
                .unwrap()
                .columns[0]
                .table
                .points[1]
                .dev
                .to_bits()
        });
    }
}

/// White noise, bias instability off: the gyro's ADEV at τ = 1 s is the unit's white-noise
/// density plus the ITG-3200's quantisation (white, q²/12 per sample), times its scale factor.
#[test]
fn white_noise_of_a_simulated_gyro_is_recovered() {
    let mut sets = vec!["duration_s=300".to_string()];
    for i in 0..3 {
        sets.push(format!("device.gyro.noise.{i}.bias_instability=0"));
        sets.push(format!("device.gyro.noise.{i}.random_walk=0"));
    }
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let (sc, all) = sim("static", 21, &sets);
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("static.csv");
    all.simulated.recording.write_csv(&csv).unwrap();
    let o = AllanOptions {
        columns: Some(vec!["gx".into(), "gy".into(), "gz".into()]),
        gaps: GapOptions {
            policy: GapPolicy::Interpolate,
            max_fill: 64,
        },
        ..Default::default()
    };
    let r = allan::run(&csv, &o, &mut (), &mut quiet()).unwrap();
    let unit = &sc.experiment.params.gyro;
    let q = (1.0 / sim::sensors::itg3200::LSB_PER_DPS).to_radians();
    let fs = 640.0;
    for (a, c) in r.columns.iter().enumerate() {
        let p = c.params.as_ref().unwrap();
        let n = unit.noise[a].white_density;
        let want = (n * n + q * q / 12.0 / fs).sqrt() * unit.scale[a];
        let got = p.adev_1s.unwrap();
        // 300 s: the OADEV at τ = 1 s has about 400 degrees of freedom, σ ≈ 3.5 %.
        assert!(
            (got / want - 1.0).abs() < 0.12,
            "{}: ADEV(1 s) {got:.4e} vs {want:.4e} rad/s",
            c.name
        );
        assert_eq!(c.unit, "rad/s");
    }
}
