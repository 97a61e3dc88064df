//! Simulation is reproducible by seed, lists its scenarios as data, and its raw stream exports
//! from an MCAP recording to the same CSV as the decoded run.

mod common;

use common::{quiet, sim, write_mcap};
use offline::simulate;

#[test]
fn the_same_seed_gives_the_same_run_and_another_seed_another() {
    let sets = ["duration_s=3"];
    let (_, a) = sim("static", 7, &sets);
    let (_, b) = sim("static", 7, &sets);
    let (_, c) = sim("static", 8, &sets);
    let csv = |r: &recording::Recording| {
        let mut v = Vec::new();
        r.write_csv_to(&mut v).unwrap();
        v
    };
    // Compared as written (empty cells are NaN in memory, which is never equal to itself).
    assert!(a.raw == b.raw, "same seed, other bytes");
    assert!(csv(&a.simulated.recording) == csv(&b.simulated.recording));
    assert!(a.truth == b.truth);
    assert!(a.raw != c.raw, "other seed, same bytes");
    assert_eq!(a.simulated.recording.meta("seed"), Some("7"));
    assert_eq!(a.truth.len() as u64, a.simulated.stats.samples);
}

#[test]
fn calibration_scenarios_carry_their_labels_and_scenarios_list_as_data() {
    let (_, cube) = sim("cube", 3, &["duration_s=20"]);
    let pose = cube.simulated.recording.column("pose").unwrap();
    assert!(pose.iter().any(|p| p.is_finite()) && pose.iter().any(|p| p.is_nan()));
    let all = simulate::list(None).unwrap();
    let names: Vec<&str> = all.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(names, simulate::builtin_names());
    let walk = simulate::list(Some("walk")).unwrap();
    assert_eq!(walk.len(), 1);
    assert!(walk[0].duration_s > 0.0);
    assert!(walk[0].keys.iter().any(|(k, _)| k == "channel.loss"));
    let e = simulate::scenario("nowhere", None, &[]).err().unwrap();
    assert!(e.to_string().contains("unknown scenario"), "{e}");
    let e = simulate::scenario("static", None, &["channel.bre=1".into()])
        .err()
        .unwrap();
    assert!(format!("{e:#}").contains("channel.bre"), "{e:#}");
}

#[test]
fn truth_csv_has_one_row_per_sample_with_its_header() {
    let (sc, all) = sim("static", 9, &["duration_s=1"]);
    let mut out = Vec::new();
    simulate::write_truth_header(&mut out, &sc.experiment).unwrap();
    for (k, s) in all.truth.iter().enumerate() {
        simulate::write_truth_row(&mut out, k as u64, s).unwrap();
    }
    let rec = recording::Recording::read_csv_from(
        std::io::Cursor::new(out),
        std::path::Path::new("truth.csv"),
        &Default::default(),
    )
    .unwrap();
    assert_eq!(rec.len(), all.truth.len());
    assert_eq!(rec.names().join(","), simulate::TRUTH_HEADER);
    assert_eq!(rec.meta("seed"), Some("9"));
    assert_eq!(rec.column("temp").unwrap()[0], all.truth[0].temp_c);
    let params = simulate::params_toml(&sc.experiment).unwrap();
    assert!(params.starts_with("# true error parameters"));
    let back: sim::scenario::ScenarioFile =
        toml::from_str(&simulate::scenario_toml(&sc.experiment).unwrap()).unwrap();
    assert_eq!(back.seed, 9);
}

#[test]
fn export_round_trip_gives_the_decoded_run() {
    let dir = tempfile::tempdir().unwrap();
    let (_, all) = sim("walk", 10, &["duration_s=8"]);
    let mcap = dir.path().join("walk.mcap");
    write_mcap(&mcap, &all.raw);
    let csv = dir.path().join("walk.csv");
    let exported = offline::export::export(&mcap, &csv, 0, None, &mut quiet()).unwrap();
    let back = recording::Recording::read_csv(&csv, &Default::default()).unwrap();
    let decoded = &all.simulated.recording;
    assert_eq!(back.len(), decoded.len());
    for name in ["t", "ax", "gz", "mx", "temp", "temp_gyro"] {
        let (a, b) = (back.column(name).unwrap(), decoded.column(name).unwrap());
        assert!(
            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{name}"
        );
    }
    assert_eq!(
        exported.meta("source"),
        Some(mcap.display().to_string().as_str())
    );
    assert!(back.meta("session_software").is_some());
}
