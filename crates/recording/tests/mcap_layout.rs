//! The recorder's own chunk writer, checked against the `mcap` crate's reader: every index,
//! offset, count and CRC in the file must say what the file holds.

use std::collections::BTreeMap;
use std::time::{Duration, SystemTime};

use recording::mcap::{DeviceId, Recorder, RecorderOptions, SessionInfo, TempSensor, ros2};

const T0: u64 = 1_700_000_000_000_000_000;

fn session() -> SessionInfo {
    SessionInfo {
        start: SystemTime::UNIX_EPOCH + Duration::from_nanos(T0),
        host: "testhost".into(),
        software: "microimu-test 0".into(),
        source: "sim:layout".into(),
        extra: BTreeMap::new(),
    }
}

/// `devices` devices on two receivers, interleaved as the daemon writes them, in small chunks
/// so that the file has many chunks and many message indexes per chunk.
fn write(path: &std::path::Path, devices: u8, packets: u64) -> u64 {
    let opts = RecorderOptions {
        chunk_size: 8 * 1024,
        ..RecorderOptions::default()
    };
    let mut rec = Recorder::create(path, &session(), opts).unwrap();
    rec.write_calibration("[accel]\n", Some("test")).unwrap();
    let mut n = 0;
    for k in 0..packets {
        let t = T0 + k * 6_250_000;
        for receiver in 0..2 {
            rec.write_raw_from(receiver, t, &[k as u8; 17]).unwrap();
            n += 1;
        }
        for a in 0..devices {
            let dev = DeviceId {
                receiver: u32::from(a % 2),
                address: a,
            };
            for j in 0..4u64 {
                let g = [0.001 * j as f64, -0.002, f64::from(a)];
                let values = ros2::ImuValues {
                    stamp: ros2::Time::from_ns(t + j * 1_562_500),
                    frame_id: "imu",
                    gyro_radps: g,
                    accel_mps2: [0.0, 0.1, 9.81],
                };
                rec.write_imu_values(dev, t + j, k as u32, &values).unwrap();
                n += 1;
            }
            if k % 16 == u64::from(a) % 16 {
                let h = ros2::Header {
                    stamp: ros2::Time::from_ns(t),
                    frame_id: "imu".into(),
                };
                let msg = ros2::Temperature {
                    header: h,
                    temperature: 25.0,
                    variance: 0.0,
                };
                rec.write_temperature(dev, TempSensor::Mcu, t, k as u32, &msg)
                    .unwrap();
                n += 1;
            }
        }
        if k == packets / 2 {
            rec.write_device_info(3u8, BTreeMap::from([("fw".into(), "1".into())]))
                .unwrap();
        }
    }
    rec.finish().unwrap();
    n
}

#[test]
fn indexes_counts_and_crcs_match_the_messages() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("layout.mcap");
    let written = write(&path, 24, 200);
    let bytes = std::fs::read(&path).unwrap();

    // Linear read: every message, chunk CRCs checked by the reader.
    let mut linear = Vec::new();
    for m in ::mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        linear.push((m.channel.id, m.sequence, m.log_time, m.data.into_owned()));
    }
    assert_eq!(linear.len() as u64, written);

    let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, written);
    assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
    assert!(
        summary.chunk_indexes.len() > 20,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    assert_eq!(stats.channel_count as usize, summary.channels.len());
    assert_eq!(stats.metadata_count, 3, "session, calibration, device");
    let mut per_channel: BTreeMap<u16, u64> = BTreeMap::new();
    for m in &linear {
        *per_channel.entry(m.0).or_default() += 1;
    }
    assert_eq!(stats.channel_message_counts, per_channel);
    assert_eq!(
        stats.message_start_time,
        linear.iter().map(|m| m.2).min().unwrap()
    );
    assert_eq!(
        stats.message_end_time,
        linear.iter().map(|m| m.2).max().unwrap()
    );

    // Indexed read: every message index entry leads to a message of its channel and time, and
    // together they are exactly the linear read.
    let mut indexed = Vec::new();
    for ci in &summary.chunk_indexes {
        let idx = summary.read_message_indexes(&bytes, ci).unwrap();
        assert_eq!(idx.len(), ci.message_index_offsets.len());
        for (channel, entries) in idx {
            for e in entries {
                let m = summary.seek_message(&bytes, ci, &e).unwrap();
                assert_eq!(m.channel.id, channel.id);
                assert_eq!(m.log_time, e.log_time);
                assert!(ci.message_start_time <= m.log_time && m.log_time <= ci.message_end_time);
                indexed.push((m.channel.id, m.sequence, m.log_time, m.data.into_owned()));
            }
        }
    }
    let mut a = linear.clone();
    a.sort();
    indexed.sort();
    assert_eq!(indexed, a);

    // Metadata indexes point at the metadata records.
    let names: Vec<_> = summary
        .metadata_indexes
        .iter()
        .map(|mi| ::mcap::read::metadata(&bytes, mi).unwrap().name)
        .collect();
    assert_eq!(names, ["session", "calibration", "device/3"]);

    // Data-section CRC (DataEnd) and summary CRC (footer), recomputed here.
    let footer = ::mcap::read::footer(&bytes).unwrap();
    let data_end = footer.summary_start as usize - 13;
    assert_eq!(bytes[data_end], 0x0F, "DataEnd record before the summary");
    let stored = u32::from_le_bytes(bytes[data_end + 9..data_end + 13].try_into().unwrap());
    assert_eq!(stored, crc32fast::hash(&bytes[..data_end]));
    let footer_at = bytes.len() - 8 - 29;
    assert_eq!(bytes[footer_at], 0x02);
    let covered = &bytes[footer.summary_start as usize..footer_at + 1 + 8 + 16];
    assert_eq!(footer.summary_crc, crc32fast::hash(covered));

    // The summary offsets name groups of their opcode.
    let offsets = &summary_offsets(&bytes, &footer);
    for &(op, start, len) in offsets {
        assert_eq!(bytes[start as usize], op);
        assert!(start + len <= footer.summary_offset_start);
    }
    let ops: Vec<u8> = offsets.iter().map(|o| o.0).collect();
    assert_eq!(ops, [0x03, 0x04, 0x0B, 0x08, 0x0D]);
}

fn summary_offsets(bytes: &[u8], footer: &::mcap::records::Footer) -> Vec<(u8, u64, u64)> {
    let mut at = footer.summary_offset_start as usize;
    let end = bytes.len() - 8 - 29;
    let mut out = Vec::new();
    while at < end {
        assert_eq!(bytes[at], 0x0E);
        let body = &bytes[at + 9..at + 9 + 17];
        let start = u64::from_le_bytes(body[1..9].try_into().unwrap());
        let len = u64::from_le_bytes(body[9..17].try_into().unwrap());
        out.push((body[0], start, len));
        at += 9 + 17;
    }
    out
}

#[test]
fn a_recording_without_messages_is_still_valid() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.mcap");
    Recorder::create(&path, &session(), RecorderOptions::default())
        .unwrap()
        .finish()
        .unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(::mcap::MessageStream::new(&bytes).unwrap().count(), 0);
    let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, 0);
    assert!(summary.chunk_indexes.is_empty());
}
