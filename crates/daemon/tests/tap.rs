//! The live tap on a simulated walk with calibration, tracking and recording: subscribers, stalled
//! or not, change nothing the daemon delivers or records; a stalled one loses only its own
//! updates, within its queue's bound; an active one receives every sample the daemon delivered
//! except what the tap reports as cut; a subscriber that goes away detaches.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use daemon::{
    Calibration, Daemon, DaemonConfig, RecvError, SourceSpec, Summary, Tap, TapOptions, TapUpdate,
};

fn calibration() -> Calibration {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../basestation/tests/data/model_calibration.toml");
    Calibration::load(&p).unwrap()
}

/// A 12 s walk on a lossy channel, calibrated, tracked, recorded to `record`, collected.
fn walk(record: PathBuf, tap: Tap) -> DaemonConfig {
    DaemonConfig::new(vec![
        "sim:walk,duration_s=12,channel.loss=0.02".parse().unwrap(),
    ])
    .recording(record)
    .calibrated(calibration())
    .tracking(ekf::track::TrackConfig::default())
    .collecting()
    .with_tap(tap)
}

fn run(config: DaemonConfig) -> Summary {
    daemon::run(config, Arc::new(AtomicBool::new(false))).unwrap()
}

/// A recording as CSV (empty cells are NaN, which never compare equal as numbers).
fn csv(r: &recording::Recording) -> Vec<u8> {
    let mut out = Vec::new();
    r.write_csv_to(&mut out).unwrap();
    out
}

/// Messages per topic of a recording.
fn topics(path: &Path) -> BTreeMap<String, u64> {
    recording::mcap::info(path)
        .unwrap()
        .channels
        .into_iter()
        .map(|c| (c.topic, c.messages))
        .collect()
}

/// What an active subscriber saw.
#[derive(Default)]
struct Seen {
    updates: u64,
    samples: u64,
    samples_cut: u64,
    poses: u64,
    poses_cut: u64,
    last: Option<Arc<TapUpdate>>,
    seqs: Vec<u64>,
    indices: Vec<u64>,
}

