//! The daemon's sink: MCAP recording of raw bytes and decoded samples, per-device sample
//! collection for the end-of-run tools, and link statistics.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use anyhow::{Context, Result};
use pipeline::{Event, RecordingBuilder};
use recording::mcap::{DeviceId, RecorderOptions, SessionInfo, TempSensor};
use serde::Serialize;

use super::config::{Notice, NoticeFn, NoticeKind};
use super::engine::{Sink, StreamState};
use super::feed::StreamId;
use super::live::{DeviceLive, Latency, LiveDevices, LiveOptions};
use super::tap::Tap;
use super::tap::collect::Collector;
use super::writer::{Op, Writer};

/// The host clock, s since the session started (the feed's clock).
pub type Clock = std::sync::Arc<dyn Fn() -> f64 + Send + Sync>;

/// Largest number of samples kept per device for the end-of-run tools (4 h at 640 Hz);
/// beyond it samples are still recorded but no longer collected, and the summary says so.
pub const MAX_COLLECTED_SAMPLES: u64 = 4 * 3600 * 640;

/// Poses of frames that arrived this long (s) after the first pose's frame count as steady
/// state in [`Station::latency_steady`].
pub const STEADY_AFTER_S: f64 = 5.0;

/// Link counters written to `/link/stats` once per second.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LinkStats {
    /// Host time, s.
    pub host_time_s: f64,
    /// Bytes received from all streams.
    pub bytes: u64,
    /// USB frames decoded.
    pub frames_ok: u64,
    /// USB frames dropped by the decoder (bad COBS, CRC, length, …).
    pub frames_dropped: u64,
    /// IMU samples delivered.
    pub samples: u64,
    /// Samples missing from device time lines.
    pub samples_missing: u64,
    /// Radio packets missing from sequence numbers.
    pub packets_lost: u64,
    /// Radio packets the receivers rejected for a bad CRC (their own counters).
    pub receiver_crc_rejected: u64,
    /// Poses the live trackers produced.
    pub poses: u64,
    /// Messages the recording thread could not take because it fell behind (live sources).
    pub recording_dropped: u64,
    /// Median frame-arrival → pose latency so far, s (live sources with `--track`).
    pub pose_latency_p50_s: Option<f64>,
    /// 99th percentile of that latency, s.
    pub pose_latency_p99_s: Option<f64>,
}

/// Per-device collection.
pub struct Collected {
    /// The device's samples as a recording (columns of docs/FORMATS.md).
    pub builder: RecordingBuilder,
    /// Samples collected.
    pub samples: u64,
    /// Whether the cap was reached.
    pub truncated: bool,
}

/// The station sink.
pub struct Station {
    writer: Option<Writer>,
    /// Where the recording goes.
    pub record_path: Option<PathBuf>,
    /// Samples of each (stream, device).
    pub collected: BTreeMap<(StreamId, u8), Collected>,
    collect: bool,
    epoch_ns: u64,
    /// Counters.
    pub link: LinkStats,
    receiver_crc: BTreeMap<StreamId, u64>,
    last_stats_s: f64,
    // Raw bytes are recorded in whole USB frames so that frames of different streams never
    // interleave mid-frame in the one raw channel.
    pending: BTreeMap<StreamId, Vec<u8>>,
    info_written: BTreeSet<(StreamId, u8)>,
    /// Recording statistics after finish.
    pub recorded_messages: u64,
    /// Chunks the recording wrote without message indexes (its summary's chunk index had
    /// reached the recorder's limit).
    pub unindexed_chunks: u64,
    /// Receiver number of each stream in the recording (0, 1, … in order of first bytes).
    pub receivers: BTreeMap<StreamId, u32>,
    /// Where each stream's bytes come from (recorded as `receiver/<k>` metadata).
    labels: BTreeMap<StreamId, String>,
    live_opts: LiveOptions,
    /// Live calibration / tracking state of each (stream, device).
    pub live: LiveDevices,
    /// Frame arrival → pose latency (only measured when a clock is set).
    pub latency: Latency,
    /// The same for frames that arrived [`STEADY_AFTER_S`] or more after the first pose's:
    /// without the start, when every device's state is allocated and every tracker aligns.
    pub latency_steady: Latency,
    first_arrival_s: Option<f64>,
    /// Arrival times (s) of the frames whose poses came out of the input being processed; their
    /// latencies are taken against one clock reading when it is done.
    pose_arrivals: Vec<f64>,
    clock: Option<Clock>,
    /// Things worth telling the user that are not errors (tracker restarts, …).
    pub notices: Vec<String>,
    on_notice: Option<NoticeFn>,
    tap: Option<Collector>,
    /// Whether the input being handled is collected for the tap.
    tapping: bool,
}

