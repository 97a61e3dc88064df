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
    /// Packets and host time at the previous update that showed it, for its packet rate.
    previous: Option<(u64, f64)>,
}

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
    devices: Vec<Device>,
    /// Samples and poses of each device in the batch.
    counts: Vec<(u32, u32)>,
    cut: Vec<u32>,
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
            devices: Vec::new(),
            counts: Vec::new(),
            cut: Vec::new(),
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
    fn slot(&mut self, address: u8) -> usize {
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
        });
        self.counts.push((0, 0));
        self.cut.push(0);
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
        let count = &mut self.counts[slot].0;
        if *count >= max {
            self.cut[slot] += 1;
            self.samples_cut += 1;
            return;
        }
        *count += 1;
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
        let count = &mut self.counts[slot].1;
        if *count >= max {
            self.poses_cut += 1;
            return;
        }
        *count += 1;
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
                self.slot(d.address);
            }
        }
        for s in &self.samples {
            let d = &mut self.devices[s.device as usize];
            d.last_sample = Some(*s);
            d.last_seen_s = Some(
                d.last_seen_s
                    .map_or(s.host_time_s, |t| t.max(s.host_time_s)),
            );
        }
        for p in &self.poses {
            self.devices[p.device as usize].last_pose = Some(p.pose);
        }
        let devices = self
            .devices
            .iter_mut()
            .enumerate()
            .map(|(slot, d)| {
                let st = streams.get(&d.stream);
                let stats = st.and_then(|s| s.pipeline.device(d.address));
                let packets = stats.map_or(0, |s| s.imu_packets + s.aux_packets + s.info_packets);
                let packets_per_s = d
                    .previous
                    .filter(|&(_, t)| now > t)
                    .map(|(p, t)| packets.saturating_sub(p) as f64 / (now - t));
                d.previous = Some((packets, now));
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
                    samples_in_update: self.counts[slot].0,
                    samples_cut: self.cut[slot],
                }
            })
            .collect();
        // The next batch is about as large as this one: one allocation each, not a growth.
        let (n, m) = (self.samples.len(), self.poses.len());
        let samples = std::mem::replace(&mut self.samples, Vec::with_capacity(n + n / 4));
        let poses = std::mem::replace(&mut self.poses, Vec::with_capacity(m + m / 4));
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
        self.counts.fill((0, 0));
        self.cut.fill(0);
        self.samples_cut = 0;
        self.poses_cut = 0;
    }
}
