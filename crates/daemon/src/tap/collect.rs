//! The processing thread's side of the tap: batching samples and poses while anyone listens,
//! publishing them with every device's state at the tap's interval.

use std::collections::BTreeMap;
use std::sync::Arc;

use ekf::NavState;
use pipeline::{AuxSample, ImuSample};

use super::{DeviceState, Tap, TapPose, TapSample, TapStats, TapUpdate};
use crate::engine::StreamState;
use crate::feed::StreamId;
use crate::station::Clock;

const NO_SLOT: u32 = u32::MAX;

/// A device's share of the batch being collected; kept apart from [`Device`] so that the
/// per-sample bookkeeping of a thousand devices stays in a small table.
#[derive(Debug, Clone, Copy)]
struct InBatch {
    samples: u32,
    poses: u32,
    cut: u32,
    /// Index into the batch of its last sample and pose (`NO_SLOT`: none).
    last_sample: u32,
    last_pose: u32,
}

const EMPTY: InBatch = InBatch {
    samples: 0,
    poses: 0,
    cut: 0,
    last_sample: NO_SLOT,
    last_pose: NO_SLOT,
};

/// What is kept of a device between updates.
struct Device {
    stream: StreamId,
    address: u8,
    last_sample: Option<TapSample>,
    last_pose: Option<NavState>,
    temp_mcu_c: Option<f64>,
    temp_gyro_c: Option<f64>,
    mag_ut: Option<[f64; 3]>,
    last_seen_s: Option<f64>,
    /// Packets and device time (s) at the start of the current rate window.
    previous: Option<(u64, f64)>,
    /// The packet rate over the last completed window.
    rate: Option<f64>,
}

/// Device time a packet rate is averaged over, s. Device time (the sample index × period, lost
/// samples included), not host time: bytes arrive in reads (a simulation or replay hands over
/// 0.4 s at once), so a rate per host-time interval jumps with the reads, not with the link.
const RATE_WINDOW_S: f64 = 1.0;

/// Per stream: its label and each address's slot (index into the devices), as the station's
/// live tables: one small hot table instead of a map walk per sample.
struct StreamSlots {
    stream: StreamId,
    label: Arc<str>,
    slots: Box<[u32; 256]>,
}

/// Collects for the tap on the processing thread.
pub(crate) struct Collector {
    tap: Tap,
    clock: Clock,
    /// Whether anyone listened at the last check (once per input).
    on: bool,
    calibrated: bool,
    tracking: bool,
    streams: Vec<StreamSlots>,
    /// The stream of the input being handled (index into `streams`).
    current: usize,
    /// The last (address, slot) looked up on the current stream: a packet's samples come in a
    /// run of one device.
    cached: Option<(u8, usize)>,
    devices: Vec<Device>,
    /// Each device's share of the batch, by slot.
    batch: Vec<InBatch>,
    samples: Vec<TapSample>,
    poses: Vec<TapPose>,
    samples_cut: u64,
    poses_cut: u64,
    last_publish_s: f64,
    seq: u64,
    /// Totals of the run, for the summary.
    pub(crate) stats: TapStats,
}

impl Collector {
    /// A collector for `tap`, timing its updates on `clock`.
    pub(crate) fn new(tap: Tap, clock: Clock, calibrated: bool, tracking: bool) -> Self {
        Self {
            tap,
            clock,
            on: false,
            calibrated,
            tracking,
            streams: Vec::new(),
            current: 0,
            cached: None,
            devices: Vec::new(),
            batch: Vec::new(),
            samples: Vec::new(),
            poses: Vec::new(),
            samples_cut: 0,
            poses_cut: 0,
            last_publish_s: f64::NEG_INFINITY,
            seq: 0,
            stats: TapStats::default(),
        }
    }

    /// Checks for subscribers (one relaxed load) at the start of an input of `stream`; returns
    /// whether to collect its samples.
    pub(crate) fn begin_input(&mut self, stream: StreamId, label: impl FnOnce() -> String) -> bool {
        self.on = self.tap.active();
        if self.on {
            self.current = self.stream_index(stream, label);
            self.cached = None;
        }
        self.on
    }

    /// Checks for subscribers at an idle tick.
    pub(crate) fn check(&mut self) {
        self.on = self.tap.active();
    }

    fn stream_index(&mut self, stream: StreamId, label: impl FnOnce() -> String) -> usize {
        if let Some(i) = self.streams.iter().position(|s| s.stream == stream) {
            return i;
        }
        self.streams.push(StreamSlots {
            stream,
            label: label().into(),
            slots: Box::new([NO_SLOT; 256]),
        });
        self.streams.len() - 1
    }

