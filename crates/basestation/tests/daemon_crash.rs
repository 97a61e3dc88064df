//! `kill -9` during a recording loses at most about the last second: the recorder flushes on a
//! ≤ 1 s timer, and `basestation mcap recover` rebuilds an indexed file from what reached disk.

use std::process::Command;
use std::time::{Duration, Instant};

use recording::{ReadOptions, Recording};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_basestation"))
}

#[test]
fn kill_9_then_recover_loses_at_most_the_last_second() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("killed.mcap");
    let mut child = bin()
        .args([
            "run",
            "--quiet",
            "--realtime",
            "--source",
            "sim:static,duration_s=60",
            "--record",
        ])
        .arg(&rec)
        .spawn()
        .unwrap();
    let started = Instant::now();
    std::thread::sleep(Duration::from_millis(4000));
    child.kill().unwrap(); // SIGKILL: no handler runs, nothing is finished.
    let killed_after = started.elapsed().as_secs_f64();
    child.wait().unwrap();

    let fixed = dir.path().join("fixed.mcap");
    let status = bin()
        .args(["mcap", "recover"])
        .arg(&rec)
        .arg("--out")
        .arg(&fixed)
        .status()
        .unwrap();
    // 0: everything recovered, 3: data was dropped (the unflushed tail); 1 would mean nothing.
    assert!(
        matches!(status.code(), Some(0 | 3)),
        "recover exit {status:?}"
    );
    let csv = dir.path().join("fixed.csv");
    let out = bin()
        .arg("export")
        .arg(&fixed)
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = Recording::read_csv(&csv, &ReadOptions::default()).unwrap();
    let last_t = r.require("t").unwrap().last().copied().unwrap_or(0.0);
    // The simulated device starts within a fraction of a second of the process and streams in
    // real time; one second of flush interval plus start-up and chunking slack.
    assert!(
        last_t >= killed_after - 2.0,
        "recovered up to t = {last_t:.2} s of a recording killed after {killed_after:.2} s"
    );
}
