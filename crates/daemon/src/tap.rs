//! The live tap: what the daemon sees, for any number of subscribers (a dashboard, Python, a
//! network publisher), without slowing the daemon or its recording.
//!
//! The processing thread collects the decoded samples and kept poses of every device into one
//! batch and publishes it every [`TapOptions::interval_s`] of host time as one [`TapUpdate`]
//! shared by all subscribers (an `Arc`, never copied per subscriber). Each subscriber has its own
//! bounded queue; an update its queue cannot take is dropped for that subscriber only and
//! counted in [`Subscription::lost`], so a stalled subscriber costs nothing but its own updates.
//! Without subscribers the daemon only checks an atomic counter once per input and collects
//! nothing. A batch holds at most [`TapOptions::max_samples_per_device`] samples (and as many
//! poses) per device; what did not fit is counted in the update and the run's summary.
//!
//! A [`Tap`] belongs to one daemon run: made with the configuration (or taken from
//! [`Daemon::tap`](crate::Daemon::tap)), subscribed to before the first byte or while it runs,
//! and closed when the run ends, after its last update ([`TapUpdate::last`]).

pub(crate) mod collect;

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TryRecvError, TrySendError};
use ekf::NavState;

/// Updates a subscriber's queue holds unless it asks for another length: 0.32 s at the default
/// interval.
pub const DEFAULT_QUEUE_LEN: usize = 8;

/// How the tap batches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapOptions {
    /// Host time between two updates, s (default 0.04: 25 updates a second). An update is
    /// published after the input that ends the interval, so with sparse input they come later.
    pub interval_s: f64,
    /// Most samples, and most poses, one update carries per device (default 128: 0.2 s at
    /// 640 Hz, five intervals' worth); a device's samples beyond it are cut and counted. With
    /// the queue length it bounds what a stalled subscriber holds: at most
    /// `queue_len × devices × max_samples_per_device` samples of 80 bytes (10 MB per queued
    /// update at a thousand devices; about 2 MB at their usual rate, 26 samples per interval).
    pub max_samples_per_device: u32,
}

impl Default for TapOptions {
    fn default() -> Self {
        Self {
            interval_s: 0.04,
            max_samples_per_device: 128,
        }
    }
}

/// What the tap published over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TapStats {
    /// Updates published (to however many subscribers were attached).
    pub updates: u64,
    /// Samples published.
    pub samples: u64,
    /// Poses published.
    pub poses: u64,
    /// Samples cut from updates for the per-device bound.
    pub samples_cut: u64,
    /// Poses cut for the same reason.
    pub poses_cut: u64,
}

/// One decoded IMU sample as the live pipeline uses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapSample {
    /// The device: an index into [`TapUpdate::devices`] (the same device keeps its index for
    /// the whole run).
    pub device: u32,
    /// Unwrapped sample index.
    pub index: u64,
    /// Device time, s.
    pub t_s: f64,
    /// Host receive time of its bytes, s on the daemon's clock (for a replay, the recorded
    /// time; for a simulation, the simulated time).
    pub host_time_s: f64,
    /// Specific force, m/s², sensor frame: calibrated when a calibration is loaded, else at the
    /// nominal datasheet scale.
    pub accel_mps2: [f64; 3],
    /// Angular rate, rad/s, sensor frame, calibrated like `accel_mps2`.
    pub gyro_radps: [f64; 3],
}

/// One pose of a device's live tracker (only the kept ones: every `pose_every`-th).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapPose {
    /// The device: an index into [`TapUpdate::devices`].
    pub device: u32,
    /// The state (time s, position m, velocity m/s, attitude, stance), delayed by the stance
    /// detector's look-ahead.
    pub pose: NavState,
}

