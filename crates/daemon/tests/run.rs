//! A run from a typed configuration to a typed summary: the summary's counters are the receive
//! path's own, and configuration errors stop the start with what is wrong and where.

use std::path::Path;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;

use daemon::{Calibration, Daemon, DaemonConfig, Notice, NoticeKind, SourceSpec};

fn run(config: DaemonConfig) -> daemon::Summary {
    daemon::run(config, Arc::new(AtomicBool::new(false))).unwrap()
}

/// A recording as CSV (empty cells are NaN, which never compare equal as numbers).
fn csv(r: &recording::Recording) -> Vec<u8> {
    let mut out = Vec::new();
    r.write_csv_to(&mut out).unwrap();
    out
}

fn start_error(config: DaemonConfig) -> String {
    match Daemon::start(config) {
        Ok(_) => panic!("the start should have failed"),
        Err(e) => format!("{e:#}"),
    }
}

#[test]
fn the_summary_counts_what_the_receive_path_counted() {
    // A lossy channel with bit errors, captured as the receiver's USB bytes.
    let sets: Vec<String> = ["duration_s=6", "channel.loss=0.03", "channel.ber=3e-5"]
        .map(String::from)
        .to_vec();
    let (_, bytes) = daemon::simsource::experiment("walk", &sets)
        .unwrap()
        .run(Vec::new(), |_, _| {})
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("walk.bin");
    std::fs::write(&bin, &bytes).unwrap();
    let (expected, pipeline) = pipeline::decode_to_recording(&bytes, None);

    let notices = Arc::new(Mutex::new(Vec::<Notice>::new()));
    let n = notices.clone();
    let mut config = DaemonConfig::new(vec![SourceSpec::File(bin.clone())]).collecting();
    config.on_notice = Some(Arc::new(move |x: &Notice| {
        n.lock().unwrap().push(x.clone())
    }));
    let s = run(config);

    assert_eq!(s.streams.len(), 1);
    let st = &s.streams[0];
    assert_eq!(st.label, format!("file:{}", bin.display()));
    assert_eq!((st.stream, st.receiver), (0, 0));
    assert_eq!(st.decoder, pipeline.stats().decoder);
    assert_eq!(st.receiver_status, pipeline.stats().receiver);
    assert!(st.receiver_status.is_some_and(|r| r.radio_crc_failures > 0));
    let devices: Vec<_> = pipeline.devices().cloned().collect();
    assert_eq!(st.devices, devices);
    assert!(devices[0].packets_lost > 0 && devices[0].gaps > 0);
    assert_eq!(st.failure, None);
    assert_eq!(s.link.samples, devices[0].samples);
    assert_eq!(s.samples(), devices[0].samples);
    assert_eq!(s.link.packets_lost, devices[0].packets_lost);
    assert_eq!(s.link.samples_missing, devices[0].samples_missing);
    assert_eq!(s.dropped_bytes, 0, "a replay waits, never drops");
    // The collected samples are what the receive path decoded.
    assert_eq!(s.collected.len(), 1);
    assert!(
        csv(&s.collected[0].recording) == csv(&expected),
        "the collected samples differ from the receive path's"
    );
    assert!(!s.collected[0].truncated);
    // No recording, no live processing, no latency (a replay's times are not today's).
    assert!(s.recording.is_none() && s.live.is_empty());
    assert_eq!(s.latency.count, 0);
    assert!(s.notices.is_empty() && notices.lock().unwrap().is_empty());
}

#[test]
fn notices_reach_the_callback_as_they_come_and_the_summary() {
    let notices = Arc::new(Mutex::new(Vec::<Notice>::new()));
    let n = notices.clone();
    let mut config = DaemonConfig::new(vec!["udp:127.0.0.1:0".parse().unwrap()]);
    config.on_notice = Some(Arc::new(move |x: &Notice| {
        n.lock().unwrap().push(x.clone())
    }));
    config.duration_s = Some(0.3);
    let s = run(config);
    let got = notices.lock().unwrap().clone();
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].kind, NoticeKind::Source);
    assert!(
        got[0].text.starts_with("listening on udp 127.0.0.1:"),
        "{got:?}"
    );
    assert_eq!(s.notices, vec![got[0].text.clone()]);
}

