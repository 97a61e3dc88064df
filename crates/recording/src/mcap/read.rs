//! Reading the raw USB channel (and the metadata) back, for `export` and replay.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::Record;

use super::scan::{ScanStats, scan};
use super::{Result, raw_topic_receiver};

/// The raw USB bytes of a recording and its metadata records.
#[derive(Debug, Clone, Default)]
pub struct RawRecording {
    /// `(log time ns, bytes)` of every raw message of the first receiver (`/usb/raw`), in file
    /// order.
    pub frames: Vec<(u64, Vec<u8>)>,
    /// Metadata records by name (`session`, `device/<addr>`, `calibration`, …); a repeated name
    /// keeps the last.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// What the scan found (issues of a damaged file included).
    pub scan: ScanStats,
}

/// Calls `on_raw(log_ns, bytes)` for every raw message of the first receiver (`/usb/raw`) as it
/// is read (bounded memory), and `on_meta(name, map)` for every metadata record. Reads as much
/// of a damaged or truncated file as possible; the returned [`ScanStats`] says what was lost.
pub fn for_each_raw<F, M>(path: &Path, mut on_raw: F, on_meta: M) -> Result<ScanStats>
where
    F: FnMut(u64, &[u8]),
    M: FnMut(&str, &BTreeMap<String, String>),
{
    for_each_raw_by_receiver(
        path,
        |rx, t, b| {
            if rx == 0 {
                on_raw(t, b);
            }
        },
        on_meta,
    )
}

/// Like [`for_each_raw`] for every receiver: `on_raw(receiver, log_ns, bytes)`, in file order.
pub fn for_each_raw_by_receiver<F, M>(
    path: &Path,
    mut on_raw: F,
    mut on_meta: M,
) -> Result<ScanStats>
where
    F: FnMut(u32, u64, &[u8]),
    M: FnMut(&str, &BTreeMap<String, String>),
{
    let mut raw_ids: BTreeMap<u16, Option<u32>> = BTreeMap::new();
    scan(path, |rec, _place| match rec {
        Record::Channel(c) => {
            raw_ids.insert(c.id, raw_topic_receiver(&c.topic));
        }
        Record::Message { header, data } => {
            if let Some(Some(rx)) = raw_ids.get(&header.channel_id) {
                on_raw(*rx, header.log_time, data);
            }
        }
        Record::Metadata(m) => on_meta(&m.name, &m.metadata),
        _ => {}
    })
}

/// Reads the whole `/usb/raw` channel and the metadata into memory.
pub fn read_raw(path: &Path) -> Result<RawRecording> {
    let mut frames = Vec::new();
    let mut metadata = BTreeMap::new();
    let scan = for_each_raw(
        path,
        |t, b| frames.push((t, b.to_vec())),
        |name, m| {
            metadata.insert(name.to_string(), m.clone());
        },
    )?;
    Ok(RawRecording {
        frames,
        metadata,
        scan,
    })
}