/// One device as the daemon sees it at an update. Counters are totals since the start.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceState {
    /// Receiver number (what the recording and output files call it).
    pub receiver: u32,
    /// Where the receiver's bytes come from (`serial:/dev/ttyACM0`, `tcp 127.0.0.1:50312`, …).
    pub stream_label: Arc<str>,
    /// Radio address.
    pub address: u8,
    /// Sample rate in use, Hz (from INFO, else the nominal 640).
    pub sample_rate_hz: f64,
    /// IMU samples delivered.
    pub samples: u64,
    /// Radio packets accepted (IMU, AUX, INFO).
    pub packets: u64,
    /// Packets accepted per second of device time (lost ones lower it), over the last
    /// completed second of the device's time line (`None` during its first second).
    pub packets_per_s: Option<f64>,
    /// Packets missing from the sequence numbers.
    pub packets_lost: u64,
    /// Samples missing from the time line (kept as gaps).
    pub samples_missing: u64,
    /// Number of gaps.
    pub gaps: u64,
    /// Radio packets the device's receiver rejected for a bad CRC (the receiver's own counter,
    /// shared by all devices on it; `None` before its first status frame).
    pub receiver_crc_rejected: Option<u64>,
    /// RSSI of the last packet, dBm.
    pub rssi_dbm: Option<f64>,
    /// Link quality indicator of the last packet (CC1101 LQI, 0–127, lower is better).
    pub lqi: Option<u8>,
    /// Device clock error against the receiver's, ppm (positive = device fast).
    pub drift_ppm: Option<f64>,
    /// Last CC430 diode temperature, °C.
    pub temp_mcu_c: Option<f64>,
    /// Last ITG3200 die temperature, °C.
    pub temp_gyro_c: Option<f64>,
    /// Last magnetic field, µT (calibrated when the calibration has a magnetometer section).
    pub mag_ut: Option<[f64; 3]>,
    /// The last sample seen while subscribed (calibrated when `calibrated`).
    pub last_sample: Option<TapSample>,
    /// The last kept pose seen while subscribed.
    pub last_pose: Option<NavState>,
    /// Whether its samples are calibrated.
    pub calibrated: bool,
    /// Whether it is tracked.
    pub tracking: bool,
    /// Host time of its last sample or reading seen while subscribed, s on the daemon's clock.
    pub last_seen_s: Option<f64>,
    /// Its samples in this update.
    pub samples_in_update: u32,
    /// Its samples cut from this update ([`TapOptions::max_samples_per_device`]).
    pub samples_cut: u32,
}

/// What subscribers receive every interval.
#[derive(Debug, Clone, PartialEq)]
pub struct TapUpdate {
    /// 0, 1, 2, … in order of publication: a subscriber that lost updates sees the jump.
    pub seq: u64,
    /// When it was published, s on the daemon's clock (since the start).
    pub host_time_s: f64,
    /// The run's final update (published when it ends, with the trackers' last poses).
    pub last: bool,
    /// Every device heard so far, indexed by [`TapSample::device`].
    pub devices: Vec<DeviceState>,
    /// The samples decoded since the previous update, in arrival order.
    pub samples: Vec<TapSample>,
    /// The kept poses produced since the previous update, in order.
    pub poses: Vec<TapPose>,
    /// Samples cut from this update (over the per-device bound).
    pub samples_cut: u64,
    /// Poses cut from this update.
    pub poses_cut: u64,
}

impl TapUpdate {
    /// The samples of device `device` (an index into [`TapUpdate::devices`]).
    pub fn samples_of(&self, device: usize) -> impl Iterator<Item = &TapSample> + '_ {
        self.samples
            .iter()
            .filter(move |s| s.device as usize == device)
    }

    /// The poses of device `device`.
    pub fn poses_of(&self, device: usize) -> impl Iterator<Item = &TapPose> + '_ {
        self.poses
            .iter()
            .filter(move |p| p.device as usize == device)
    }
}

/// What a subscriber lost because its queue was full.
#[derive(Debug, Default)]
struct Lost {
    updates: AtomicU64,
    samples: AtomicU64,
    poses: AtomicU64,
}

struct Subscriber {
    id: u64,
    tx: Sender<Arc<TapUpdate>>,
    lost: Arc<Lost>,
}

#[derive(Default)]
struct Subscribers {
    next_id: u64,
    list: Vec<Subscriber>,
    closed: bool,
}

struct Shared {
    /// Subscribers attached: the one thing the processing thread reads per input.
    count: AtomicUsize,
    subscribers: Mutex<Subscribers>,
    options: TapOptions,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Subscribers> {
        // A subscriber list is valid whatever a panicking holder was doing.
        self.subscribers
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }
}