impl Station {
    /// A station recording to `record` (if given, with `rec_opts`) and collecting samples (if
    /// `collect`).
    pub fn new(
        record: Option<PathBuf>,
        rec_opts: RecorderOptions,
        session: &SessionInfo,
        collect: bool,
        calibration: Option<(&str, &str)>,
    ) -> Result<Self> {
        let epoch_ns = session
            .start
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let writer = match &record {
            Some(p) => Some(Writer::start(p, rec_opts, session, calibration, true)?),
            None => None,
        };
        Ok(Self {
            writer,
            record_path: record,
            collected: BTreeMap::new(),
            collect,
            epoch_ns,
            link: LinkStats::default(),
            receiver_crc: BTreeMap::new(),
            last_stats_s: f64::NEG_INFINITY,
            pending: BTreeMap::new(),
            info_written: BTreeSet::new(),
            recorded_messages: 0,
            unindexed_chunks: 0,
            receivers: BTreeMap::new(),
            labels: BTreeMap::new(),
            live_opts: LiveOptions::default(),
            live: LiveDevices::default(),
            latency: Latency::default(),
            latency_steady: Latency::default(),
            first_arrival_s: None,
            pose_arrivals: Vec::new(),
            clock: None,
            notices: Vec::new(),
            on_notice: None,
            tap: None,
            tapping: false,
        })
    }

    /// Tells `on_notice` when the recording stops early, as it happens.
    pub fn with_notices(mut self, on_notice: Option<NoticeFn>) -> Self {
        self.on_notice = on_notice;
        self
    }

    /// Publishes on `tap`, at its interval on `clock` (the feed's clock).
    pub fn with_tap(mut self, tap: Tap, clock: Clock) -> Self {
        let calibrated = self.live_opts.calibration.is_some();
        let tracking = self.live_opts.track.is_some();
        self.tap = Some(Collector::new(tap, clock, calibrated, tracking));
        self
    }

    /// What the tap published over the run.
    pub fn tap_stats(&self) -> super::tap::TapStats {
        self.tap.as_ref().map(|t| t.stats).unwrap_or_default()
    }

    /// Applies `opts` (calibration, tracking) to every device from now on. Fails when the
    /// calibration cannot be inverted or the tracker configuration is invalid.
    pub fn with_live(mut self, opts: LiveOptions) -> Result<Self> {
        // Built once here so that a bad calibration fails the start, not the first sample.
        DeviceLive::new(&opts, 640.0).context("live processing")?;
        self.live_opts = opts;
        Ok(self)
    }

    /// Live sources cannot wait: when the recording thread falls behind, what it cannot take is
    /// dropped and counted (`recording_dropped`) instead of stalling decoding and tracking.
    pub fn dropping_when_behind(mut self) -> Self {
        if let Some(w) = self.writer.as_mut() {
            w.set_wait_when_full(false);
        }
        self
    }

    /// Messages the recording thread could not take (live sources only).
    pub fn recording_dropped(&self) -> u64 {
        self.writer.as_ref().map_or(0, |w| w.dropped)
    }

    /// The recording thread's largest backlog, messages (0 without recording).
    pub fn recording_peak_backlog(&self) -> u64 {
        self.writer.as_ref().map_or(0, |w| w.peak_backlog)
    }

    /// Why the recording stopped early, if it did.
    pub fn recording_failed(&self) -> Option<&str> {
        self.writer.as_ref().and_then(|w| w.failed.as_deref())
    }

    fn op(&mut self, op: Op) {
        if let Some(w) = self.writer.as_mut() {
            w.push(op);
        }
    }

    /// Measures frame-arrival → pose latency against `clock` (the clock that stamped the
    /// bytes); without it no latency is measured (replayed files carry old time stamps).
    pub fn with_latency_clock(mut self, clock: Clock) -> Self {
        self.clock = Some(clock);
        self
    }

    fn is_live(&self) -> bool {
        self.live_opts.calibration.is_some() || self.live_opts.track.is_some()
    }

    /// The receiver number of `stream` in the recording (its order of first frame; what output
    /// files and a replay call it).
    pub fn receiver_of(&self, stream: StreamId) -> u32 {
        self.receivers.get(&stream).copied().unwrap_or(stream)
    }

    fn device_id(&self, stream: StreamId, address: u8) -> DeviceId {
        DeviceId {
            receiver: self.receiver_of(stream),
            address,
        }
    }