#[test]
fn subscribers_stalled_or_active_change_nothing_the_daemon_delivers_or_records() {
    let dir = tempfile::tempdir().unwrap();

    // Without a subscriber.
    let plain = run(walk(dir.path().join("plain.mcap"), Tap::default()));
    assert_eq!(plain.tap.updates, 0, "nothing is published to nobody");

    // With one subscriber that never reads and one that reads everything; an update after
    // every input (the simulation runs much faster than real time, and the whole walk takes
    // the processing thread less than the default interval).
    let tap = Tap::new(TapOptions {
        interval_s: 0.0,
        ..TapOptions::default()
    });
    let stalled = tap.subscribe_with_queue(2);
    let active = tap.subscribe_with_queue(1 << 16);
    let reader = std::thread::spawn(move || {
        let mut seen = Seen::default();
        for u in active.iter() {
            seen.updates += 1;
            seen.samples += u.samples.len() as u64;
            seen.samples_cut += u.samples_cut;
            seen.poses += u.poses.len() as u64;
            seen.poses_cut += u.poses_cut;
            seen.seqs.push(u.seq);
            seen.indices.extend(u.samples_of(0).map(|x| x.index));
            seen.last = Some(u);
        }
        (seen, active.lost())
    });
    let tapped = run(walk(dir.path().join("tapped.mcap"), tap));
    let (seen, active_lost) = reader.join().unwrap();

    // The daemon delivered, tracked and recorded exactly the same.
    assert!(plain.link.samples > 7000, "{:?}", plain.link);
    assert_eq!(tapped.link.samples, plain.link.samples);
    assert_eq!(tapped.link.poses, plain.link.poses);
    assert_eq!(tapped.collected.len(), 1);
    assert!(
        csv(&tapped.collected[0].recording) == csv(&plain.collected[0].recording),
        "not the same samples"
    );
    let track = |s: &Summary| s.live[0].tracking.clone().unwrap();
    assert!(
        track(&tapped).trajectory == track(&plain).trajectory,
        "not the same poses"
    );
    let (p, t) = (
        topics(&dir.path().join("plain.mcap")),
        topics(&dir.path().join("tapped.mcap")),
    );
    assert_eq!(t, p, "the same messages recorded on every topic");
    let imu_messages: u64 = t
        .iter()
        .filter(|(k, _)| k.ends_with("/imu"))
        .map(|(_, n)| n)
        .sum();
    assert_eq!(imu_messages, tapped.link.samples, "every sample recorded");
    assert_eq!(tapped.recording.as_ref().unwrap().dropped, 0);

    // The active subscriber lost nothing and got every sample but those cut.
    assert_eq!(active_lost, 0);
    assert_eq!(seen.updates, tapped.tap.updates);
    assert_eq!(seen.seqs, (0..seen.updates).collect::<Vec<_>>());
    assert_eq!(seen.samples + seen.samples_cut, tapped.link.samples);
    assert_eq!(
        (seen.samples, seen.samples_cut),
        (tapped.tap.samples, tapped.tap.samples_cut)
    );
    assert_eq!(seen.indices.len() as u64, seen.samples, "one device");
    assert!(
        seen.indices.windows(2).all(|w| w[0] < w[1]),
        "samples in order, none twice"
    );
    let kept_poses = track(&tapped).trajectory.len() as u64;
    assert_eq!(seen.poses + seen.poses_cut, kept_poses);
    // The last update is the end of the run, and its device state is the summary's.
    let last = seen.last.unwrap();
    assert!(last.last);
    assert_eq!(last.devices.len(), 1);
    let d = &last.devices[0];
    let s = &tapped.streams[0].devices[0];
    assert_eq!(
        (
            d.address,
            d.samples,
            d.packets_lost,
            d.samples_missing,
            d.gaps
        ),
        (
            s.address,
            s.samples,
            s.packets_lost,
            s.samples_missing,
            s.gaps
        )
    );
    assert_eq!(d.drift_ppm, s.drift_ppm);
    assert!(d.calibrated && d.tracking);
    assert!(d.rssi_dbm.is_some() && d.lqi.is_some() && d.temp_mcu_c.is_some());
    // A batch keeps a device's first samples and poses: the last ones are the run's unless the
    // end's batch was cut.
    let last_kept = track(&tapped).trajectory.last().copied();
    if last.poses_cut == 0 {
        assert_eq!(d.last_pose, last_kept);
    } else {
        assert!(d.last_pose.map(|p| p.t) < last_kept.map(|p| p.t));
    }
    let last_seen = d.last_sample.map(|x| x.index);
    if d.samples_cut == 0 {
        assert_eq!(last_seen, s.last_index);
    } else {
        assert!(last_seen < s.last_index);
    }

    // The stalled subscriber lost updates, only its own, and holds at most its queue.
    assert!(
        stalled.lost() > 0,
        "{} updates, {:?}",
        seen.updates,
        tapped.tap
    );
    assert!(stalled.queued() <= stalled.queue_len());
    let mut held = 0;
    while let Ok(u) = stalled.try_recv() {
        held += u.samples.len() as u64;
    }
    assert_eq!(stalled.try_recv(), Err(RecvError::Ended));
    assert_eq!(held + stalled.lost_samples(), tapped.tap.samples);
}

#[test]
fn a_device_beyond_the_per_update_bound_is_cut_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    // One sample per device per update, and updates far apart: nearly everything is cut.
    let tap = Tap::new(TapOptions {
        interval_s: 3600.0,
        max_samples_per_device: 1,
    });
    let sub = tap.subscribe_with_queue(16);
    let summary = run(
        DaemonConfig::new(vec!["sim:static,duration_s=3".parse().unwrap()])
            .recording(dir.path().join("r.mcap"))
            .with_tap(tap),
    );
    let updates: Vec<_> = sub.iter().collect();
    // The first input's update, then the end's.
    assert_eq!(updates.len() as u64, summary.tap.updates);
    assert!(updates.len() <= 2, "{}", updates.len());
    let got: u64 = updates.iter().map(|u| u.samples.len() as u64).sum();
    let cut: u64 = updates.iter().map(|u| u.samples_cut).sum();
    assert!(got <= 2);
    assert_eq!(got + cut, summary.link.samples);
    assert_eq!(cut, summary.tap.samples_cut);
    let last = updates.last().unwrap();
    assert_eq!(last.devices[0].samples_cut as u64, last.samples_cut);
    assert!(!last.devices[0].calibrated && !last.devices[0].tracking);
    // Uncalibrated: the tap's samples are the nominal ones the recording has.
    assert_eq!(summary.recording.unwrap().dropped, 0);
}