/// The daemon's live tap; cloning gives another handle on the same tap.
#[derive(Clone)]
pub struct Tap {
    shared: Arc<Shared>,
}

impl Default for Tap {
    fn default() -> Self {
        Self::new(TapOptions::default())
    }
}

impl std::fmt::Debug for Tap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tap")
            .field("options", &self.shared.options)
            .field("subscribers", &self.subscribers())
            .finish()
    }
}

impl Tap {
    /// A tap batching as `options` say.
    pub fn new(options: TapOptions) -> Self {
        Self {
            shared: Arc::new(Shared {
                count: AtomicUsize::new(0),
                subscribers: Mutex::new(Subscribers::default()),
                options,
            }),
        }
    }

    /// How it batches.
    pub fn options(&self) -> TapOptions {
        self.shared.options
    }

    /// A new subscriber with a queue of [`DEFAULT_QUEUE_LEN`] updates.
    pub fn subscribe(&self) -> Subscription {
        self.subscribe_with_queue(DEFAULT_QUEUE_LEN)
    }

    /// A new subscriber whose queue holds `queue_len` updates (at least 1). It receives every
    /// update published from now on that its queue has room for. After the run has ended it
    /// receives nothing ([`RecvError::Ended`]).
    pub fn subscribe_with_queue(&self, queue_len: usize) -> Subscription {
        let queue_len = queue_len.max(1);
        let (tx, rx) = crossbeam_channel::bounded(queue_len);
        let lost = Arc::new(Lost::default());
        let mut subs = self.shared.lock();
        let id = subs.next_id;
        subs.next_id += 1;
        if !subs.closed {
            subs.list.push(Subscriber {
                id,
                tx,
                lost: lost.clone(),
            });
            self.shared.count.store(subs.list.len(), Ordering::Relaxed);
        }
        Subscription {
            rx,
            lost,
            shared: self.shared.clone(),
            id,
            queue_len,
        }
    }

    /// Subscribers attached now.
    pub fn subscribers(&self) -> usize {
        self.shared.count.load(Ordering::Relaxed)
    }

    /// Whether anyone listens (the processing thread's one check per input).
    pub(crate) fn active(&self) -> bool {
        self.shared.count.load(Ordering::Relaxed) > 0
    }

    /// Hands `update` to every subscriber whose queue has room, and counts it as lost for the
    /// others. Never waits.
    pub(crate) fn publish(&self, update: TapUpdate) {
        let (samples, poses) = (update.samples.len() as u64, update.poses.len() as u64);
        let update = Arc::new(update);
        let subs = self.shared.lock();
        for s in &subs.list {
            match s.tx.try_send(update.clone()) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => {
                    s.lost.updates.fetch_add(1, Ordering::Relaxed);
                    s.lost.samples.fetch_add(samples, Ordering::Relaxed);
                    s.lost.poses.fetch_add(poses, Ordering::Relaxed);
                }
                // Its Subscription is being dropped and detaches itself.
                Err(TrySendError::Disconnected(_)) => {}
            }
        }
    }

    /// The run has ended: every subscriber's queue is closed behind what it holds.
    pub(crate) fn close(&self) {
        let mut subs = self.shared.lock();
        subs.closed = true;
        subs.list.clear();
        self.shared.count.store(0, Ordering::Relaxed);
    }
}

/// Why nothing was received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecvError {
    /// Nothing is queued (or nothing came within the timeout); the run goes on.
    Empty,
    /// The run has ended and every update this subscriber got was read.
    Ended,
}

impl std::fmt::Display for RecvError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RecvError::Empty => "no tap update queued",
            RecvError::Ended => "the daemon run has ended",
        })
    }
}

impl std::error::Error for RecvError {}

/// One subscriber of the tap. Dropping it detaches it.
pub struct Subscription {
    rx: Receiver<Arc<TapUpdate>>,
    lost: Arc<Lost>,
    shared: Arc<Shared>,
    id: u64,
    queue_len: usize,
}

impl std::fmt::Debug for Subscription {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subscription")
            .field("id", &self.id)
            .field("queued", &self.queued())
            .field("queue_len", &self.queue_len)
            .field("lost", &self.lost())
            .finish()
    }
}

