//! The MCAP recorder and its readers: round trip, crash durability, damaged files, `info` figures.

use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recording::mcap::{
    self, DoctorOptions, Recorder, RecorderOptions, SessionInfo, Severity, TempSensor, ros2,
};

const T0: u64 = 1_700_000_000_000_000_000;
/// 160 USB reads per second (one per IMU packet), as from the receiver at 640 Hz.
const RAW_PERIOD_NS: u64 = 6_250_000;

fn session() -> SessionInfo {
    SessionInfo {
        start: SystemTime::UNIX_EPOCH + Duration::from_nanos(T0),
        host: "testhost".into(),
        software: "microimu-test 0".into(),
        source: "sim:test".into(),
        extra: BTreeMap::new(),
    }
}

/// Pseudo-random USB reads of 1..=80 bytes (the content is opaque to the recorder).
fn raw_frames(n: usize, seed: u64) -> Vec<(u64, Vec<u8>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|k| {
            let len = rng.random_range(1..=80);
            let bytes = (0..len).map(|_| rng.random()).collect();
            (T0 + k as u64 * RAW_PERIOD_NS, bytes)
        })
        .collect()
}

fn header(t_ns: u64) -> ros2::Header {
    ros2::Header {
        stamp: ros2::Time::from_ns(t_ns),
        frame_id: "imu_7".into(),
    }
}

/// Writes `frames` plus, per raw frame, 4 IMU messages and every 16th frame mag + temperature.
fn write_all(rec: &mut Recorder<impl std::io::Write + std::io::Seek>, frames: &[(u64, Vec<u8>)]) {
    for (k, (t, bytes)) in frames.iter().enumerate() {
        rec.write_raw(*t, bytes).unwrap();
        for j in 0..4u64 {
            let ts = t + j * 1_562_500;
            let msg = ros2::Imu::without_orientation(
                header(ts),
                [0.01 * k as f64, 0.0, -0.01],
                [0.0, 0.1, 9.81],
            );
            rec.write_imu(7, *t, (k % 256) as u32, &msg).unwrap();
        }
        if k % 16 == 0 {
            let mag = ros2::MagneticField {
                header: header(*t),
                magnetic_field: [20e-6, 0.0, -40e-6].into(),
                magnetic_field_covariance: [0.0; 9],
            };
            rec.write_mag(7, *t, (k % 256) as u32, &mag).unwrap();
            let temp = ros2::Temperature {
                header: header(*t),
                temperature: 25.0,
                variance: 0.0,
            };
            rec.write_temperature(7, TempSensor::Mcu, *t, (k % 256) as u32, &temp)
                .unwrap();
        }
    }
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn record(path: &Path, frames: &[(u64, Vec<u8>)]) {
    let mut rec = Recorder::create(path, &session(), RecorderOptions::default()).unwrap();
    rec.write_device_info(7, BTreeMap::from([("firmware_version".into(), "3".into())]))
        .unwrap();
    rec.write_calibration("[gyro]\nbias = [0.0, 0.0, 0.0]\n", Some("cal.toml"))
        .unwrap();
    write_all(&mut rec, frames);
    rec.write_link_stats(
        frames.last().map_or(T0, |f| f.0),
        &BTreeMap::from([("packets_received", 5u64)]),
    )
    .unwrap();
    rec.finish().unwrap();
}

#[test]
fn every_raw_byte_comes_back_with_its_time_and_the_metadata() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(3000, 1);
    record(&path, &frames);
    let back = mcap::read_raw(&path).unwrap();
    assert_eq!(back.frames, frames);
    assert!(back.scan.issues.is_empty(), "{:?}", back.scan.issues);
    let s = &back.metadata["session"];
    assert_eq!(s["host"], "testhost");
    assert_eq!(s["start_time"], "2023-11-14T22:13:20.000000000Z");
    assert_eq!(s["start_unix_ns"], T0.to_string());
    assert_eq!(back.metadata["device/7"]["firmware_version"], "3");
    assert!(back.metadata["calibration"]["toml"].contains("bias"));
}

