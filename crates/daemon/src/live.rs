//! Live per-device processing inside the daemon: the calibration applied to every sample and the
//! ZUPT tracker run on the corrected samples, with the latency from frame arrival to pose.

use anyhow::Result;
use calib::file::CalibrationFile;
use ekf::track::{OnlineTracker, PoseOut, TrackConfig};
use pipeline::{AuxSample, ImuSample};

use super::correct::Corrector;

/// What the daemon does with each device's samples besides recording them.
#[derive(Debug, Clone, Default)]
pub struct LiveOptions {
    /// Calibration applied to every sample (and to the tracker's input).
    pub calibration: Option<CalibrationFile>,
    /// Run the tracker with this configuration.
    pub track: Option<TrackConfig>,
    /// Record every k-th pose on `/imu/<addr>/pose` (1 = every sample). The full-rate
    /// trajectory can always be recomputed from the raw channel with `track`.
    pub pose_every: u32,
    /// Keep every `pose_every`-th pose in memory (for a trajectory CSV at the end). Off, only
    /// the path length and the last pose are kept: with a thousand devices the kept
    /// trajectories grew in step, and their simultaneous reallocations stalled the
    /// processing thread for tens of milliseconds.
    pub keep_trajectory: bool,
}

/// Trajectory points kept per device for the end-of-run summary and CSV (at the pose
/// recording rate): 4 h at 64 Hz.
pub const MAX_KEPT_POSES: usize = 4 * 3600 * 64;

/// Latency histogram range: 1 µs … 60 s.
const LATENCY_MAX_US: u64 = 60_000_000;

/// Frame-arrival → pose latency, µs, and the poses counted.
pub struct Latency {
    // `None` only if the histogram could not be built (it cannot with these constant bounds).
    hist: Option<hdrhistogram::Histogram<u64>>,
}

impl Default for Latency {
    fn default() -> Self {
        Self {
            // 3 significant digits over 1 µs … 60 s: a fixed ~200 KiB, whatever the run length.
            hist: hdrhistogram::Histogram::new_with_bounds(1, LATENCY_MAX_US, 3).ok(),
        }
    }
}

impl Latency {
    /// Adds `count` equal latencies of `seconds` s.
    pub fn record_n(&mut self, seconds: f64, count: u64) {
        let us = (seconds.max(0.0) * 1e6).round() as u64;
        if let Some(h) = self.hist.as_mut() {
            h.saturating_record_n(us.clamp(1, LATENCY_MAX_US), count);
        }
    }

    /// Number of latencies recorded.
    pub fn count(&self) -> u64 {
        self.hist.as_ref().map_or(0, |h| h.len())
    }

    /// The `q` quantile (0–1), s; `None` when nothing was recorded.
    pub fn quantile_s(&self, q: f64) -> Option<f64> {
        let h = self.hist.as_ref().filter(|h| !h.is_empty())?;
        Some(h.value_at_quantile(q) as f64 * 1e-6)
    }

    /// The largest latency, s.
    pub fn max_s(&self) -> Option<f64> {
        let h = self.hist.as_ref().filter(|h| !h.is_empty())?;
        Some(h.max() as f64 * 1e-6)
    }
}

/// One device's live state.
pub struct DeviceLive {
    /// The calibration's corrector, if a calibration is applied.
    pub corrector: Option<Corrector>,
    /// The tracker, if tracking.
    pub tracker: Option<OnlineTracker>,
    /// Poses produced.
    pub poses: u64,
    /// Every `pose_every`-th pose, for the CSV (at most [`MAX_KEPT_POSES`]), if kept.
    pub trajectory: Vec<PoseOut>,
    /// Horizontal path length over the `pose_every`-th poses, m.
    pub path_xy_m: f64,
    /// The last `pose_every`-th pose.
    pub last_pose: Option<PoseOut>,
    keep_trajectory: bool,
    /// Samples the tracker refused (non-finite, time going back), with the last reason.
    pub tracker_rejected: u64,
    /// The last reason the tracker refused a sample.
    pub last_rejection: Option<String>,
    last_mag: Option<[f64; 3]>,
    pose_every: u64,
    /// Sample rate the tracker was built for, Hz.
    pub rate_hz: f64,
}