impl Subscription {
    /// Waits for the next update; [`RecvError::Ended`] once the run has ended and all were read.
    pub fn recv(&self) -> Result<Arc<TapUpdate>, RecvError> {
        self.rx.recv().map_err(|_| RecvError::Ended)
    }

    /// Waits at most `timeout` for the next update.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Arc<TapUpdate>, RecvError> {
        self.rx.recv_timeout(timeout).map_err(|e| match e {
            RecvTimeoutError::Timeout => RecvError::Empty,
            RecvTimeoutError::Disconnected => RecvError::Ended,
        })
    }

    /// The next update if one is queued.
    pub fn try_recv(&self) -> Result<Arc<TapUpdate>, RecvError> {
        self.rx.try_recv().map_err(|e| match e {
            TryRecvError::Empty => RecvError::Empty,
            TryRecvError::Disconnected => RecvError::Ended,
        })
    }

    /// Updates as they come, until the run ends.
    pub fn iter(&self) -> impl Iterator<Item = Arc<TapUpdate>> + '_ {
        self.rx.iter()
    }

    /// Updates dropped for this subscriber because its queue was full.
    pub fn lost(&self) -> u64 {
        self.lost.updates.load(Ordering::Relaxed)
    }

    /// Samples in the updates it lost.
    pub fn lost_samples(&self) -> u64 {
        self.lost.samples.load(Ordering::Relaxed)
    }

    /// Poses in the updates it lost.
    pub fn lost_poses(&self) -> u64 {
        self.lost.poses.load(Ordering::Relaxed)
    }

    /// Updates waiting in its queue.
    pub fn queued(&self) -> usize {
        self.rx.len()
    }

    /// Its queue's room, updates.
    pub fn queue_len(&self) -> usize {
        self.queue_len
    }
}

impl Drop for Subscription {
    fn drop(&mut self) {
        let mut subs = self.shared.lock();
        subs.list.retain(|s| s.id != self.id);
        self.shared.count.store(subs.list.len(), Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn update(seq: u64, samples: usize) -> TapUpdate {
        TapUpdate {
            seq,
            host_time_s: seq as f64,
            last: false,
            devices: Vec::new(),
            samples: vec![
                TapSample {
                    device: 0,
                    index: 0,
                    t_s: 0.0,
                    host_time_s: 0.0,
                    accel_mps2: [0.0; 3],
                    gyro_radps: [0.0; 3],
                };
                samples
            ],
            poses: Vec::new(),
            samples_cut: 0,
            poses_cut: 0,
        }
    }

    #[test]
    fn a_full_queue_loses_only_its_own_subscribers_updates() {
        let tap = Tap::default();
        let stalled = tap.subscribe_with_queue(2);
        let active = tap.subscribe_with_queue(2);
        for seq in 0..5 {
            tap.publish(update(seq, 3));
            assert_eq!(active.try_recv().map(|u| u.seq), Ok(seq));
        }
        assert_eq!((active.lost(), active.lost_samples()), (0, 0));
        assert_eq!((stalled.lost(), stalled.lost_samples()), (3, 9));
        assert_eq!(stalled.queued(), 2);
        // The updates it kept are the oldest, shared with the other subscriber, not copied.
        let kept = stalled.try_recv().unwrap();
        assert_eq!(kept.seq, 0);
        tap.close();
        assert_eq!(stalled.try_recv().map(|u| u.seq), Ok(1));
        assert_eq!(stalled.try_recv(), Err(RecvError::Ended));
        assert_eq!(active.recv(), Err(RecvError::Ended));
    }

    #[test]
    fn a_sample_takes_the_80_bytes_the_memory_bound_is_given_in() {
        assert_eq!(std::mem::size_of::<TapSample>(), 80);
    }

    #[test]
    fn a_dropped_subscription_detaches_and_a_closed_tap_takes_none() {
        let tap = Tap::default();
        let a = tap.subscribe();
        let b = tap.subscribe();
        assert!(tap.active());
        drop(a);
        assert_eq!(tap.subscribers(), 1);
        drop(b);
        assert!(!tap.active());
        tap.close();
        let late = tap.subscribe();
        assert!(!tap.active());
        assert_eq!(late.try_recv(), Err(RecvError::Ended));
    }
}
