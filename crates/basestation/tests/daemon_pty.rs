//! End to end through a real pseudo-terminal pair: the firmware model's receiver bytes are
//! written to one end, `basestation run --source serial:<other end>` reads them like a USB
//! receiver. Every sample the channel did not drop must arrive, in order, bit for bit, and the
//! daemon's loss counts must equal what the channel and receiver injected.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use recording::{ReadOptions, Recording};
use serialport::SerialPort;
use sim::scenario::{Experiment, ScenarioFile, builtin};

#[test]
fn serial_pty_delivers_every_sample_the_channel_kept() {
    let sets: Vec<String> = [
        "duration_s=3",
        "channel.loss=0.02",
        "channel.ber=1e-4",
        "seed=11",
    ]
    .map(String::from)
    .to_vec();
    let file = ScenarioFile::resolve(builtin("static").unwrap(), "static", &sets).unwrap();
    let exp = Experiment::new(file, "static").unwrap();
    let (stats, bytes) = exp.run(Vec::new(), |_, _| {}).unwrap();
    assert!(
        stats.channel.lost > 0 && stats.receiver.crc_failures > 0,
        "{stats:?}"
    );
    let (expected, _) = pipeline::decode_to_recording(&bytes, None);

    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let slave_path = slave.name().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_basestation"))
        .args(["run", "--quiet", "--duration", "6", "--source"])
        .arg(format!("serial:{slave_path}"))
        .arg("--csv-dir")
        .arg(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Give the daemon time to open the port, then write as a receiver would: small bursts.
    std::thread::sleep(Duration::from_millis(800));
    for chunk in bytes.chunks(512) {
        master.write_all(chunk).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    master.flush().unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    drop(slave);

    let csv = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "csv"))
        .unwrap_or_else(|| panic!("no CSV written; daemon said:\n{stdout}"));
    let got = Recording::read_csv(&csv, &ReadOptions::default()).unwrap();
    assert_eq!(
        got.len(),
        expected.len(),
        "samples through the pty vs decoded directly"
    );
    for col in ["t", "ax", "ay", "az", "gx", "gy", "gz"] {
        assert_eq!(
            got.require(col).unwrap(),
            expected.require(col).unwrap(),
            "column {col}"
        );
    }
    let lost = stats.channel.lost + stats.receiver.crc_failures + stats.receiver.format_failures;
    assert!(
        stdout.contains(&format!("{lost} packets lost")),
        "the daemon must count the {lost} packets the channel dropped or corrupted:\n{stdout}"
    );
    assert!(
        stdout.contains("0 frames dropped by the decoder"),
        "{stdout}"
    );
}