#[test]
fn ros_messages_decode_to_what_was_written() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(100, 2);
    record(&path, &frames);
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut imu = Vec::new();
    mcap::scan(&path, |rec, _| match rec {
        ::mcap::records::Record::Channel(c) => {
            topics.insert(c.id, c.topic.clone());
        }
        ::mcap::records::Record::Message { header, data }
            if topics[&header.channel_id] == "/imu/7/imu" =>
        {
            imu.push((header.sequence, ros2::decode::<ros2::Imu>(data).unwrap()));
        }
        _ => {}
    })
    .unwrap();
    assert_eq!(imu.len(), 400);
    let (seq, m) = &imu[4 * 37 + 2];
    assert_eq!(*seq, 37);
    assert_eq!(m.angular_velocity.x, 0.37);
    assert_eq!(m.linear_acceleration.z, 9.81);
    assert_eq!(m.orientation_covariance[0], -1.0);
    assert_eq!(m.header.stamp.to_ns(), frames[37].0 + 2 * 1_562_500);
}

#[test]
fn info_counts_rates_and_metadata() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(1601, 3); // exactly 10 s at 160 Hz
    record(&path, &frames);
    let info = mcap::info(&path).unwrap();
    let by_topic: BTreeMap<_, _> = info
        .channels
        .iter()
        .map(|c| (c.topic.as_str(), c))
        .collect();
    assert_eq!(by_topic["/usb/raw"].messages, 1601);
    assert!((by_topic["/usb/raw"].rate_hz().unwrap() - 160.0).abs() < 1e-9);
    assert_eq!(by_topic["/imu/7/imu"].messages, 4 * 1601);
    assert_eq!(by_topic["/imu/7/mag"].messages, 101);
    assert_eq!(by_topic["/imu/7/temperature"].messages, 101);
    assert_eq!(by_topic["/link/stats"].messages, 1);
    assert_eq!(info.messages, 1601 + 4 * 1601 + 2 * 101 + 1);
    assert_eq!(info.duration_s(), 10.0);
    assert_eq!(info.metadata, vec!["session", "device/7", "calibration"]);
    let imu = by_topic["/imu/7/imu"];
    assert_eq!(
        imu.schema,
        Some(("sensor_msgs/msg/Imu".to_string(), "ros2msg".to_string()))
    );
    let z = &info.scan.compression["zstd"];
    assert!(z.compressed < z.uncompressed, "{z:?}");
    assert!(info.scan.footer && info.scan.end_magic && !info.scan.truncated);
    let text = info.to_string();
    assert!(text.contains("messages:  8208"), "{text}");
    assert!(text.contains("duration:  10.000000000s"), "{text}");
}

#[test]
fn doctor_passes_a_good_file() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    record(&path, &raw_frames(500, 4));
    let rep = mcap::doctor(&path, &DoctorOptions::default()).unwrap();
    assert!(rep.issues.is_empty(), "{:?}", rep.issues);
    assert!(!rep.has_errors());
}

/// Simulates `kill -9`: writes for `seconds`, then the process vanishes without `finish`.
/// Returns the frames written and the bytes the OS had at that moment.
fn killed_recording(dir: &Path, seconds: u64, seed: u64) -> (PathBuf, Vec<(u64, Vec<u8>)>) {
    let path = dir.join("killed.mcap");
    let frames = raw_frames((seconds * 160) as usize, seed);
    let mut rec = Recorder::create(&path, &session(), RecorderOptions::default()).unwrap();
    write_all(&mut rec, &frames);
    // The process dies: no finish, no Drop, the BufWriter's unflushed bytes are gone too.
    std::mem::forget(rec);
    (path, frames)
}