    fn live_device(&mut self, stream: StreamId, address: u8) -> Result<&mut DeviceLive> {
        let opts = &self.live_opts;
        self.live
            .get_or_try_insert((stream, address), || DeviceLive::new(opts, 640.0))
    }

    /// Live processing of one IMU sample: correction, tracking, pose recording, latency.
    /// Returns the corrected specific force (m/s²) and angular rate (rad/s).
    fn live_imu(
        &mut self,
        stream: StreamId,
        dev: DeviceId,
        ns: u64,
        s: &pipeline::ImuSample,
    ) -> Result<([f64; 3], [f64; 3])> {
        let live = self.live_device(stream, s.device)?;
        let (a, g, pose) = live.imu(s);
        if let Some((p, keep)) = pose {
            self.link.poses += 1;
            if self.clock.is_some() {
                self.pose_arrivals.push(s.host_time_s);
            }
            if keep {
                if self.tapping
                    && let Some(t) = self.tap.as_mut()
                {
                    t.pose(s.device, &p);
                }
                self.op(Op::Pose {
                    dev,
                    ns,
                    seq: (s.index & 0xFFFF_FFFF) as u32,
                    state: Box::new(p),
                });
            }
        }
        Ok((a, g))
    }

    /// Hands the recording batch over (when full, or now if `force`); a recording that failed
    /// is reported once and the live pipeline goes on without it.
    fn hand_over(&mut self, force: bool) {
        if let Some(msg) = self.writer.as_mut().and_then(|w| w.hand_over(force)) {
            let msg = format!("ERROR: recording stopped: {msg} (the live pipeline goes on)");
            if let Some(f) = &self.on_notice {
                f(&Notice {
                    kind: NoticeKind::RecordingStopped,
                    text: msg.clone(),
                });
            }
            self.notices.push(msg);
        }
    }

    fn ns(&self, host_time_s: f64) -> u64 {
        self.epoch_ns + (host_time_s.max(0.0) * 1e9) as u64
    }
}

impl Sink for Station {
    fn name(&self) -> &str {
        "recording"
    }

    fn raw(&mut self, stream: StreamId, host_time_s: f64, bytes: &[u8]) -> Result<()> {
        self.link.bytes += bytes.len() as u64;
        let ns = self.ns(host_time_s);
        let pending = self.pending.entry(stream).or_default();
        pending.extend_from_slice(bytes);
        // A stream that never delimits is garbage; keep the hold-back bounded.
        let end = match pending.iter().rposition(|&b| b == 0) {
            Some(end) => end + 1,
            None if pending.len() > 64 * 1024 => pending.len(),
            None => return Ok(()),
        };
        // Receivers are numbered when their first frame is written, so that the file order of
        // the raw channels is their numbering and a replay numbers them the same way.
        let bytes: Vec<u8> = pending.drain(..end).collect();
        let next = self.receivers.len() as u32;
        let receiver = *self.receivers.entry(stream).or_insert(next);
        if receiver == next {
            let mut meta = BTreeMap::from([("stream".to_string(), stream.to_string())]);
            if let Some(label) = self.labels.get(&stream) {
                meta.insert("source".into(), label.clone());
            }
            self.op(Op::ReceiverInfo { receiver, meta });
        }
        self.op(Op::Raw {
            receiver,
            ns,
            bytes,
        });
        Ok(())
    }

    fn opened(&mut self, stream: StreamId, label: &str) -> Result<()> {
        self.labels.insert(stream, label.to_string());
        Ok(())
    }

    /// Events in order; when tracking, at each change of device the trackers of the next two
    /// devices in the input are prefetched (at a thousand devices each tracker's state has
    /// left the cache by its next packet, and fetching it ahead overlaps the misses with the
    /// current device's work: BENCHMARKS.md, tracker prefetch).
    fn events(&mut self, stream: StreamId, host_time_s: f64, evs: &[Event]) -> Result<()> {
        // The tap's one check per input when nobody listens.
        self.tapping = match self.tap.as_mut() {
            Some(t) => {
                let labels = &self.labels;
                t.begin_input(stream, || labels.get(&stream).cloned().unwrap_or_default())
            }
            None => false,
        };
        let tracking = self.live_opts.track.is_some();
        let mut current = None;
        for (i, ev) in evs.iter().enumerate() {
            if tracking
                && let Event::Imu(s) = ev
                && current != Some(s.device)
            {
                current = Some(s.device);
                let (next, after) = next_two_devices(&evs[i..], s.device);
                self.live.prefetch(
                    next.map(|d| (stream, d)).as_ref(),
                    after.map(|d| (stream, d)).as_ref(),
                );
            }
            self.event(stream, host_time_s, ev)?;
        }
        Ok(())
    }

