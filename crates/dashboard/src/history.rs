//! What the dashboard keeps of a device to plot it: bounded rings of its samples, readings and
//! poses, as the tap delivered them (values in f32: they are only drawn).

use daemon::{DeviceState, TapPose, TapSample};

use crate::ring::{Ring, Timed};

/// Longest plot window, s: what a device's sample ring holds.
pub const MAX_WINDOW_S: f64 = 60.0;
/// Readings kept (magnetometer, temperatures: one per tap update, 25 a second): 2 min.
pub const AUX_KEPT: usize = 3_000;
/// Poses kept for the trajectory (17 min at the default 64 poses a second).
pub const POSES_KEPT: usize = 65_536;
/// Stance onsets (footsteps) kept for the trajectory's markers.
pub const STEPS_KEPT: usize = 8_192;

/// One IMU sample as drawn: host receive time (s), specific force (m/s²), angular rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuPoint {
    /// Host time, s on the daemon's clock.
    pub t: f64,
    /// Specific force, m/s².
    pub accel: [f32; 3],
    /// Angular rate, rad/s.
    pub gyro: [f32; 3],
}

impl Timed for ImuPoint {
    fn t(&self) -> f64 {
        self.t
    }
}

/// One magnetometer/temperature reading (NaN: none yet).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AuxPoint {
    /// Host time of the device's last reading, s.
    pub t: f64,
    /// Magnetic field, µT.
    pub mag_ut: [f32; 3],
    /// CC430 diode temperature, °C.
    pub temp_mcu_c: f32,
    /// ITG3200 die temperature, °C.
    pub temp_gyro_c: f32,
}

impl Timed for AuxPoint {
    fn t(&self) -> f64 {
        self.t
    }
}

/// One kept pose, seen from above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Device time of the pose, s.
    pub t: f64,
    /// East, m.
    pub x: f64,
    /// North, m.
    pub y: f64,
}

impl Timed for TrackPoint {
    fn t(&self) -> f64 {
        self.t
    }
}

/// A device's plotted history.
#[derive(Debug, Clone)]
pub struct DeviceHistory {
    /// Its samples over the longest window.
    pub imu: Ring<ImuPoint>,
    /// Its readings.
    pub aux: Ring<AuxPoint>,
    /// Its kept poses.
    pub track: Ring<TrackPoint>,
    /// Where it stood still (stance onsets).
    pub steps: Ring<TrackPoint>,
    /// Horizontal path over the poses received, m.
    pub path_xy_m: f64,
    last_pose: Option<(f64, f64, bool)>,
    epoch: u64,
}

/// A new value for every history made or cleared, so that what is drawn from one knows when to
/// start over.
fn next_epoch() -> u64 {
    static EPOCH: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    EPOCH.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl DeviceHistory {
    /// An empty history for a device sampling at `rate_hz`.
    pub fn new(rate_hz: f64) -> Self {
        let rate = if rate_hz.is_finite() {
            rate_hz.clamp(1.0, 4000.0)
        } else {
            640.0
        };
        Self {
            imu: Ring::new((MAX_WINDOW_S * rate).ceil() as usize),
            aux: Ring::new(AUX_KEPT),
            track: Ring::new(POSES_KEPT),
            steps: Ring::new(STEPS_KEPT),
            path_xy_m: 0.0,
            last_pose: None,
            epoch: next_epoch(),
        }
    }

    /// Changes whenever the samples are dropped (or the history is new): caches of what was
    /// drawn from it start over.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// Adds a sample (ignored if it goes back in time: the rings stay sorted).
    pub fn sample(&mut self, s: &TapSample) {
        if self.imu.last().is_some_and(|l| s.host_time_s < l.t) {
            return;
        }
        let f = |v: [f64; 3]| v.map(|x| x as f32);
        self.imu.push(ImuPoint {
            t: s.host_time_s,
            accel: f(s.accel_mps2),
            gyro: f(s.gyro_radps),
        });
    }

    /// Adds the device's last reading as the update shows it, if it is newer than the last kept.
    pub fn reading(&mut self, d: &DeviceState) {
        let Some(t) = d.last_seen_s else {
            return;
        };
        if self.aux.last().is_some_and(|l| t <= l.t) {
            return;
        }
        if d.mag_ut.is_none() && d.temp_mcu_c.is_none() && d.temp_gyro_c.is_none() {
            return;
        }
        let nan = |v: Option<f64>| v.map_or(f32::NAN, |x| x as f32);
        self.aux.push(AuxPoint {
            t,
            mag_ut: d.mag_ut.map_or([f32::NAN; 3], |m| m.map(|x| x as f32)),
            temp_mcu_c: nan(d.temp_mcu_c),
            temp_gyro_c: nan(d.temp_gyro_c),
        });
    }

    /// Adds a kept pose: its position from above, a step marker where a stance starts.
    pub fn pose(&mut self, p: &TapPose) {
        let (x, y, stance) = (p.pose.pos.x, p.pose.pos.y, p.pose.stance);
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let point = TrackPoint { t: p.pose.t, x, y };
        if let Some((lx, ly, was_stance)) = self.last_pose {
            self.path_xy_m += (x - lx).hypot(y - ly);
            if stance && !was_stance {
                self.steps.push(point);
            }
        }
        self.last_pose = Some((x, y, stance));
        self.track.push(point);
    }

    /// Drops the samples, readings and poses (the path length too).
    pub fn clear(&mut self) {
        self.imu.clear();
        self.aux.clear();
        self.track.clear();
        self.steps.clear();
        self.path_xy_m = 0.0;
        self.last_pose = None;
        self.epoch = next_epoch();
    }
}
