//! MCAP recordings (docs/mcap.md): the durable recorder the daemon writes, a reader that tolerates
//! files cut short by a crash, and the `info` / `doctor` / `recover` inspections.
//!
//! Owns: channel layout and encodings (raw USB bytes, ROS 2 CDR messages, JSON link statistics),
//! metadata records, chunking and flush policy, tolerant linear reading. Must not know: the wire
//! protocol's meaning (the raw channel is opaque bytes; decoding is `pipeline`'s job), sensors,
//! calibration maths.
//!
//! Files are written by our own chunk writer (`sink`: chunked, zstd, indexed; the `mcap` crate's
//! writer cost about 1 µs per message, see BENCHMARKS.md) in the `mcap` crate's record layouts,
//! `recover` rewrites with the `mcap` crate's writer, and everything is read back with its
//! sans-IO linear reader, one chunk at a time behind our own record scanner so that a truncated tail, a corrupt
//! chunk or garbage between chunks loses only the data it covers.

mod inspect;
mod read;
pub mod ros2;
mod scan;
mod sink;
mod writer;

use std::path::PathBuf;

pub use inspect::{
    ChannelInfo, DoctorOptions, DoctorReport, Info, RecoverReport, doctor, info, recover,
};
pub use read::{RawRecording, for_each_raw, for_each_raw_by_receiver, read_raw};
pub use scan::{
    CompressionStats, Issue, MAX_ISSUES, Place, ScanStats, Section, Severity, scan, scan_reader,
};
pub use writer::{Recorder, RecorderOptions, RecorderStats, SessionInfo, TempSensor};

/// Topic of the receiver's USB bytes, exactly as read (COBS frames, 0x00-terminated).
pub const TOPIC_RAW: &str = "/usb/raw";
/// Message encoding of [`TOPIC_RAW`] (schema-less).
pub const RAW_ENCODING: &str = "application/octet-stream";
/// Topic of the link statistics (JSON).
pub const TOPIC_LINK_STATS: &str = "/link/stats";
/// Name of the session metadata record.
pub const META_SESSION: &str = "session";
/// Name of the calibration metadata record (key `toml` holds the file text).
pub const META_CALIBRATION: &str = "calibration";
/// Prefix of the per-receiver metadata records (`receiver/<k>`: key `source`, where its bytes
/// came from, e.g. `serial:/dev/ttyACM0`).
pub const META_RECEIVER_PREFIX: &str = "receiver/";
/// Prefix of the per-device metadata records (`device/<addr>`, `device/rx<k>/<addr>`).
pub const META_DEVICE_PREFIX: &str = "device/";

/// The per-device topic `/imu/<addr>/<leaf>` of the first receiver, `/rx<k>/imu/<addr>/<leaf>`
/// of receiver `k` ≥ 1 (device addresses are only unique per receiver).
pub fn device_topic(device: DeviceId, leaf: &str) -> String {
    format!(
        "{}/imu/{}/{leaf}",
        receiver_prefix(device.receiver),
        device.address
    )
}

/// The raw USB topic of receiver `k`: [`TOPIC_RAW`] for the first, `/rx<k>/usb/raw` after it.
pub fn raw_topic(receiver: u32) -> String {
    format!("{}{TOPIC_RAW}", receiver_prefix(receiver))
}

/// The receiver number of a raw topic written by [`raw_topic`], or `None` for other topics.
pub fn raw_topic_receiver(topic: &str) -> Option<u32> {
    if topic == TOPIC_RAW {
        return Some(0);
    }
    let k = topic.strip_prefix("/rx")?.strip_suffix(TOPIC_RAW)?;
    k.parse().ok().filter(|&k| k > 0)
}

fn receiver_prefix(receiver: u32) -> String {
    if receiver == 0 {
        String::new()
    } else {
        format!("/rx{receiver}")
    }
}

/// A device as the recording knows it: the receiver that heard it (numbered from 0 in the order
/// receivers first delivered bytes) and its radio address.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct DeviceId {
    /// Receiver number (0 = the first or only receiver).
    pub receiver: u32,
    /// Radio address of the device.
    pub address: u8,
}

impl From<u8> for DeviceId {
    /// A device of the first (or only) receiver.
    fn from(address: u8) -> Self {
        DeviceId {
            receiver: 0,
            address,
        }
    }
}

impl std::fmt::Display for DeviceId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.receiver == 0 {
            write!(f, "{}", self.address)
        } else {
            write!(f, "rx{}/{}", self.receiver, self.address)
        }
    }
}

/// Largest record (or decompressed chunk) the reader accepts, bytes. Bounds memory on hostile
/// input; our writer's chunks are [`RecorderOptions::default`]'s 8 MiB
/// (at most 64 MiB with `basestation run --chunk-kib`).
pub const RECORD_LIMIT: u64 = 128 << 20;

/// `e` and its causes, joined by ": ".
fn cause_chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        out.push_str(": ");
        out.push_str(&c.to_string());
        cur = c.source();
    }
    out
}

/// What went wrong with an MCAP recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Opening, reading or writing the file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The `mcap` writer reported an error (write failures included).
    ///
    /// The message carries the writer's whole cause chain (down to the OS error); it is not
    /// exposed as `source` as well, or `{:#}` would print the chain twice.
    #[error("{}: MCAP write failed: {}", path.display(), cause_chain(error))]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        error: mcap::McapError,
    },
    /// The file is not MCAP at all (no magic), so nothing can be read from it.
    #[error("{}: not an MCAP file: {what}", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        what: String,
    },
    /// A message could not be CDR-encoded.
    #[error("CDR encoding of {what} failed: {source}")]
    Cdr {
        /// Which message.
        what: &'static str,
        /// The encoder's error.
        source: cdr::Error,
    },
    /// A JSON message could not be serialised.
    #[error("JSON encoding of {what} failed: {source}")]
    Json {
        /// Which message.
        what: &'static str,
        /// The encoder's error.
        source: serde_json::Error,
    },
    /// The recorder was already finished (or failed earlier and refuses further writes).
    #[error("{}: recorder is finished; nothing more can be written", path.display())]
    Finished {
        /// The file.
        path: PathBuf,
    },
}

/// Result of this module.
pub type Result<T, E = Error> = std::result::Result<T, E>;