#[test]
fn a_killed_writer_loses_at_most_the_last_second() {
    let dir = tmp();
    let (path, frames) = killed_recording(dir.path(), 12, 5);
    let out = dir.path().join("fixed.mcap");
    let rep = mcap::recover(&path, &out, &RecorderOptions::default()).unwrap();
    // The open chunk lived only in the writer's memory: the file ends at a record boundary
    // after the last flush, so recover drops nothing (and the loss is bounded below).
    assert!(!rep.lossy(), "{:?}", rep.scan.issues);
    assert!(!rep.scan.footer, "an unfinished recording has no footer");
    let back = mcap::read_raw(&out).unwrap();
    assert!(back.scan.issues.is_empty(), "{:?}", back.scan.issues);
    let last = frames.last().unwrap().0;
    let kept = back.frames.len();
    assert!(kept > 0);
    // Everything up to the last flush is kept, byte for byte and in order.
    assert_eq!(back.frames[..], frames[..kept]);
    let lost_span_s = (last - back.frames[kept - 1].0) as f64 * 1e-9;
    assert!(lost_span_s <= 1.0 + 1e-9, "lost {lost_span_s} s");
    // The recovered file is complete: indexed and passes doctor.
    let rep2 = mcap::doctor(&out, &DoctorOptions::default()).unwrap();
    assert!(!rep2.has_errors(), "{:?}", rep2.issues);
    assert_eq!(back.metadata["session"]["source"], "sim:test");
}

#[test]
fn a_writer_killed_right_after_a_flush_is_recovered_whole() {
    let dir = tmp();
    let path = dir.path().join("k.mcap");
    let frames = raw_frames(1000, 13);
    let mut rec = Recorder::create(&path, &session(), RecorderOptions::default()).unwrap();
    write_all(&mut rec, &frames);
    rec.flush().unwrap();
    std::mem::forget(rec);
    let out = dir.path().join("fixed.mcap");
    let rep = mcap::recover(&path, &out, &RecorderOptions::default()).unwrap();
    assert!(!rep.lossy(), "{:?}", rep.scan.issues);
    assert!(rep.scan.truncated && !rep.scan.footer);
    assert_eq!(mcap::read_raw(&out).unwrap().frames, frames);
}

#[test]
fn recover_of_a_complete_file_is_lossless() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(800, 6);
    record(&path, &frames);
    let out = dir.path().join("fixed.mcap");
    let rep = mcap::recover(&path, &out, &RecorderOptions::default()).unwrap();
    assert!(!rep.lossy() && !rep.nothing());
    assert_eq!(rep.messages, mcap::info(&path).unwrap().messages);
    assert_eq!(rep.metadata, 3);
    assert_eq!(mcap::read_raw(&out).unwrap().frames, frames);
}

#[test]
fn truncation_at_any_offset_keeps_every_complete_chunk_and_never_panics() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(2000, 7);
    // Small chunks so many chunk boundaries are crossed.
    let opts = RecorderOptions {
        chunk_size: 8 * 1024,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&path, &session(), opts).unwrap();
    write_all(&mut rec, &frames);
    rec.finish().unwrap();
    let full = std::fs::read(&path).unwrap();
    // Footer: opcode, length, summary_start, summary_offset_start, crc; then the magic.
    let footer_at = full.len() - 8 - 29;
    let summary_start =
        u64::from_le_bytes(full[footer_at + 9..footer_at + 17].try_into().unwrap()) as usize;
    // Where each chunk record ends, and how many raw frames the chunks up to it hold (from the
    // complete file's chunk index, read by the `mcap` crate).
    let summary = ::mcap::Summary::read(&full).unwrap().unwrap();
    let mut complete: Vec<(usize, usize)> = Vec::new();
    let mut total = 0;
    for index in &summary.chunk_indexes {
        total += summary
            .stream_chunk(&full, index)
            .unwrap()
            .filter(|m| m.as_ref().unwrap().channel.topic == recording::mcap::TOPIC_RAW)
            .count();
        complete.push((
            (index.chunk_start_offset + index.chunk_length) as usize,
            total,
        ));
    }
    assert_eq!(total, frames.len());
    assert!(complete.len() > 10, "{} chunks", complete.len());
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut prev_kept = 0;
    let mut cuts: Vec<usize> = (0..40).map(|_| rng.random_range(0..full.len())).collect();
    cuts.sort_unstable();
    for cut in cuts {
        let p = dir.path().join("cut.mcap");
        std::fs::write(&p, &full[..cut]).unwrap();
        match mcap::read_raw(&p) {
            Ok(back) => {
                let n = back.frames.len();
                assert_eq!(back.frames[..], frames[..n], "cut at {cut}");
                assert!(n >= prev_kept, "a longer prefix kept less: cut {cut}");
                // Every chunk that reached the disk whole is read, whatever follows it.
                let whole = complete
                    .iter()
                    .take_while(|(end, _)| *end <= cut)
                    .last()
                    .map_or(0, |c| c.1);
                assert!(
                    n >= whole,
                    "cut at {cut}: {n} frames kept, {whole} in complete chunks"
                );
                prev_kept = n;
                if cut < full.len() {
                    assert!(back.scan.truncated, "cut at {cut} not noticed");
                }
                // recover writes a valid file from it.
                let out = dir.path().join("cut-fixed.mcap");
                let rep = mcap::recover(&p, &out, &RecorderOptions::default()).unwrap();
                let again = mcap::read_raw(&out).unwrap();
                assert_eq!(again.frames.len(), n);
                assert!(again.scan.issues.is_empty(), "{:?}", again.scan.issues);
                if cut >= summary_start {
                    // Only the summary is cut: every message is there and nothing was lost.
                    assert_eq!(n, frames.len(), "cut at {cut}");
                    assert!(
                        !rep.lossy(),
                        "cut at {cut} in the summary: {:?}",
                        rep.scan.issues
                    );
                }
            }
            Err(e) => {
                assert!(cut < 8, "cut at {cut}: {e}");
                assert!(e.to_string().contains("not an MCAP file"), "{e}");
            }
        }
    }
}