    /// The slot of `address` on the current stream, created on first use.
    #[inline]
    fn slot(&mut self, address: u8) -> usize {
        match self.cached {
            Some((a, slot)) if a == address => slot,
            _ => {
                let slot = self.lookup(address);
                self.cached = Some((address, slot));
                slot
            }
        }
    }

    fn lookup(&mut self, address: u8) -> usize {
        let s = &mut self.streams[self.current];
        let slot = s.slots[usize::from(address)];
        if slot != NO_SLOT {
            return slot as usize;
        }
        let stream = s.stream;
        self.add_device(stream, address)
    }

    fn add_device(&mut self, stream: StreamId, address: u8) -> usize {
        let slot = self.devices.len();
        self.devices.push(Device {
            stream,
            address,
            last_sample: None,
            last_pose: None,
            temp_mcu_c: None,
            temp_gyro_c: None,
            mag_ut: None,
            last_seen_s: None,
            previous: None,
            rate: None,
        });
        self.batch.push(EMPTY);
        if let Some(s) = self.streams.iter_mut().find(|s| s.stream == stream) {
            // Fewer than 2^32 − 1 devices: 256 per stream and one stream per connection.
            s.slots[usize::from(address)] = slot as u32;
        }
        slot
    }

    /// One IMU sample of the current stream, with the values the live pipeline used.
    pub(crate) fn sample(&mut self, s: &ImuSample, accel_mps2: [f64; 3], gyro_radps: [f64; 3]) {
        let slot = self.slot(s.device);
        let max = self.tap.shared.options.max_samples_per_device;
        let b = &mut self.batch[slot];
        if b.samples >= max {
            b.cut += 1;
            self.samples_cut += 1;
            return;
        }
        b.samples += 1;
        // Fewer than 2^32 samples in one batch (the per-device bound times the devices).
        b.last_sample = self.samples.len() as u32;
        self.samples.push(TapSample {
            device: slot as u32,
            index: s.index,
            t_s: s.t_s,
            host_time_s: s.host_time_s,
            accel_mps2,
            gyro_radps,
        });
    }

    /// One kept pose of device `address` on the current stream.
    pub(crate) fn pose(&mut self, address: u8, pose: &NavState) {
        let slot = self.slot(address);
        let max = self.tap.shared.options.max_samples_per_device;
        let b = &mut self.batch[slot];
        if b.poses >= max {
            self.poses_cut += 1;
            return;
        }
        b.poses += 1;
        b.last_pose = self.poses.len() as u32;
        self.poses.push(TapPose {
            device: slot as u32,
            pose: *pose,
        });
    }

    /// One kept pose of device `address` on `stream`, outside an input (the trackers' last
    /// poses come out at the end).
    pub(crate) fn pose_of(
        &mut self,
        stream: StreamId,
        label: impl FnOnce() -> String,
        address: u8,
        pose: &NavState,
    ) {
        self.current = self.stream_index(stream, label);
        self.cached = None;
        self.pose(address, pose);
    }

    /// Whether anyone listened at the last check.
    pub(crate) fn is_on(&self) -> bool {
        self.on
    }

    /// A magnetometer/temperature reading of the current stream (`mag_ut` as the live pipeline
    /// corrected it).
    pub(crate) fn aux(&mut self, a: &AuxSample, mag_ut: Option<[f64; 3]>, host_time_s: f64) {
        let slot = self.slot(a.device);
        let d = &mut self.devices[slot];
        d.temp_mcu_c = a.temp_mcu_c.or(d.temp_mcu_c);
        d.temp_gyro_c = a.temp_gyro_c.or(d.temp_gyro_c);
        d.mag_ut = mag_ut.or(d.mag_ut);
        d.last_seen_s = Some(host_time_s);
    }