impl DeviceLive {
    /// A device's state under `opts` at the nominal `rate_hz`.
    pub fn new(opts: &LiveOptions, rate_hz: f64) -> Result<Self> {
        let corrector = opts.calibration.as_ref().map(Corrector::new).transpose()?;
        let tracker = match &opts.track {
            Some(cfg) => Some(OnlineTracker::new(cfg, rate_hz)?),
            None => None,
        };
        Ok(Self {
            corrector,
            tracker,
            poses: 0,
            trajectory: Vec::new(),
            path_xy_m: 0.0,
            last_pose: None,
            keep_trajectory: opts.keep_trajectory,
            tracker_rejected: 0,
            last_rejection: None,
            last_mag: None,
            pose_every: u64::from(opts.pose_every.max(1)),
            rate_hz,
        })
    }

    /// The device announced its sample rate (INFO packet). A tracker built for another rate is
    /// rebuilt if it has produced nothing yet; returns a notice when it had already started.
    pub fn set_rate(&mut self, opts: &LiveOptions, rate_hz: f64) -> Result<Option<String>> {
        if (rate_hz - self.rate_hz).abs() < 1e-9 || self.tracker.is_none() {
            return Ok(None);
        }
        let old = self.rate_hz;
        self.rate_hz = rate_hz;
        let started = self.tracker.as_ref().is_some_and(|t| t.samples_in() > 0);
        if let Some(cfg) = &opts.track {
            self.tracker = Some(OnlineTracker::new(cfg, rate_hz)?);
            self.poses = 0;
            self.trajectory.clear();
            self.path_xy_m = 0.0;
            self.last_pose = None;
        }
        Ok(started.then(|| {
            format!(
                "the device runs at {rate_hz} Hz, not the assumed {old} Hz: its tracker restarted"
            )
        }))
    }

    /// Takes an auxiliary reading: the temperature for the drift model, the field for the
    /// tracker's next sample.
    pub fn aux(&mut self, a: &AuxSample) {
        if let (Some(c), Some(t)) = (self.corrector.as_mut(), a.temp_mcu_c) {
            c.set_temperature(t);
        }
        self.last_mag = a
            .mag_ut
            .map(|m| self.corrector.as_ref().map_or(m, |c| c.mag(m)));
    }

    /// Corrects one sample and runs the tracker on it; returns the corrected sample and the
    /// pose that came out (delayed by the detector's look-ahead), with whether it is one of
    /// the recorded (every `pose_every`-th) poses.
    pub fn imu(&mut self, s: &ImuSample) -> ([f64; 3], [f64; 3], Option<(PoseOut, bool)>) {
        let (a, g) = match self.corrector.as_mut() {
            Some(c) => c.imu(s.accel_mps2, s.gyro_radps),
            None => (s.accel_mps2, s.gyro_radps),
        };
        let Some(trk) = self.tracker.as_mut() else {
            return (a, g, None);
        };
        match trk.push(s.t_s, a, g, self.last_mag.take()) {
            Ok(Some(p)) => (a, g, Some(self.take_pose(p))),
            Ok(None) => (a, g, None),
            Err(e) => {
                self.tracker_rejected += 1;
                self.last_rejection = Some(e.to_string());
                (a, g, None)
            }
        }
    }

    fn take_pose(&mut self, p: PoseOut) -> (PoseOut, bool) {
        let keep = self.poses.is_multiple_of(self.pose_every);
        self.poses += 1;
        if keep {
            if let Some(last) = &self.last_pose {
                self.path_xy_m += (p.pos - last.pos).xy().norm();
            }
            self.last_pose = Some(p);
            if self.keep_trajectory && self.trajectory.len() < MAX_KEPT_POSES {
                self.trajectory.push(p);
            }
        }
        (p, keep)
    }