#[test]
fn a_corrupted_chunk_is_reported_and_the_rest_is_recovered() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(3000, 9);
    let opts = RecorderOptions {
        chunk_size: 16 * 1024,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&path, &session(), opts).unwrap();
    write_all(&mut rec, &frames);
    rec.finish().unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    // Flip bytes inside the compressed data of the middle chunk.
    let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunks = &summary.chunk_indexes;
    assert!(chunks.len() > 4, "{} chunks", chunks.len());
    let c = &chunks[chunks.len() / 2];
    let mid = (c.chunk_start_offset + c.chunk_length - c.compressed_size / 2) as usize;
    for b in &mut bytes[mid..mid + 16] {
        *b ^= 0xA5;
    }
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let rep = mcap::doctor(&bad, &DoctorOptions::default()).unwrap();
    assert!(rep.has_errors());
    assert!(
        rep.issues
            .iter()
            .any(|i| i.severity == Severity::Error && i.offset.is_some_and(|o| o <= mid as u64)),
        "{:?}",
        rep.issues
    );
    let out = dir.path().join("fixed.mcap");
    let rr = mcap::recover(&bad, &out, &RecorderOptions::default()).unwrap();
    assert!(rr.lossy());
    assert!(rr.chunks_lost >= 1);
    let back = mcap::read_raw(&out).unwrap();
    // One 16 KiB chunk holds well under a second of these messages; most data survives, and
    // what survives is exact.
    assert!(
        back.frames.len() > frames.len() * 8 / 10,
        "{}",
        back.frames.len()
    );
    let mut it = frames.iter();
    for f in &back.frames {
        assert!(
            it.any(|g| g == f),
            "recovered a frame that was never written"
        );
    }
}

#[test]
fn garbage_between_chunks_is_skipped_by_resynchronising() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(1000, 10);
    let opts = RecorderOptions {
        chunk_size: 8 * 1024,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&path, &session(), opts).unwrap();
    write_all(&mut rec, &frames);
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // Zero 2 KiB in the middle: longer than a chunk with its message index (≈ 1.2 KiB here),
    // so at least one chunk loses its opcode (0 is invalid). A shorter span can fall inside a
    // message index alone, which the scanner rightly does not need.
    let mut damaged = bytes.clone();
    let mid = bytes.len() / 2;
    damaged[mid - 1024..mid + 1024].fill(0);
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, &damaged).unwrap();
    let back = mcap::read_raw(&bad).unwrap();
    assert!(
        back.scan.data_lost && back.scan.has_errors(),
        "{:?}",
        back.scan
    );
    assert!(
        back.frames.len() > frames.len() / 2 + 100,
        "{}",
        back.frames.len()
    );
    let n_tail = back.frames.iter().filter(|f| f.0 > frames[900].0).count();
    assert_eq!(n_tail, 99, "frames after the damage were not recovered");
}

