//! Replaying a recording's raw USB channel reproduces the live outputs bit for bit.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_basestation"))
}

fn only_csv(dir: &std::path::Path) -> std::path::PathBuf {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    assert_eq!(v.len(), 1, "{v:?}");
    v.remove(0)
}

#[test]
fn replay_of_the_raw_channel_reproduces_the_live_samples() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("live.mcap");
    let live = dir.path().join("live");
    let again = dir.path().join("again");
    let out = bin()
        .args([
            "run",
            "--quiet",
            "--source",
            "sim:static,duration_s=5,channel.loss=0.05,channel.ber=1e-4",
        ])
        .arg("--record")
        .arg(&rec)
        .arg("--csv-dir")
        .arg(&live)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = bin()
        .args(["run", "--quiet", "--source"])
        .arg(format!("file:{}", rec.display()))
        .arg("--csv-dir")
        .arg(&again)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a = std::fs::read(only_csv(&live)).unwrap();
    let b = std::fs::read(only_csv(&again)).unwrap();
    assert!(a.len() > 10_000);
    assert!(a == b, "replayed CSV differs from the live one");
}
