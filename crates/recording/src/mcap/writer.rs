//! The durable MCAP recorder: small zstd chunks, closed at least once per second of log time, so
//! a writer killed with `kill -9` loses at most about the last second.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use mcap::records::Metadata;
use serde::Serialize;

use super::ros2::{self, MsgType};
use super::sink::McapSink;
use super::{
    DeviceId, Error, META_CALIBRATION, META_DEVICE_PREFIX, META_RECEIVER_PREFIX, META_SESSION,
    RAW_ENCODING, Result, TOPIC_LINK_STATS, device_topic, raw_topic,
};

/// Settings of a [`Recorder`].
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Target uncompressed chunk size, bytes. A chunk is closed when it reaches this size (and
    /// at every flush). Default 8 MiB: a thousand devices fill it in about 35 ms, so each of
    /// their channels has about ten messages per chunk. Every chunk carries a message index
    /// record per channel in it and an entry per channel in the summary's chunk index, and at
    /// 1 MiB (three messages per channel) those indexes were larger than the compressed data.
    /// Against 1 MiB: the recording thread −12 % instructions per sample, the file −19 %
    /// (BENCHMARKS.md, history). One device fills 8 MiB in about 35 s, so its chunks are closed
    /// by the flush instead, as before.
    pub chunk_size: u64,
    /// Largest size of the summary's chunk index, bytes, which is kept in memory until the
    /// file is finished. Past it, later chunks are written without message indexes, which MCAP
    /// allows (readers then scan those chunks to find a topic's messages), so that a long
    /// recording of many devices cannot grow the process without bound. Default 256 MiB: about
    /// five minutes of a thousand devices with 8 MiB chunks (their chunk index grows by ≈ 0.9 MB
    /// per second: about 3,000 channels in each of 29 chunks a second), weeks of one device.
    pub index_limit_bytes: u64,
    /// Longest log-time span between flushes, ns: a chunk is closed and the file flushed when a
    /// message arrives this long after the last flush, or when [`Recorder::maybe_flush`] sees it.
    pub flush_interval_ns: u64,
    /// zstd level, −7 … 19 (negative levels are zstd's fast modes; any zstd reader reads them).
    /// Default −3: the daemon records a thousand devices on one core, and against level 1 a
    /// replay of 1000 devices with tracking and recording took 12 % less CPU (medians of 11
    /// alternations) for a file 3 % larger (BENCHMARKS.md); level 1 had already taken it from
    /// 4.4 to 3.3 µs per sample against level 3 at 200 devices.
    pub compression_level: i32,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            chunk_size: 8 << 20,
            index_limit_bytes: 256 << 20,
            flush_interval_ns: 1_000_000_000,
            compression_level: -3,
        }
    }
}

/// What the `session` metadata record says about a recording.
#[derive(Debug, Clone)]
pub struct SessionInfo {
    /// Wall-clock time the session started (written as ISO 8601 UTC and as Unix ns).
    pub start: SystemTime,
    /// Host name of the machine recording.
    pub host: String,
    /// Software and version, e.g. `microimu-basestation 0.1.0`.
    pub software: String,
    /// Where the bytes come from, e.g. `serial:/dev/ttyACM0` or `sim:walk`.
    pub source: String,
    /// Anything else worth keeping (command line, …).
    pub extra: BTreeMap<String, String>,
}

impl SessionInfo {
    /// A session starting now on this host, recording from `source`.
    pub fn now(software: impl Into<String>, source: impl Into<String>) -> Self {
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .or_else(|| std::env::var("HOSTNAME").ok())
            .map(|h| h.trim().to_string())
            .filter(|h| !h.is_empty())
            .unwrap_or_else(|| "unknown".into());
        Self {
            start: SystemTime::now(),
            host,
            software: software.into(),
            source: source.into(),
            extra: BTreeMap::new(),
        }
    }

    fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = self.extra.clone();
        let unix_ns = self
            .start
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        m.insert(
            "start_time".into(),
            humantime::format_rfc3339_nanos(self.start).to_string(),
        );
        m.insert("start_unix_ns".into(), unix_ns.to_string());
        m.insert("host".into(), self.host.clone());
        m.insert("software".into(), self.software.clone());
        m.insert("source".into(), self.source.clone());
        m.insert(
            "recording_format".into(),
            "microimu MCAP v1 (docs/mcap.md)".into(),
        );
        m
    }
}

