//! Synthetic tap updates: a fleet of devices streaming without a daemon, for the tests and the
//! frame-time benchmark (what the UI does with them is what it does with a daemon's).

use std::sync::Arc;

use daemon::{DeviceState, TapPose, TapSample, TapUpdate};
use ekf::NavState;
use nalgebra::{UnitQuaternion, Vector3};

/// A fleet of `devices` devices sampling at `rate_hz`, published every `interval_s`.
#[derive(Debug, Clone)]
pub struct Fleet {
    /// Devices.
    pub devices: u32,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Time between updates, s.
    pub interval_s: f64,
    /// Every k-th sample has a pose (0: no tracking).
    pub pose_every: u32,
    /// Devices per receiver.
    pub per_receiver: u32,
    seq: u64,
    t: f64,
    index: u64,
    packets: Vec<u64>,
    /// Devices that stopped sending (their counters freeze).
    pub silent: Vec<bool>,
}

impl Fleet {
    /// A fleet at the tap's default interval (0.04 s), tracked at every 10th sample.
    pub fn new(devices: u32, rate_hz: f64) -> Self {
        Self {
            devices,
            rate_hz,
            interval_s: 0.04,
            pose_every: 10,
            per_receiver: 200,
            seq: 0,
            t: 0.0,
            index: 0,
            packets: vec![0; devices as usize],
            silent: vec![false; devices as usize],
        }
    }

    /// The next update: every device's samples over one interval (a walk-like motion), its
    /// poses, its state.
    pub fn next_update(&mut self) -> Arc<TapUpdate> {
        let per_update = (self.rate_hz * self.interval_s).round() as u64;
        let dt = 1.0 / self.rate_hz;
        let mut samples = Vec::with_capacity((per_update * u64::from(self.devices)) as usize);
        let mut poses = Vec::new();
        for k in 0..per_update {
            let index = self.index + k;
            let t = index as f64 * dt;
            for d in 0..self.devices {
                if self.silent[d as usize] {
                    continue;
                }
                let ph = t * 6.0 + f64::from(d) * 0.37;
                samples.push(TapSample {
                    device: d,
                    index,
                    t_s: t,
                    host_time_s: t,
                    accel_mps2: [
                        3.0 * ph.sin(),
                        1.5 * (2.0 * ph).cos(),
                        9.81 + 4.0 * ph.sin().powi(3),
                    ],
                    gyro_radps: [0.5 * ph.cos(), 2.0 * ph.sin(), 0.2 * (0.5 * ph).sin()],
                });
                if self.pose_every > 0 && index.is_multiple_of(u64::from(self.pose_every)) {
                    let r = 5.0 + f64::from(d);
                    let a = t * 0.2;
                    poses.push(TapPose {
                        device: d,
                        pose: NavState {
                            t,
                            pos: Vector3::new(r * a.cos(), r * a.sin(), 0.0),
                            vel: Vector3::zeros(),
                            q_nb: UnitQuaternion::from_euler_angles(0.1 * ph.sin(), 0.2, a),
                            stance: ph.sin() > 0.3,
                        },
                    });
                }
            }
        }
        self.index += per_update;
        self.t = self.index as f64 * dt;
        let packets_per_update = per_update.div_ceil(4);
        let devices = (0..self.devices)
            .map(|d| {
                let i = d as usize;
                if !self.silent[i] {
                    self.packets[i] += packets_per_update;
                }
                let last = samples.iter().rev().find(|s| s.device == d).copied();
                DeviceState {
                    receiver: d / self.per_receiver.max(1),
                    stream_label: Arc::from(format!(
                        "sim:fleet,receiver={}",
                        d / self.per_receiver.max(1)
                    )),
                    address: (d % 256) as u8,
                    sample_rate_hz: self.rate_hz,
                    samples: self.packets[i] * 4,
                    packets: self.packets[i],
                    packets_per_s: Some(packets_per_update as f64 / self.interval_s),
                    packets_lost: self.packets[i] / (50 + u64::from(d % 7)),
                    samples_missing: 0,
                    gaps: 0,
                    receiver_crc_rejected: Some(self.packets[i] / 400),
                    rssi_dbm: Some(-60.0 - f64::from(d % 30)),
                    lqi: Some((d % 40) as u8),
                    drift_ppm: Some(f64::from(d % 11) - 5.0),
                    temp_mcu_c: Some(24.0 + f64::from(d % 5) + 0.01 * self.t),
                    temp_gyro_c: Some(30.0 + 0.02 * self.t),
                    mag_ut: Some([
                        20.0 * (self.t * 0.2).cos(),
                        20.0 * (self.t * 0.2).sin(),
                        -40.0,
                    ]),
                    last_sample: last,
                    last_pose: poses.iter().rev().find(|p| p.device == d).map(|p| p.pose),
                    calibrated: false,
                    tracking: self.pose_every > 0,
                    last_seen_s: last.map(|s| s.host_time_s),
                    samples_in_update: per_update as u32,
                    samples_cut: 0,
                }
            })
            .collect();
        let u = TapUpdate {
            seq: self.seq,
            host_time_s: self.t,
            last: false,
            devices,
            samples,
            poses,
            samples_cut: 0,
            poses_cut: 0,
        };
        self.seq += 1;
        Arc::new(u)
    }
}