#[test]
fn not_mcap_and_empty_files_are_clear_errors() {
    let dir = tmp();
    let p = dir.path().join("x.mcap");
    std::fs::write(&p, b"t,ax\n0,1\n").unwrap();
    let e = mcap::info(&p).unwrap_err().to_string();
    assert!(
        e.contains("not an MCAP file") && e.contains("x.mcap"),
        "{e}"
    );
    std::fs::write(&p, b"").unwrap();
    let e = mcap::doctor(&p, &DoctorOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty"), "{e}");
    let e = mcap::read_raw(&dir.path().join("missing.mcap"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.mcap"), "{e}");
}

#[test]
fn random_bytes_after_the_magic_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let dir = tmp();
    let p = dir.path().join("r.mcap");
    for _ in 0..200 {
        let n = rng.random_range(0..2000);
        let mut b = ::mcap::MAGIC.to_vec();
        b.extend((0..n).map(|_| rng.random::<u8>()));
        std::fs::write(&p, &b).unwrap();
        let rep = mcap::doctor(&p, &DoctorOptions::default()).unwrap();
        assert!(rep.has_errors());
    }
}

#[test]
fn the_flush_timer_bounds_the_open_chunk_to_a_second_of_log_time() {
    // An in-memory sink shows what is on "disk" right after each write.
    let frames = raw_frames(160 * 5, 12);
    let mut sink = std::io::Cursor::new(Vec::new());
    {
        let mut rec = Recorder::new(
            BufWriter::new(&mut sink),
            Path::new("mem"),
            &session(),
            RecorderOptions::default(),
        )
        .unwrap();
        for (t, b) in &frames {
            rec.write_raw(*t, b).unwrap();
        }
        assert!(rec.stats().flushes >= 4, "{:?}", rec.stats());
        // maybe_flush on an idle source closes the chunk too.
        assert!(
            rec.maybe_flush(frames.last().unwrap().0 + 2_000_000_000)
                .unwrap()
        );
        std::mem::forget(rec);
    }
    let p = tmp();
    let path = p.path().join("m.mcap");
    let mut f = std::fs::File::create(&path).unwrap();
    f.write_all(sink.get_ref()).unwrap();
    let back = mcap::read_raw(&path).unwrap();
    assert_eq!(back.frames, frames, "the idle flush wrote everything");
}

#[test]
fn a_damaged_length_field_loses_only_its_chunk() {
    let dir = tmp();
    let path = dir.path().join("rec.mcap");
    let frames = raw_frames(1000, 14);
    let opts = RecorderOptions {
        chunk_size: 8 * 1024,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(&path, &session(), opts).unwrap();
    write_all(&mut rec, &frames);
    rec.finish().unwrap();
    let mut chunks = Vec::new();
    mcap::scan(&path, |_, place| {
        if let Some(c) = place.chunk
            && chunks.last() != Some(&c)
        {
            chunks.push(c);
        }
    })
    .unwrap();
    assert!(chunks.len() > 10, "{}", chunks.len());
    let victim = chunks[chunks.len() / 2] as usize;
    let mut bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes[victim], 0x06, "not a chunk record");
    bytes[victim + 1..victim + 9].fill(0xFF);
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let back = mcap::read_raw(&bad).unwrap();
    assert!(back.scan.data_lost);
    assert!(back.scan.footer, "the scan must reach the end of the file");
    // One 8 KiB chunk holds a few dozen raw frames; everything else survives.
    assert!(
        back.frames.len() >= frames.len() - 100,
        "{}",
        back.frames.len()
    );
    assert_eq!(back.frames.last(), frames.last());
}