/// Which temperature a [`Recorder::write_temperature`] message carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum TempSensor {
    /// The CC430 diode (`/imu/<addr>/temperature`), the one the paper compensates with.
    Mcu,
    /// The ITG3200 die (`/imu/<addr>/temperature_gyro`).
    Gyro,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Imu,
    Mag,
    Temp(TempSensor),
    Pose,
}

/// Marks a device channel not added yet (the sink numbers channels from 0 and never hands out
/// this one).
const NO_CHANNEL: u16 = u16::MAX;

impl Kind {
    const COUNT: usize = 5;

    fn index(self) -> usize {
        match self {
            Kind::Imu => 0,
            Kind::Mag => 1,
            Kind::Temp(TempSensor::Mcu) => 2,
            Kind::Temp(TempSensor::Gyro) => 3,
            Kind::Pose => 4,
        }
    }

    fn leaf(self) -> &'static str {
        match self {
            Kind::Imu => "imu",
            Kind::Mag => "mag",
            Kind::Temp(TempSensor::Mcu) => "temperature",
            Kind::Temp(TempSensor::Gyro) => "temperature_gyro",
            Kind::Pose => "pose",
        }
    }

    fn msg_type(self) -> MsgType {
        match self {
            Kind::Imu => ros2::IMU,
            Kind::Mag => ros2::MAGNETIC_FIELD,
            Kind::Temp(_) => ros2::TEMPERATURE,
            Kind::Pose => ros2::POSE_STAMPED,
        }
    }
}

/// Counters of a [`Recorder`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecorderStats {
    /// Messages written (all channels).
    pub messages: u64,
    /// Bytes written to the raw USB channel.
    pub raw_bytes: u64,
    /// Flushes done (timer, explicit and metadata-triggered).
    pub flushes: u64,
    /// Chunks written without message indexes because the summary's chunk index reached
    /// [`RecorderOptions::index_limit_bytes`] (known once the recording is finished).
    pub unindexed_chunks: u64,
}

/// Writes one MCAP recording. See docs/mcap.md for the channels.
///
/// Log times are host receive times in ns since the Unix epoch. Call [`Recorder::finish`] at the
/// end; dropping an unfinished recorder finishes it as a fallback and prints any error to stderr.
pub struct Recorder<W: Write = BufWriter<File>> {
    path: PathBuf,
    writer: Option<McapSink<W>>,
    opts: RecorderOptions,
    /// Raw channel id and sequence counter per receiver.
    raw_channels: BTreeMap<u32, (u16, u32)>,
    stats_channel: Option<u16>,
    stats_sequence: u32,
    schemas: BTreeMap<&'static str, u16>,
    /// Per receiver, the channel id of every (address, kind) ([`NO_CHANNEL`] until added): a
    /// live recording alternates samples and poses of up to a thousand devices, and a table
    /// lookup per message stays in the cache where a map's did not.
    channels: Vec<(u32, Box<[[u16; Kind::COUNT]; 256]>)>,
    buf: Vec<u8>,
    last_flush_ns: Option<u64>,
    stats: RecorderStats,
}

impl Recorder<BufWriter<File>> {
    /// Creates (truncates) `path` and writes the session metadata.
    pub fn create(path: &Path, session: &SessionInfo, opts: RecorderOptions) -> Result<Self> {
        let file = File::create(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(BufWriter::new(file), path, session, opts)
    }
}

impl<W: Write> Recorder<W> {
    /// A recorder on any seekable sink; `name` is used in error messages.
    pub fn new(sink: W, name: &Path, session: &SessionInfo, opts: RecorderOptions) -> Result<Self> {
        let path = name.to_path_buf();
        let wrap = |e| Error::Write {
            path: path.clone(),
            error: mcap::McapError::Io(e),
        };
        let library = format!(
            "microimu-recording/{} (own chunk writer; read with {})",
            env!("CARGO_PKG_VERSION"),
            mcap::LIBRARY_IDENTIFIER
        );
        let chunk = usize::try_from(opts.chunk_size)
            .unwrap_or(usize::MAX)
            .max(1);
        let mut writer = McapSink::new(
            sink,
            &library,
            chunk,
            opts.compression_level,
            usize::try_from(opts.index_limit_bytes).unwrap_or(usize::MAX),
        )
        .map_err(wrap)?;
        writer
            .write_metadata(&Metadata {
                name: META_SESSION.into(),
                metadata: session.to_metadata(),
            })
            .map_err(wrap)?;
        let mut rec = Self {
            path,
            writer: Some(writer),
            opts,
            raw_channels: BTreeMap::new(),
            stats_channel: None,
            stats_sequence: 0,
            schemas: BTreeMap::new(),
            channels: Vec::new(),
            buf: Vec::with_capacity(512),
            last_flush_ns: None,
            stats: RecorderStats::default(),
        };
        // The first receiver's raw channel exists from the start, so that a recording of a
        // silent receiver still says what it would have held.
        rec.raw_channel(0)?;
        Ok(rec)
    }