    /// Publishes the batch when the interval has passed (or now, when `last`, to whoever
    /// listens); without subscribers drops whatever was collected.
    pub(crate) fn publish(
        &mut self,
        streams: &BTreeMap<StreamId, StreamState>,
        receivers: &BTreeMap<StreamId, u32>,
        last: bool,
    ) {
        if last {
            self.on = self.tap.active();
        }
        if !self.on {
            if !self.samples.is_empty() || !self.poses.is_empty() {
                self.reset_batch();
            }
            return;
        }
        let now = (self.clock)();
        if !last && now - self.last_publish_s < self.tap.shared.options.interval_s {
            return;
        }
        self.last_publish_s = now;
        // Devices heard before anyone subscribed, or with no sample in the batch.
        for (&stream, st) in streams {
            let label = || st.label.clone();
            self.current = self.stream_index(stream, label);
            for d in st.pipeline.devices() {
                self.lookup(d.address);
            }
        }
        self.cached = None;
        let devices = self
            .devices
            .iter_mut()
            .zip(&self.batch)
            .map(|(d, b)| {
                if let Some(s) = self.samples.get(b.last_sample as usize) {
                    d.last_sample = Some(*s);
                    let t = d
                        .last_seen_s
                        .map_or(s.host_time_s, |t| t.max(s.host_time_s));
                    d.last_seen_s = Some(t);
                }
                if let Some(p) = self.poses.get(b.last_pose as usize) {
                    d.last_pose = Some(p.pose);
                }
                let st = streams.get(&d.stream);
                let stats = st.and_then(|s| s.pipeline.device(d.address));
                let packets = stats.map_or(0, |s| s.imu_packets + s.aux_packets + s.info_packets);
                let device_t = stats.map_or(0.0, |s| {
                    (s.samples + s.samples_missing) as f64 * s.sample_period_s
                });
                match d.previous {
                    None => d.previous = Some((packets, device_t)),
                    Some((p, t)) if device_t - t >= RATE_WINDOW_S => {
                        d.rate = Some(packets.saturating_sub(p) as f64 / (device_t - t));
                        d.previous = Some((packets, device_t));
                    }
                    Some(_) => {}
                }
                let packets_per_s = d.rate;
                let label = self
                    .streams
                    .iter()
                    .find(|s| s.stream == d.stream)
                    .map_or_else(|| Arc::from(""), |s| s.label.clone());
                DeviceState {
                    receiver: receivers.get(&d.stream).copied().unwrap_or(d.stream),
                    stream_label: label,
                    address: d.address,
                    sample_rate_hz: stats.map_or(640.0, |s| 1.0 / s.sample_period_s),
                    samples: stats.map_or(0, |s| s.samples),
                    packets,
                    packets_per_s,
                    packets_lost: stats.map_or(0, |s| s.packets_lost),
                    samples_missing: stats.map_or(0, |s| s.samples_missing),
                    gaps: stats.map_or(0, |s| s.gaps),
                    receiver_crc_rejected: st
                        .and_then(|s| s.pipeline.stats().receiver)
                        .map(|r| u64::from(r.radio_crc_failures)),
                    rssi_dbm: stats.and_then(|s| s.last_rssi_dbm),
                    lqi: stats.and_then(|s| s.last_lqi),
                    drift_ppm: stats.and_then(|s| s.drift_ppm),
                    temp_mcu_c: d.temp_mcu_c,
                    temp_gyro_c: d.temp_gyro_c,
                    mag_ut: d.mag_ut,
                    last_sample: d.last_sample,
                    last_pose: d.last_pose,
                    calibrated: self.calibrated,
                    tracking: self.tracking,
                    last_seen_s: d.last_seen_s,
                    samples_in_update: b.samples,
                    samples_cut: b.cut,
                }
            })
            .collect();
        // The next batch gets at least this one's room: one allocation per update, not a
        // growth by doubling (reallocations were a fifth of the tap's instructions).
        let (n, m) = (room(&self.samples), room(&self.poses));
        let samples = std::mem::replace(&mut self.samples, Vec::with_capacity(n));
        let poses = std::mem::replace(&mut self.poses, Vec::with_capacity(m));
        let update = TapUpdate {
            seq: self.seq,
            host_time_s: now,
            last,
            devices,
            samples,
            poses,
            samples_cut: self.samples_cut,
            poses_cut: self.poses_cut,
        };
        self.seq += 1;
        self.stats.updates += 1;
        self.stats.samples += update.samples.len() as u64;
        self.stats.poses += update.poses.len() as u64;
        self.stats.samples_cut += self.samples_cut;
        self.stats.poses_cut += self.poses_cut;
        self.reset_batch();
        self.tap.publish(update);
    }

    fn reset_batch(&mut self) {
        self.samples.clear();
        self.poses.clear();
        self.batch.fill(EMPTY);
        self.samples_cut = 0;
        self.poses_cut = 0;
    }
}

/// Room for the next batch: this one's capacity, or its length and a quarter more.
fn room<T>(v: &Vec<T>) -> usize {
    v.capacity().max(v.len() + v.len() / 4)
}
