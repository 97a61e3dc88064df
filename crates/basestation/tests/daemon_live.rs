//! Live calibration and tracking in the daemon (`run --calibration --track`): the live path gives
//! the same trajectory as the offline `track` on the same samples, a replay of the recording
//! reproduces it, poses are recorded, and receivers that share device addresses stay apart.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_basestation"))
}

fn calibration() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model_calibration.toml")
}

fn ok(cmd: &mut Command) -> String {
    ok_with_stderr(cmd).0
}

/// Runs `cmd`, asserts that it succeeded, returns (stdout, stderr).
fn ok_with_stderr(cmd: &mut Command) -> (String, String) {
    let out = cmd.output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert!(out.status.success(), "{cmd:?}\n{stdout}\n{stderr}");
    (stdout, stderr)
}

/// Runs `cmd`, asserts that it failed with exit status 1, returns (stdout, stderr).
fn failed_with_stderr(cmd: &mut Command) -> (String, String) {
    let out = cmd.output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    );
    assert_eq!(out.status.code(), Some(1), "{cmd:?}\n{stdout}\n{stderr}");
    (stdout, stderr)
}

/// Rows of a CSV file (comment lines skipped), header first.
fn rows(p: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn column(rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let k = rows[0].iter().position(|h| h == name).unwrap();
    rows[1..].iter().map(|r| r[k].parse().unwrap()).collect()
}

#[test]
fn live_tracking_matches_offline_track_and_replays_identically() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = d.join("live.mcap");
    let summary = ok(bin()
        .args(["run", "--quiet", "--track", "--calibration"])
        .arg(calibration())
        .args([
            "--source",
            "sim:walk,channel.loss=0.01,channel.ber=2e-5",
            "--record",
        ])
        .arg(&rec)
        .arg("--csv-dir")
        .arg(d.join("live")));
    assert!(summary.contains("tracked"), "{summary}");

    // Offline: the same decoded samples through `track` with the same calibration.
    let samples = d.join("live/stream0-device1.csv");
    ok(bin()
        .arg("track")
        .arg(&samples)
        .arg("--calibration")
        .arg(calibration())
        .arg("--out")
        .arg(d.join("offline.csv")));
    let live = rows(&d.join("live/stream0-device1-trajectory.csv"));
    let offline = rows(&d.join("offline.csv"));
    let (lt, ot) = (column(&live, "t"), column(&offline, "t"));
    assert!(lt.len() > 4000, "{} live poses", lt.len());
    // Live poses are every 10th sample's state; find each in the offline trajectory by time.
    let mut worst: f64 = 0.0;
    for c in ["x", "y", "z", "qw", "qz"] {
        let (lv, ov) = (column(&live, c), column(&offline, c));
        let mut j = 0;
        for (i, &t) in lt.iter().enumerate() {
            while j < ot.len() && ot[j] < t - 1e-9 {
                j += 1;
            }
            assert!(
                j < ot.len() && (ot[j] - t).abs() < 1e-9,
                "pose at t={t} not offline"
            );
            worst = worst.max((lv[i] - ov[j]).abs());
        }
    }
    // The CSV writes doubles in their shortest round-trip form and both paths apply the same
    // calibration arithmetic, so the live and offline trajectories are identical.
    assert!(
        worst == 0.0,
        "live and offline trajectories differ by {worst}"
    );

    // The pose channel is in the recording.
    let info = ok(bin().args(["mcap", "info"]).arg(&rec));
    assert!(info.contains("/imu/1/pose"), "{info}");
    assert!(info.contains("geometry_msgs/msg/PoseStamped"), "{info}");

    // Replaying the recording with the same options reproduces the trajectory bit for bit.
    ok(bin()
        .args(["run", "--quiet", "--track", "--calibration"])
        .arg(calibration())
        .arg("--source")
        .arg(format!("file:{}", rec.display()))
        .arg("--csv-dir")
        .arg(d.join("again")));
    let a = std::fs::read(d.join("live/stream0-device1-trajectory.csv")).unwrap();
    let b = std::fs::read(d.join("again/stream0-device1-trajectory.csv")).unwrap();
    assert!(a == b, "replayed trajectory differs from the live one");
}