    fn raw_channel(&mut self, receiver: u32) -> Result<(u16, u32)> {
        if let Some(&c) = self.raw_channels.get(&receiver) {
            return Ok(c);
        }
        let raw_meta = BTreeMap::from([
            (
                "content".to_string(),
                "receiver USB bytes as read: COBS frames, each ended by 0x00 (docs/protocol)"
                    .to_string(),
            ),
            ("protocol_version".to_string(), "1".to_string()),
            ("receiver".to_string(), receiver.to_string()),
        ]);
        let topic = raw_topic(receiver);
        let res = self
            .writer()?
            .add_channel(0, &topic, RAW_ENCODING, &raw_meta);
        let id = res.map_err(|e| self.err(e))?;
        self.raw_channels.insert(receiver, (id, 0));
        Ok((id, 0))
    }

    fn err(&self, source: std::io::Error) -> Error {
        Error::Write {
            path: self.path.clone(),
            error: mcap::McapError::Io(source),
        }
    }

    fn writer(&mut self) -> Result<&mut McapSink<W>> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(Error::Finished {
                path: self.path.clone(),
            }),
        }
    }

    /// Records bytes read from the receiver, exactly as they arrived (any chunking), at host
    /// receive time `log_ns`.
    pub fn write_raw(&mut self, log_ns: u64, bytes: &[u8]) -> Result<()> {
        self.write_raw_from(0, log_ns, bytes)
    }

    /// Records bytes read from receiver `receiver` (see [`raw_topic`](super::raw_topic)).
    pub fn write_raw_from(&mut self, receiver: u32, log_ns: u64, bytes: &[u8]) -> Result<()> {
        let (channel_id, sequence) = self.raw_channel(receiver)?;
        self.raw_channels
            .insert(receiver, (channel_id, sequence.wrapping_add(1)));
        self.stats.raw_bytes += bytes.len() as u64;
        self.put_with(channel_id, sequence, log_ns, bytes.len(), |r| {
            r.extend_from_slice(bytes)
        })
    }

    /// Writes one message, its data (about `len_hint` bytes) appended by `encode` straight to
    /// the open chunk, and applies the flush timer.
    fn put_with(
        &mut self,
        channel_id: u16,
        sequence: u32,
        log_ns: u64,
        len_hint: usize,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<()> {
        let w = match self.writer.as_mut() {
            Some(w) => w,
            None => {
                return Err(Error::Finished {
                    path: self.path.clone(),
                });
            }
        };
        let res = w.write_message_with(channel_id, sequence, log_ns, log_ns, len_hint, encode);
        res.map_err(|e| self.err(e))?;
        self.stats.messages += 1;
        self.maybe_flush(log_ns)?;
        Ok(())
    }

    /// Closes the open chunk and flushes the file when `now_ns` (log time) is at least the flush
    /// interval after the last flush. Call it from an idle timer so a quiet source is still
    /// flushed; writes call it themselves. Returns whether it flushed.
    pub fn maybe_flush(&mut self, now_ns: u64) -> Result<bool> {
        match self.last_flush_ns {
            None => {
                self.last_flush_ns = Some(now_ns);
                Ok(false)
            }
            Some(last) if now_ns.saturating_sub(last) >= self.opts.flush_interval_ns => {
                self.flush()?;
                self.last_flush_ns = Some(now_ns);
                Ok(true)
            }
            Some(_) => Ok(false),
        }
    }

    /// Closes the open chunk and flushes everything to the OS now.
    pub fn flush(&mut self) -> Result<()> {
        let res = self.writer()?.flush();
        res.map_err(|e| self.err(e))?;
        self.stats.flushes += 1;
        Ok(())
    }

    fn device_channel(&mut self, device: DeviceId, kind: Kind) -> Result<u16> {
        let (a, k) = (usize::from(device.address), kind.index());
        let table = match self
            .channels
            .iter()
            .position(|(r, _)| *r == device.receiver)
        {
            Some(p) => p,
            None => {
                self.channels
                    .push((device.receiver, Box::new([[NO_CHANNEL; Kind::COUNT]; 256])));
                self.channels.len() - 1
            }
        };
        let id = self.channels[table].1[a][k];
        if id != NO_CHANNEL {
            return Ok(id);
        }
        let t = kind.msg_type();
        let schema_id = match self.schemas.get(t.name) {
            Some(&id) => id,
            None => {
                let res = self
                    .writer()?
                    .add_schema(t.name, "ros2msg", t.schema_text().as_bytes());
                let id = res.map_err(|e| self.err(e))?;
                self.schemas.insert(t.name, id);
                id
            }
        };
        let topic = device_topic(device, kind.leaf());
        let meta = BTreeMap::from([
            ("device".to_string(), device.address.to_string()),
            ("receiver".to_string(), device.receiver.to_string()),
        ]);
        let res = self.writer()?.add_channel(schema_id, &topic, "cdr", &meta);
        let id = res.map_err(|e| self.err(e))?;
        self.channels[table].1[a][k] = id;
        Ok(id)
    }

    fn write_ros<T: Serialize>(
        &mut self,
        device: DeviceId,
        kind: Kind,
        log_ns: u64,
        sequence: u32,
        msg: &T,
    ) -> Result<()> {
        let channel_id = self.device_channel(device, kind)?;
        ros2::encode(msg, &mut self.buf).map_err(|source| Error::Cdr {
            what: kind.msg_type().name,
            source,
        })?;
        self.put_buf(channel_id, log_ns, sequence)
    }

    /// Writes the message encoded in `self.buf` (by a serializer that fills a buffer of its
    /// own) on `channel_id`.
    fn put_buf(&mut self, channel_id: u16, log_ns: u64, sequence: u32) -> Result<()> {
        let buf = std::mem::take(&mut self.buf);
        let res = self.put_with(channel_id, sequence, log_ns, buf.len(), |r| {
            r.extend_from_slice(&buf)
        });
        self.buf = buf;
        res
    }

    /// Records an IMU sample of device `address` on `/imu/<addr>/imu`. `sequence` is the radio
    /// packet counter of the packet that carried it.
    pub fn write_imu(
        &mut self,
        device: impl Into<DeviceId>,
        log_ns: u64,
        sequence: u32,
        msg: &ros2::Imu,
    ) -> Result<()> {
        self.write_ros(device.into(), Kind::Imu, log_ns, sequence, msg)
    }

    /// Like [`Recorder::write_imu`] for a message without orientation, encoded directly from the
    /// values (no message built).
    pub fn write_imu_values(
        &mut self,
        device: impl Into<DeviceId>,
        log_ns: u64,
        sequence: u32,
        values: &ros2::ImuValues<'_>,
    ) -> Result<()> {
        let channel_id = self.device_channel(device.into(), Kind::Imu)?;
        let len = ros2::imu_len_bound(values);
        self.put_with(channel_id, sequence, log_ns, len, |r| {
            ros2::encode_imu_without_orientation(values, r)
        })
    }

    /// Like [`Recorder::write_pose`], encoded directly from the values (no message built).
    pub fn write_pose_values(
        &mut self,
        device: impl Into<DeviceId>,
        log_ns: u64,
        sequence: u32,
        values: &ros2::PoseValues<'_>,
    ) -> Result<()> {
        let channel_id = self.device_channel(device.into(), Kind::Pose)?;
        let len = ros2::pose_len_bound(values);
        self.put_with(channel_id, sequence, log_ns, len, |r| {
            ros2::encode_pose(values, r)
        })
    }

    /// Records a magnetometer reading (tesla) on `/imu/<addr>/mag`.
    pub fn write_mag(
        &mut self,
        device: impl Into<DeviceId>,
        log_ns: u64,
        sequence: u32,
        msg: &ros2::MagneticField,
    ) -> Result<()> {
        self.write_ros(device.into(), Kind::Mag, log_ns, sequence, msg)
    }

    /// Records a temperature (°C) on `/imu/<addr>/temperature` or `…/temperature_gyro`.
    pub fn write_temperature(
        &mut self,
        device: impl Into<DeviceId>,
        sensor: TempSensor,
        log_ns: u64,
        sequence: u32,
        msg: &ros2::Temperature,
    ) -> Result<()> {
        self.write_ros(device.into(), Kind::Temp(sensor), log_ns, sequence, msg)
    }

    /// Records a trajectory point (m) on `/imu/<addr>/pose`.
    pub fn write_pose(
        &mut self,
        device: impl Into<DeviceId>,
        log_ns: u64,
        sequence: u32,
        msg: &ros2::PoseStamped,
    ) -> Result<()> {
        self.write_ros(device.into(), Kind::Pose, log_ns, sequence, msg)
    }

    /// Records link statistics (any JSON object of counters) on `/link/stats`.
    pub fn write_link_stats<T: Serialize>(&mut self, log_ns: u64, stats: &T) -> Result<()> {
        let channel_id = match self.stats_channel {
            Some(id) => id,
            None => {
                let schema = br#"{"title":"microimu link statistics","description":"counters since the start of the session: packets received, CRC-rejected and lost, stream decoder counters","type":"object"}"#;
                let res = self
                    .writer()?
                    .add_schema("microimu.LinkStats", "jsonschema", schema);
                let sid = res.map_err(|e| self.err(e))?;
                let res =
                    self.writer()?
                        .add_channel(sid, TOPIC_LINK_STATS, "json", &BTreeMap::new());
                let id = res.map_err(|e| self.err(e))?;
                self.stats_channel = Some(id);
                id
            }
        };
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, stats).map_err(|source| Error::Json {
            what: "link statistics",
            source,
        })?;
        let sequence = self.stats_sequence;
        self.stats_sequence = self.stats_sequence.wrapping_add(1);
        self.put_buf(channel_id, log_ns, sequence)
    }

    /// Writes a metadata record (closes the open chunk, like every metadata write).
    pub fn write_metadata(&mut self, name: &str, metadata: BTreeMap<String, String>) -> Result<()> {
        let record = Metadata {
            name: name.to_string(),
            metadata,
        };
        let res = self.writer()?.write_metadata(&record);
        res.map_err(|e| self.err(e))?;
        self.stats.flushes += 1;
        Ok(())
    }

    /// Writes the `device/<addr>` metadata record (firmware version, configuration, …).
    pub fn write_device_info(
        &mut self,
        device: impl Into<DeviceId>,
        metadata: BTreeMap<String, String>,
    ) -> Result<()> {
        let d = device.into();
        self.write_metadata(&format!("{META_DEVICE_PREFIX}{d}"), metadata)
    }

    /// Writes the `receiver/<k>` metadata record (`source`: where its bytes come from, …).
    pub fn write_receiver_info(
        &mut self,
        receiver: u32,
        metadata: BTreeMap<String, String>,
    ) -> Result<()> {
        self.write_metadata(&format!("{META_RECEIVER_PREFIX}{receiver}"), metadata)
    }

    /// Writes the `calibration` metadata record: the TOML text applied, and where it came from.
    pub fn write_calibration(&mut self, toml_text: &str, source: Option<&str>) -> Result<()> {
        let mut m = BTreeMap::from([("toml".to_string(), toml_text.to_string())]);
        if let Some(s) = source {
            m.insert("source".into(), s.to_string());
        }
        self.write_metadata(META_CALIBRATION, m)
    }

    /// Counters so far.
    pub fn stats(&self) -> &RecorderStats {
        &self.stats
    }

    /// Writes the summary and footer and flushes: the file is complete and indexed. Returns the
    /// sink (e.g. to `sync_all` the file).
    pub fn finish(mut self) -> Result<(W, RecorderStats)> {
        let Some(w) = self.writer.take() else {
            return Err(Error::Finished {
                path: self.path.clone(),
            });
        };
        let (mut sink, unindexed) = w.finish().map_err(|e| self.err(e))?;
        sink.flush().map_err(|source| Error::Io {
            path: self.path.clone(),
            source,
        })?;
        self.stats.unindexed_chunks = unindexed;
        Ok((sink, self.stats.clone()))
    }
}

impl<W: Write> Drop for Recorder<W> {
    fn drop(&mut self) {
        if let Some(w) = self.writer.take() {
            match w.finish() {
                Ok((mut sink, _)) => {
                    if let Err(e) = sink.flush() {
                        eprintln!(
                            "warning: {}: flushing MCAP failed: {e}",
                            self.path.display()
                        );
                    }
                }
                Err(e) => eprintln!(
                    "warning: {}: MCAP recorder dropped without finish(), and finishing failed: {e}",
                    self.path.display()
                ),
            }
        }
    }
}
