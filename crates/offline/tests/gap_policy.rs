//! The gap policy and the rate inference are one policy for every input format: a recording with
//! lost radio packets gives the same error, the same filled series and the same longest stretch
//! whether it is read from CSV, MCAP or the raw USB stream.

mod common;

use std::path::{Path, PathBuf};

use common::{quiet, sim, write_mcap};
use offline::allan::{self, AllanOptions};
use offline::series::{GapOptions, GapPolicy};

/// A 20 s static recording with lost packets, as CSV, MCAP and raw stream.
fn lossy(dir: &Path) -> [PathBuf; 3] {
    let (_, all) = sim("static", 11, &["duration_s=20", "channel.loss=0.01"]);
    let lost: u64 = all
        .simulated
        .recording
        .meta("samples_missing")
        .unwrap()
        .parse()
        .unwrap();
    assert!(lost > 0, "the channel lost no packet");
    let csv = dir.join("lossy.csv");
    all.simulated.recording.write_csv(&csv).unwrap();
    let mcap = dir.join("lossy.mcap");
    write_mcap(&mcap, &all.raw);
    let bin = dir.join("lossy.bin");
    std::fs::write(&bin, &all.raw).unwrap();
    [csv, mcap, bin]
}

fn opts(policy: GapPolicy, max_fill: usize) -> AllanOptions {
    AllanOptions {
        columns: Some(vec!["gx".into(), "az".into()]),
        gaps: GapOptions { policy, max_fill },
        ..Default::default()
    }
}

fn load(path: &Path, o: &AllanOptions) -> anyhow::Result<allan::Series> {
    allan::load(path, o, &mut (), &mut quiet())
}

#[test]
fn refuse_names_the_same_row_for_csv_mcap_and_raw_stream() {
    let dir = tempfile::tempdir().unwrap();
    let paths = lossy(dir.path());
    let errors: Vec<String> = paths
        .iter()
        .map(|p| format!("{:#}", load(p, &opts(GapPolicy::Refuse, 16)).unwrap_err()))
        .collect();
    for (p, e) in paths.iter().zip(&errors) {
        assert!(e.contains("gap in the record at data row"), "{e}");
        assert!(e.contains("t jumps"), "{e}");
        // The same message after the file name.
        let name = p.display().to_string();
        assert_eq!(
            e.strip_prefix(&name),
            errors[0].strip_prefix(&paths[0].display().to_string())
        );
    }
}

#[test]
fn interpolate_and_longest_give_the_same_series_for_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let paths = lossy(dir.path());
    for policy in [GapPolicy::Interpolate, GapPolicy::Longest] {
        let series: Vec<allan::Series> = paths
            .iter()
            .map(|p| load(p, &opts(policy, 64)).unwrap())
            .collect();
        let s0 = &series[0];
        match policy {
            // Every lost sample filled: one sample per sample period from the first to the last.
            GapPolicy::Interpolate => {
                let t = recording::Recording::read_csv(&paths[0], &Default::default()).unwrap();
                let t = t.column("t").unwrap();
                let span = ((t[t.len() - 1] - t[0]) * 640.0).round() as usize + 1;
                assert_eq!(s0.samples(), span);
                assert!(s0.gaps[0].ends_with("missing samples filled by linear interpolation"));
            }
            GapPolicy::Longest => {
                assert!(s0.samples() < s0.rows_total as usize && !s0.gaps.is_empty());
            }
            GapPolicy::Refuse => unreachable!(),
        }
        for s in &series[1..] {
            assert_eq!(s.data, s0.data, "{policy}");
            assert_eq!((s.first_row, s.rows_total), (s0.first_row, s0.rows_total));
            assert_eq!(s.gaps, s0.gaps);
            assert_eq!(s.rate, s0.rate);
        }
    }
    // A limit below the longest burst refuses it, naming the limit.
    let e = load(&paths[1], &opts(GapPolicy::Interpolate, 1)).unwrap_err();
    assert!(
        format!("{e:#}").contains("longer than --max-fill 1"),
        "{e:#}"
    );
}

#[test]
fn the_rate_comes_from_the_argument_the_metadata_or_the_time_steps() {
    let dir = tempfile::tempdir().unwrap();
    let (_, all) = sim("static", 12, &["duration_s=5"]);
    let rec = &all.simulated.recording;
    let with_meta = dir.path().join("meta.csv");
    rec.write_csv(&with_meta).unwrap();
    let mcap = dir.path().join("s.mcap");
    write_mcap(&mcap, &all.raw);
    // Without metadata: the median step of the first 2001 rows (the device clock's 30 ppm
    // are in the decoded time line's period, so this is the device's own 640 Hz).
    let bare = dir.path().join("bare.csv");
    let text = {
        let mut v = Vec::new();
        rec.write_csv_to(&mut v).unwrap();
        String::from_utf8(v)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with("# rate_hz"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    std::fs::write(&bare, text).unwrap();
    let o = opts(GapPolicy::Longest, 0);
    for (path, source) in [
        (&with_meta, "metadata rate_hz"),
        (&mcap, "metadata rate_hz"),
        (&bare, "1/median(dt) of the first 2001 rows"),
    ] {
        let s = load(path, &o).unwrap();
        assert_eq!(s.rate.source, source, "{}", path.display());
        assert!((s.rate.hz - 640.0).abs() < 1e-6, "{} Hz", s.rate.hz);
    }
    let given = AllanOptions {
        rate_hz: Some(100.0),
        ..o.clone()
    };
    let s = load(&mcap, &given).unwrap();
    assert_eq!((s.rate.hz, s.rate.source.as_str()), (100.0, "--rate"));
}