#[test]
fn receivers_sharing_a_device_address_stay_apart() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = d.join("two.mcap");
    ok(bin()
        .args([
            "run",
            "--quiet",
            "--source",
            "sim:static,duration_s=3,seed=1",
            "--source",
            "sim:static,duration_s=3,seed=2",
            "--record",
        ])
        .arg(&rec)
        .arg("--csv-dir")
        .arg(d.join("live")));
    let info = ok(bin().args(["mcap", "info"]).arg(&rec));
    for topic in [
        "/usb/raw ",
        "/rx1/usb/raw",
        "/imu/1/imu ",
        "/rx1/imu/1/imu ",
    ] {
        assert!(info.contains(topic), "{topic} missing:\n{info}");
    }
    // Each receiver's metadata says where its bytes came from.
    let meta = recording::mcap::read_raw(&rec).unwrap().metadata;
    let mut sources: Vec<&str> = ["receiver/0", "receiver/1"]
        .iter()
        .map(|k| meta[*k]["source"].as_str())
        .collect();
    sources.sort_unstable();
    assert_eq!(
        sources,
        [
            "sim:static,duration_s=3,seed=1",
            "sim:static,duration_s=3,seed=2"
        ]
    );
    // Each receiver's device exports on its own, and differs from the other's.
    let e0 = d.join("e0.csv");
    let e1 = d.join("e1.csv");
    ok(bin().arg("export").arg(&rec).arg("--out").arg(&e0));
    ok(bin()
        .arg("export")
        .arg(&rec)
        .args(["--receiver", "1", "--out"])
        .arg(&e1));
    let (a0, a1) = (rows(&e0), rows(&e1));
    assert!(a0.len() > 1500 && a1.len() > 1500);
    assert_ne!(column(&a0, "ax"), column(&a1, "ax"), "two units, two seeds");
    let bad = bin()
        .arg("export")
        .arg(&rec)
        .args(["--receiver", "7", "--out"])
        .arg(d.join("e7.csv"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("no receiver 7"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    // A replay keeps them apart too: the same two CSVs as the live run.
    ok(bin()
        .args(["run", "--quiet", "--source"])
        .arg(format!("file:{}", rec.display()))
        .arg("--csv-dir")
        .arg(d.join("again")));
    for f in ["stream0-device1.csv", "stream1-device1.csv"] {
        let a = std::fs::read(d.join("live").join(f)).unwrap();
        let b = std::fs::read(d.join("again").join(f)).unwrap();
        assert!(a == b, "{f}: replay differs");
    }
}

#[test]
fn a_bad_calibration_file_stops_the_start_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "format = \"microimu-calibration\"\nversion = 1\n[accel]\nS = 3\n",
    )
    .unwrap();
    let out = bin()
        .args(["run", "--quiet", "--track", "--calibration"])
        .arg(&bad)
        .args(["--source", "sim:static,duration_s=1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml"), "{err}");
}

#[test]
fn a_failing_disk_stops_the_recording_loudly_but_not_the_live_pipeline() {
    // A file-size limit makes the disk "full" after 256 KiB of recording (SIGXFSZ ignored, so
    // the write fails with EFBIG as on a full disk); the walk needs about 2.5 MB.
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("full.mcap");
    let (stdout, stderr) = failed_with_stderr(
        Command::new("sh")
            .arg("-c")
            .arg(r#"trap '' XFSZ; ulimit -f 512; exec "$0" "$@""#)
            .arg(env!("CARGO_BIN_EXE_basestation"))
            .args(["run", "--track", "--source", "sim:walk", "--record"])
            .arg(&rec),
    );
    assert!(stderr.contains("recording stopped"), "{stderr}");
    assert!(stdout.contains("STOPPED EARLY"), "{stdout}");
    assert!(
        stderr.contains("error: the recording stopped early"),
        "{stderr}"
    );
    // Decoding and tracking went on to the end of the walk (42,848 samples reach the daemon on
    // the default channel; the tracker's poses cover all of them).
    let tracked = stdout
        .split("tracked ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse::<u64>().ok())
        .unwrap_or(0);
    assert!(tracked > 42_000, "{stdout}");
    // What reached the disk is a readable, recoverable recording up to the failure.
    let fixed = dir.path().join("fixed.mcap");
    let r = bin()
        .args(["mcap", "recover"])
        .arg(&rec)
        .arg("--out")
        .arg(&fixed)
        .output()
        .unwrap();
    assert!(fixed.exists(), "{}", String::from_utf8_lossy(&r.stderr));
    // 0: all recovered, 3: the unwritten tail was dropped; 1 would mean nothing readable.
    assert!(matches!(r.status.code(), Some(0 | 3)), "recover: {r:?}");
    // And it holds the walk up to the failure: samples a reader can export.
    let csv = dir.path().join("fixed.csv");
    let e = bin()
        .arg("export")
        .arg(&fixed)
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    let n = rows(&csv).len() - 1;
    assert!(n > 1000, "only {n} samples recovered");
}

#[cfg(target_os = "linux")]
#[test]
fn a_disk_that_fails_only_at_the_end_still_reports_the_recording_stopped_early() {
    // A one-second run fits in the first chunk, so nothing reaches /dev/full until the
    // recording is finished: the failure comes after every hand-over succeeded.
    let (stdout, _) = failed_with_stderr(bin().args([
        "run",
        "--source",
        "sim:static,duration_s=1",
        "--record",
        "/dev/full",
    ]));
    assert!(stdout.contains("STOPPED EARLY"), "{stdout}");
    assert!(stdout.contains("No space left on device"), "{stdout}");
    // The cause is said once, not once per level of the error chain.
    assert_eq!(
        stdout.matches("I/O error from writing").count(),
        1,
        "{stdout}"
    );
}