    fn event(&mut self, stream: StreamId, host_time_s: f64, ev: &Event) -> Result<()> {
        let ns = self.ns(host_time_s);
        match ev {
            Event::Imu(s) => {
                self.link.samples += 1;
                if self.collect {
                    let c = self
                        .collected
                        .entry((stream, s.device))
                        .or_insert_with(|| Collected {
                            builder: RecordingBuilder::new(Some(s.device)),
                            samples: 0,
                            truncated: false,
                        });
                    if c.samples < MAX_COLLECTED_SAMPLES {
                        c.builder.push(ev);
                        c.samples += 1;
                    } else {
                        c.truncated = true;
                    }
                }
                let dev = self.device_id(stream, s.device);
                self.op(Op::Imu {
                    dev,
                    ns,
                    seq: (s.index & 0xFFFF_FFFF) as u32,
                    t_s: s.t_s,
                    gyro_radps: s.gyro_radps,
                    accel_mps2: s.accel_mps2,
                });
                let (accel, gyro) = if self.is_live() {
                    self.live_imu(stream, dev, ns, s)?
                } else {
                    (s.accel_mps2, s.gyro_radps)
                };
                if self.tapping
                    && let Some(t) = self.tap.as_mut()
                {
                    t.sample(s, accel, gyro);
                }
            }
            Event::Aux(a) => {
                if let Some(c) = self.collected.get_mut(&(stream, a.device))
                    && !c.truncated
                {
                    c.builder.push(ev);
                }
                let mut mag = a.mag_ut;
                if self.is_live() {
                    let live = self.live_device(stream, a.device)?;
                    live.aux(a);
                    if let (Some(c), Some(m)) = (&live.corrector, mag) {
                        mag = Some(c.mag(m));
                    }
                }
                if self.tapping
                    && let Some(t) = self.tap.as_mut()
                {
                    t.aux(a, mag, host_time_s);
                }
                let dev = self.device_id(stream, a.device);
                let seq = (a.index & 0xFFFF_FFFF) as u32;
                if let Some(mag_ut) = a.mag_ut {
                    self.op(Op::Mag {
                        dev,
                        ns,
                        seq,
                        t_s: a.t_s,
                        mag_ut,
                    });
                }
                for (sensor, t) in [
                    (TempSensor::Mcu, a.temp_mcu_c),
                    (TempSensor::Gyro, a.temp_gyro_c),
                ] {
                    if let Some(temp_c) = t {
                        self.op(Op::Temp {
                            dev,
                            sensor,
                            ns,
                            seq,
                            t_s: a.t_s,
                            temp_c,
                        });
                    }
                }
            }
            Event::Info { device, info } => {
                if self.is_live() && info.sample_rate_hz > 0 {
                    let opts = self.live_opts.clone();
                    let live = self.live_device(stream, *device)?;
                    if let Some(n) = live.set_rate(&opts, f64::from(info.sample_rate_hz))? {
                        self.notices.push(format!("device {device}: {n}"));
                    }
                }
                let dev = self.device_id(stream, *device);
                // Once per device and session is enough: INFO repeats every second.
                if self.writer.is_some() && self.info_written.insert((stream, *device)) {
                    let meta = BTreeMap::from([
                        (
                            "firmware_version".to_string(),
                            info.firmware_version.to_string(),
                        ),
                        (
                            "accel_xyz_data_cfg".to_string(),
                            format!("0x{:02X}", info.accel_xyz_data_cfg),
                        ),
                        (
                            "gyro_dlpf_fs".to_string(),
                            format!("0x{:02X}", info.gyro_dlpf_fs),
                        ),
                        (
                            "sample_rate_hz".to_string(),
                            info.sample_rate_hz.to_string(),
                        ),
                        (
                            "sample_clock_hz".to_string(),
                            info.sample_clock_hz.to_string(),
                        ),
                        ("cal_adc_15t30".to_string(), info.cal_adc_15t30.to_string()),
                        ("cal_adc_15t85".to_string(), info.cal_adc_15t85.to_string()),
                    ]);
                    self.op(Op::DeviceInfo { dev, meta });
                }
            }
            Event::Gap { missing, .. } => self.link.samples_missing += missing,
            Event::PacketsLost { count, .. } => self.link.packets_lost += count,
            Event::ReceiverStatus(s) => {
                self.receiver_crc
                    .insert(stream, u64::from(s.radio_crc_failures));
                self.link.receiver_crc_rejected = self.receiver_crc.values().sum();
            }
            Event::DecodeError(_) => self.link.frames_dropped += 1,
            _ => {}
        }
        Ok(())
    }

