//! End to end over loopback: the firmware model's receiver bytes sent to `basestation run
//! --source tcp-listen:…` (two connections at once) and `--source udp:…`. Every sample must
//! arrive, in order, bit for bit, on the stream it was sent on, and the latency from frame
//! arrival to pose must be reported.

use std::io::Write;
use std::net::{SocketAddr, TcpListener, TcpStream, UdpSocket};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use recording::{ReadOptions, Recording};
use sim::scenario::{Experiment, ScenarioFile, builtin};

/// A clean 2 s static recording of the model (seed `seed`), as the receiver's USB bytes.
fn receiver_bytes(seed: u64) -> Vec<u8> {
    let sets: Vec<String> = ["duration_s=2".to_string(), format!("seed={seed}")].to_vec();
    let file = ScenarioFile::resolve(builtin("static").unwrap(), "static", &sets).unwrap();
    let exp = Experiment::new(file, "static").unwrap();
    exp.run(Vec::new(), |_, _| {}).unwrap().1
}

/// A local port nobody listens on (the daemon binds it right after).
fn free_port(udp: bool) -> u16 {
    if udp {
        UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    } else {
        TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port()
    }
}

fn daemon(source: &str, csv_dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_basestation"))
        .args([
            "run",
            "--quiet",
            "--track",
            "--duration",
            "5",
            "--source",
            source,
        ])
        .arg("--csv-dir")
        .arg(csv_dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn finish(child: Child) -> String {
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The per-device sample CSVs the daemon wrote, in file-name order (stream number, then
/// device).
fn csvs(dir: &Path) -> Vec<Recording> {
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .filter(|p| !p.to_string_lossy().ends_with("-trajectory.csv"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| Recording::read_csv(p, &ReadOptions::default()).unwrap())
        .collect()
}

fn assert_same_samples(got: &Recording, expected: &Recording, what: &str) {
    assert_eq!(got.len(), expected.len(), "{what}: samples");
    for col in ["t", "ax", "ay", "az", "gx", "gy", "gz"] {
        assert_eq!(
            got.require(col).unwrap(),
            expected.require(col).unwrap(),
            "{what}: column {col}"
        );
    }
}

fn connect(addr: SocketAddr) -> TcpStream {
    let start = Instant::now();
    loop {
        match TcpStream::connect(addr) {
            Ok(s) => return s,
            Err(_) if start.elapsed() < Duration::from_secs(3) => {
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(e) => panic!("cannot connect to the daemon at {addr}: {e}"),
        }
    }
}

#[test]
fn two_tcp_connections_deliver_every_sample_on_their_own_streams() {
    let (a, b) = (receiver_bytes(3), receiver_bytes(4));
    let (ea, _) = pipeline::decode_to_recording(&a, None);
    let (eb, _) = pipeline::decode_to_recording(&b, None);
    assert_ne!(ea.require("ax").unwrap(), eb.require("ax").unwrap());
    let addr: SocketAddr = format!("127.0.0.1:{}", free_port(false)).parse().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let child = daemon(&format!("tcp-listen:{addr}"), dir.path());
    let (mut ca, mut cb) = (connect(addr), connect(addr));
    // Interleaved small writes, as two receivers would send at once.
    for (x, y) in a.chunks(300).zip(b.chunks(300)) {
        ca.write_all(x).unwrap();
        cb.write_all(y).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let (ra, rb) = (a.chunks(300).count(), b.chunks(300).count());
    for x in a.chunks(300).skip(rb) {
        ca.write_all(x).unwrap();
    }
    for y in b.chunks(300).skip(ra) {
        cb.write_all(y).unwrap();
    }
    drop((ca, cb));
    let stdout = finish(child);
    let got = csvs(dir.path());
    assert_eq!(got.len(), 2, "one CSV per connection's device:\n{stdout}");
    // Receivers are numbered by whose first frame the processing thread saw first, which the
    // two reader threads race for: match the CSVs to the connections by their content.
    let first_is_a = got[0].require("ax").unwrap() == ea.require("ax").unwrap();
    let (ga, gb) = if first_is_a {
        (&got[0], &got[1])
    } else {
        (&got[1], &got[0])
    };
    assert_same_samples(ga, &ea, "first connection");
    assert_same_samples(gb, &eb, "second connection");
    assert!(
        stdout.contains("0 frames dropped by the decoder"),
        "{stdout}"
    );
    assert!(
        stdout.contains("frame arrival → pose: p50"),
        "the latency must be reported:\n{stdout}"
    );
}

#[test]
fn udp_datagrams_deliver_every_sample() {
    let bytes = receiver_bytes(5);
    let (expected, _) = pipeline::decode_to_recording(&bytes, None);
    let addr: SocketAddr = format!("127.0.0.1:{}", free_port(true)).parse().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let child = daemon(&format!("udp:{addr}"), dir.path());
    // The daemon has bound once a datagram is no longer refused; give it the time to start.
    std::thread::sleep(Duration::from_millis(800));
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    for chunk in bytes.chunks(400) {
        sock.send_to(chunk, addr).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let stdout = finish(child);
    let got = csvs(dir.path());
    assert_eq!(got.len(), 1, "{stdout}");
    assert_same_samples(&got[0], &expected, "over UDP");
    assert!(
        stdout.contains("0 frames dropped by the decoder"),
        "{stdout}"
    );
}
