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
    write_with(
        path,
        devices,
        packets,
        RecorderOptions::default().index_limit_bytes,
    )
    .0
}

/// [`write`] with the summary's chunk index limited to `index_limit` bytes; also returns the
/// recorder's count of chunks written without message indexes.
fn write_with(path: &std::path::Path, devices: u8, packets: u64, index_limit: u64) -> (u64, u64) {
    let opts = RecorderOptions {
        chunk_size: 8 * 1024,
        index_limit_bytes: index_limit,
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
    let (_, stats) = rec.finish().unwrap();
    (n, stats.unindexed_chunks)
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

/// Past the chunk index limit, chunks are written without message indexes: the file stays valid
/// and complete (every message read linearly and by the chunk indexes, doctor clean), the chunks
/// before the limit keep exact indexes, and the count of the others is reported.
#[test]
fn past_the_index_limit_chunks_go_without_message_indexes_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("limited.mcap");
    let (written, unindexed) = write_with(&path, 24, 200, 4096);
    let bytes = std::fs::read(&path).unwrap();
    let linear: Vec<_> = ::mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.id, m.sequence, m.log_time, m.data.into_owned())
        })
        .collect();
    assert_eq!(linear.len() as u64, written);

    let summary = ::mcap::Summary::read(&bytes).unwrap().unwrap();
    let (with, without): (Vec<_>, Vec<_>) = summary
        .chunk_indexes
        .iter()
        .partition(|ci| !ci.message_index_offsets.is_empty());
    assert!(
        !with.is_empty() && !without.is_empty(),
        "{} / {}",
        with.len(),
        without.len()
    );
    assert_eq!(without.len() as u64, unindexed);
    // The indexed chunks come first, and each unindexed one says it has no message index.
    let first_without = summary
        .chunk_indexes
        .iter()
        .position(|ci| ci.message_index_offsets.is_empty())
        .unwrap();
    assert_eq!(first_without, with.len());
    for ci in &without {
        assert_eq!(ci.message_index_length, 0);
    }
    // Every chunk, indexed or not, decompresses to its messages; together they are the file.
    let mut by_chunk = Vec::new();
    let mut by_index = 0;
    for ci in &summary.chunk_indexes {
        for m in summary.stream_chunk(&bytes, ci).unwrap() {
            let m = m.unwrap();
            by_chunk.push((m.channel.id, m.sequence, m.log_time, m.data.into_owned()));
        }
        // The `mcap` crate refuses (BadIndex) to list the message indexes of a chunk without
        // any, as its source notes; its readers scan such chunks.
        if !ci.message_index_offsets.is_empty() {
            for (_, entries) in summary.read_message_indexes(&bytes, ci).unwrap() {
                by_index += entries.len();
            }
        }
    }
    let mut a = linear.clone();
    a.sort();
    by_chunk.sort();
    assert_eq!(by_chunk, a);
    assert!(by_index > 0 && by_index < linear.len(), "{by_index}");

    let rep = recording::mcap::doctor(&path, &recording::mcap::DoctorOptions::default()).unwrap();
    assert!(!rep.has_errors(), "{:?}", rep.issues);
    assert_eq!(rep.messages, written);
}