#[test]
fn a_subscriber_that_goes_away_mid_run_detaches_and_the_run_goes_on() {
    // A real-time simulation, so that the run is still going while the subscribers come and go.
    let mut config = DaemonConfig::new(vec![
        "sim:static,duration_s=3".parse::<SourceSpec>().unwrap(),
    ]);
    config.realtime = true;
    let daemon = Daemon::start(config).unwrap();
    // Subscribed while running.
    let staying = daemon.tap().subscribe_with_queue(1024);
    let leaving = daemon.subscribe();
    assert_eq!(daemon.tap().subscribers(), 2);
    let first = leaving.recv_timeout(Duration::from_secs(10)).unwrap();
    assert!(!first.last);
    drop(leaving);
    assert_eq!(daemon.tap().subscribers(), 1);
    let before = staying.recv_timeout(Duration::from_secs(10)).unwrap();
    let mut after = 0;
    let mut last = before.clone();
    for u in staying.iter() {
        assert!(u.seq > last.seq);
        last = u;
        after += 1;
    }
    assert!(after > 0, "updates went on after the other subscriber left");
    assert!(last.last);
    let summary = daemon.join().unwrap();
    assert!(summary.link.samples > 1000, "{:?}", summary.link);
    assert_eq!(staying.lost(), 0);
}

#[test]
fn stop_ends_a_run_of_a_live_source_and_a_late_subscriber_gets_nothing() {
    // A listener with no connection would run until stopped.
    let daemon = Daemon::start(DaemonConfig::new(vec![
        "tcp-listen:127.0.0.1:0".parse().unwrap(),
    ]))
    .unwrap();
    let sub = daemon.subscribe();
    daemon.stop();
    let tap = daemon.tap().clone();
    let summary = daemon.join().unwrap();
    assert!(summary.streams.is_empty());
    // The run's final update, even with nothing received.
    let last = sub.recv_timeout(Duration::from_secs(10)).unwrap();
    assert!(last.last && last.devices.is_empty());
    assert_eq!(sub.recv(), Err(RecvError::Ended));
    assert_eq!(tap.subscribe().try_recv(), Err(RecvError::Ended));
}

#[test]
fn receivers_sharing_a_device_address_stay_apart_in_the_tap() {
    let tap = Tap::new(TapOptions {
        interval_s: 0.0,
        ..TapOptions::default()
    });
    let sub = tap.subscribe_with_queue(1 << 16);
    let summary = run(DaemonConfig::new(vec![
        "sim:static,duration_s=3,seed=1".parse().unwrap(),
        "sim:static,duration_s=2,seed=2".parse().unwrap(),
    ])
    .with_tap(tap));
    let updates: Vec<_> = sub.iter().collect();
    let last = updates.last().unwrap();
    assert_eq!(last.devices.len(), 2);
    for st in &summary.streams {
        let dev = &st.devices[0];
        let i = last
            .devices
            .iter()
            .position(|d| d.receiver == st.receiver && d.address == dev.address)
            .unwrap();
        assert_eq!(last.devices[i].samples, dev.samples);
        assert_eq!(&*last.devices[i].stream_label, st.label.as_str());
        let got: u64 = updates
            .iter()
            .map(|u| {
                u.samples_of(i).count() as u64
                    + u.devices.get(i).map_or(0, |d| d.samples_cut as u64)
            })
            .sum();
        assert_eq!(got, dev.samples, "receiver {}", st.receiver);
    }
    assert_ne!(
        summary.streams[0].devices[0].samples,
        summary.streams[1].devices[0].samples
    );
}

/// The packet rate a subscriber sees is the device's, steady within a tenth, although a
/// real-time simulation hands its bytes over in 0.4 s reads and updates come every 0.04 s.
#[test]
fn the_packet_rate_is_the_devices_not_the_reads() {
    let tap = Tap::default();
    let sub = tap.subscribe_with_queue(1 << 12);
    let config = DaemonConfig {
        realtime: true,
        ..DaemonConfig::new(vec![
            "sim:static,duration_s=4,channel.loss=0".parse().unwrap(),
        ])
        .with_tap(tap)
    };
    let summary = run(config);
    let dev = &summary.streams[0].devices[0];
    let updates: Vec<_> = sub.iter().collect();
    let rates: Vec<f64> = updates
        .iter()
        .filter_map(|u| u.devices.first().and_then(|d| d.packets_per_s))
        .collect();
    assert!(rates.len() > 20, "{} updates with a rate", rates.len());
    // The device's packets over the simulated time (static at 640 samples/s).
    let last = updates
        .iter()
        .rev()
        .find_map(|u| u.devices.first())
        .unwrap();
    let truth = last.packets as f64 / (dev.samples as f64 / 640.0);
    for r in &rates {
        assert!(
            (r / truth - 1.0).abs() < 0.1,
            "rate {r:.1} against {truth:.1} packets/s"
        );
    }
}