    /// End of the stream: the poses still held back by the detector's look-ahead.
    pub fn finish(&mut self) -> Vec<(PoseOut, bool)> {
        let mut out = Vec::new();
        while let Some(Ok(Some(p))) = self.tracker.as_mut().map(OnlineTracker::finish) {
            out.push(self.take_pose(p));
        }
        out
    }
}

/// Key of a device's live state: (stream, radio address).
pub type LiveKey = (super::feed::StreamId, u8);

/// The live states of all devices, iterated in key order.
///
/// Looked up per sample through a table per stream indexed by device address: one small hot
/// table instead of a B-tree walk whose nodes, at a thousand devices, have left the cache
/// between two packets of the same device.
#[derive(Default)]
pub struct LiveDevices {
    index: std::collections::BTreeMap<LiveKey, usize>,
    states: Vec<DeviceLive>,
    /// Per stream: the index into `states` of each address ([`NO_STATE`] if none yet).
    slots: Vec<(super::feed::StreamId, Box<[u32; 256]>)>,
}

const NO_STATE: u32 = u32::MAX;

impl LiveDevices {
    fn slot(&self, key: &LiveKey) -> Option<usize> {
        let (_, table) = self.slots.iter().find(|(s, _)| *s == key.0)?;
        let i = table[usize::from(key.1)];
        (i != NO_STATE).then_some(i as usize)
    }

    /// The state of `key`, created by `make` on first use.
    pub fn get_or_try_insert(
        &mut self,
        key: LiveKey,
        make: impl FnOnce() -> Result<DeviceLive>,
    ) -> Result<&mut DeviceLive> {
        let i = match self.slot(&key) {
            Some(i) => i,
            None => {
                let i = self.states.len();
                let slot = u32::try_from(i)
                    .ok()
                    .filter(|&s| s != NO_STATE)
                    .ok_or_else(|| anyhow::anyhow!("too many devices"))?;
                self.states.push(make()?);
                self.index.insert(key, i);
                let p = match self.slots.iter().position(|(s, _)| *s == key.0) {
                    Some(p) => p,
                    None => {
                        self.slots.push((key.0, Box::new([NO_STATE; 256])));
                        self.slots.len() - 1
                    }
                };
                self.slots[p].1[usize::from(key.1)] = slot;
                i
            }
        };
        Ok(&mut self.states[i])
    }

    /// The state of `key`, if it exists.
    pub fn get_mut(&mut self, key: &LiveKey) -> Option<&mut DeviceLive> {
        let i = self.slot(key)?;
        self.states.get_mut(i)
    }

    /// Prefetch hints for the device whose samples come next (`next`) and the one after
    /// (`after`): see [`ekf::track::OnlineTracker::prefetch`]. No effect on any result.
    pub fn prefetch(&self, next: Option<&LiveKey>, after: Option<&LiveKey>) {
        let tracker = |k: Option<&LiveKey>| {
            k.and_then(|k| self.slot(k))
                .and_then(|i| self.states.get(i))
                .and_then(|d| d.tracker.as_ref())
        };
        if let Some(t) = tracker(after) {
            t.prefetch_head();
        }
        if let Some(t) = tracker(next) {
            t.prefetch();
        }
    }

    /// Whether no device has live state.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The keys, in order.
    pub fn keys(&self) -> impl Iterator<Item = LiveKey> + '_ {
        self.index.keys().copied()
    }

    /// The states, in key order.
    pub fn values(&self) -> impl Iterator<Item = &DeviceLive> + '_ {
        self.index.values().map(|&i| &self.states[i])
    }

    /// (key, state) pairs, in key order.
    pub fn iter(&self) -> impl Iterator<Item = (&LiveKey, &DeviceLive)> + '_ {
        self.index.iter().map(|(k, &i)| (k, &self.states[i]))
    }
}

impl<'a> IntoIterator for &'a LiveDevices {
    type Item = (&'a LiveKey, &'a DeviceLive);
    type IntoIter = Box<dyn Iterator<Item = Self::Item> + 'a>;

    fn into_iter(self) -> Self::IntoIter {
        Box::new(self.iter())
    }
}