    fn end_of_input(&mut self) -> Result<()> {
        // A pose is out when the input that produced it is done (one clock reading per input).
        if let (Some(c), false) = (&self.clock, self.pose_arrivals.is_empty()) {
            let now = c();
            let first = *self.first_arrival_s.get_or_insert(self.pose_arrivals[0]);
            // The poses of one frame share its arrival time: one histogram entry per run of
            // equal times, not per pose.
            for run in self.pose_arrivals.chunk_by(|a, b| a == b) {
                let (t, n) = (run[0], run.len() as u64);
                self.latency.record_n(now - t, n);
                if t - first >= STEADY_AFTER_S {
                    self.latency_steady.record_n(now - t, n);
                }
            }
            self.pose_arrivals.clear();
        }
        self.hand_over(false);
        Ok(())
    }

    fn publish(&mut self, streams: &BTreeMap<StreamId, StreamState>, last: bool) {
        if let Some(t) = self.tap.as_mut() {
            t.publish(streams, &self.receivers, last);
        }
    }

    /// Link statistics once a second and the recorder's flush timer, then a hand-over.
    fn tick(&mut self, host_time_s: f64) -> Result<()> {
        if let Some(t) = self.tap.as_mut() {
            t.check();
        }
        let ns = self.ns(host_time_s);
        if self.writer.is_some() {
            if host_time_s - self.last_stats_s >= 1.0 {
                self.last_stats_s = host_time_s;
                self.link.host_time_s = host_time_s;
                self.link.pose_latency_p50_s = self.latency.quantile_s(0.5);
                self.link.pose_latency_p99_s = self.latency.quantile_s(0.99);
                self.link.recording_dropped = self.recording_dropped();
                let stats = Box::new(self.link.clone());
                self.op(Op::Stats { ns, stats });
            }
            self.op(Op::Tick(ns));
        }
        self.hand_over(true);
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        // The trackers hold the last look-ahead's worth of poses back; they are output now.
        let keys: Vec<(StreamId, u8)> = self.live.keys().collect();
        if let Some(t) = self.tap.as_mut() {
            t.check();
        }
        for (stream, address) in keys {
            let dev = self.device_id(stream, address);
            let rest = self
                .live
                .get_mut(&(stream, address))
                .map(DeviceLive::finish)
                .unwrap_or_default();
            self.link.poses += rest.len() as u64;
            for (p, keep) in rest {
                if keep {
                    if let Some(t) = self.tap.as_mut().filter(|t| t.is_on()) {
                        let labels = &self.labels;
                        let label = || labels.get(&stream).cloned().unwrap_or_default();
                        t.pose_of(stream, label, address, &p);
                    }
                    let ns = self.ns(self.link.host_time_s);
                    self.op(Op::Pose {
                        dev,
                        ns,
                        seq: 0,
                        state: Box::new(p),
                    });
                }
            }
        }
        self.link.pose_latency_p50_s = self.latency.quantile_s(0.5);
        self.link.pose_latency_p99_s = self.latency.quantile_s(0.99);
        let ns = self.ns(self.link.host_time_s);
        for (stream, p) in std::mem::take(&mut self.pending) {
            if !p.is_empty() {
                let receiver = self.receiver_of(stream);
                self.op(Op::Raw {
                    receiver,
                    ns,
                    bytes: p,
                });
            }
        }
        // A recording that already failed has said so; the rest of the run is not affected.
        if let Some(w) = self.writer.as_mut()
            && w.failed.is_none()
        {
            let stats = w.finish()?;
            self.recorded_messages = stats.messages;
            self.unindexed_chunks = stats.unindexed_chunks;
        }
        Ok(())
    }
}

/// The devices of the next two runs of IMU samples after the run of `current` that `evs`
/// starts with (looking at most 64 events ahead).
fn next_two_devices(evs: &[Event], current: u8) -> (Option<u8>, Option<u8>) {
    let mut devices = evs.iter().take(64).filter_map(|e| match e {
        Event::Imu(s) => Some(s.device),
        _ => None,
    });
    let next = devices.find(|&d| d != current);
    let after = next.and_then(|n| devices.find(|&d| d != n));
    (next, after)
}