#[test]
fn a_bad_source_says_what_is_wrong() {
    let e = "pigeon:coop".parse::<SourceSpec>().unwrap_err().to_string();
    assert!(e.contains("pigeon") && e.contains("sim:"), "{e}");
    let e = "tcp:9000".parse::<SourceSpec>().unwrap_err().to_string();
    assert!(e.contains("tcp-listen"), "{e}");
    let missing = Path::new("no/such/capture.bin");
    let e = start_error(DaemonConfig::new(vec![SourceSpec::File(missing.into())]));
    assert!(
        e.contains("no/such/capture.bin") && e.contains("no such file"),
        "{e}"
    );
    let e = start_error(DaemonConfig::new(vec!["sim:nosuch".parse().unwrap()]));
    assert!(e.contains("nosuch") && e.contains("walk"), "{e}");
}

/// A source that cannot be opened fails the start, saying why and what to do, instead of a run
/// that records nothing and ends as if all were well; `wait_for_sources` retries what a retry
/// can cure, never what it cannot.
#[test]
fn a_source_that_cannot_be_opened_fails_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let refused = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap()
    };
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let taken_addr = taken.local_addr().unwrap();
    let not_mcap = dir.path().join("x.mcap");
    std::fs::write(&not_mcap, b"not a recording").unwrap();
    let cases: Vec<(String, &str)> = vec![
        (format!("tcp:{refused}"), "cannot connect"),
        (format!("tcp-listen:{taken_addr}"), "cannot bind"),
        (format!("file:{}", dir.path().display()), "is a directory"),
        (format!("file:{}", not_mcap.display()), "not an MCAP file"),
        ("serial:/dev/null".into(), "not a serial port"),
        (
            format!("serial:{}", not_mcap.display()),
            "not a serial port",
        ),
    ];
    for (spec, want) in &cases {
        let e = start_error(DaemonConfig::new(vec![spec.parse().unwrap()]));
        assert!(e.contains(want), "{spec}: {e}");
    }
    // Asked to wait, a refused connection is retried (the run starts and ends at its duration,
    // saying so in notices); a directory is still refused.
    let waiting = DaemonConfig {
        wait_for_sources: true,
        duration_s: Some(0.5),
        ..DaemonConfig::new(vec![format!("tcp:{refused}").parse().unwrap()])
    };
    let s = daemon::run(waiting, Arc::new(AtomicBool::new(false))).unwrap();
    assert!(
        s.notices
            .iter()
            .any(|n| n.contains("cannot connect") && n.contains("retrying")),
        "{:?}",
        s.notices
    );
    let e = start_error(DaemonConfig {
        wait_for_sources: true,
        ..DaemonConfig::new(vec![
            format!("file:{}", dir.path().display()).parse().unwrap(),
        ])
    });
    assert!(e.contains("is a directory"), "{e}");
    drop(taken);
}

#[test]
fn an_unreadable_or_bad_calibration_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.toml");
    let e = format!("{:#}", Calibration::load(&missing).unwrap_err());
    assert!(e.contains("missing.toml"), "{e}");
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "format = \"microimu-calibration\"\nversion = 1\n[accel]\nS = 3\n",
    )
    .unwrap();
    let e = format!("{:#}", Calibration::load(&bad).unwrap_err());
    assert!(e.contains("bad.toml"), "{e}");
}

#[test]
fn a_recording_that_cannot_be_created_stops_the_start_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/rec.mcap");
    let e = start_error(
        DaemonConfig::new(vec!["sim:static,duration_s=1".parse().unwrap()]).recording(&path),
    );
    assert!(e.contains("rec.mcap"), "{e}");
}

#[test]
fn a_real_time_simulation_ends_at_stop_as_a_normal_end() {
    // Ten minutes of real time: the run can only end this test by seeing the stop.
    let mut config = DaemonConfig::new(vec!["sim:static,duration_s=600".parse().unwrap()]);
    config.realtime = true;
    let tap = daemon::Tap::default();
    let sub = tap.subscribe();
    let d = Daemon::start(config.with_tap(tap)).unwrap();
    // Stop once samples flow.
    while sub.recv().unwrap().samples.is_empty() {}
    d.stop();
    let s = d.join().unwrap();
    let st = &s.streams[0];
    assert_eq!(st.failure, None, "a stop is not a failure");
    let samples = st.devices[0].samples;
    assert!(samples > 0 && samples < 600 * 640, "{samples} samples");
}
