//! Replaying a recording (`--open REC.mcap`) with a time slider: play, pause, scrub, speed.
//!
//! The recording is read once by the offline library ([`offline::input::read`]: the same
//! receive path as the live daemon, any format it reads), and handed to the dashboard's state
//! as tap updates of one device, so that every view shows a replay as it shows a live run.
//! Moving the playback head forward hands over the samples it passed; moving it back, or
//! further than the longest plot window, refills the plots from the window before the head.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Result, bail};
use daemon::{DeviceState, TapSample, TapUpdate};
use offline::input::{self, InputOptions};
use recording::columns;

use crate::history::MAX_WINDOW_S;

/// Playback speeds offered, × real time.
pub const SPEEDS: [f64; 8] = [0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 10.0, 30.0];

/// A recording being replayed.
#[derive(Debug)]
pub struct Replay {
    /// The file.
    pub path: PathBuf,
    label: Arc<str>,
    address: u8,
    rate_hz: f64,
    /// Device time of each sample, s.
    t: Vec<f64>,
    accel: Vec<[f64; 3]>,
    gyro: Vec<[f64; 3]>,
    /// Magnetic field, µT (NaN between readings).
    mag: Option<Vec<[f64; 3]>>,
    temp_mcu: Option<Vec<f64>>,
    temp_gyro: Option<Vec<f64>>,
    /// Playback head, s since the first sample.
    position_s: f64,
    /// Playback speed, × real time.
    pub speed: f64,
    /// Whether the head moves with time.
    pub playing: bool,
    /// Samples before this index were handed over since the last refill.
    fed: usize,
    /// The plots must be refilled (the head went back or jumped).
    refill: bool,
    seq: u64,
    /// Problems of a damaged file (its readable part is replayed).
    pub warnings: Vec<String>,
}

fn triples(rec: &recording::Recording, names: [&str; 3]) -> Option<Vec<[f64; 3]>> {
    let [x, y, z] = names.map(|n| rec.column(n));
    let (x, y, z) = (x?, y?, z?);
    Some((0..x.len()).map(|i| [x[i], y[i], z[i]]).collect())
}

impl Replay {
    /// Reads `path` (MCAP, raw `.bin` or CSV) for device `device` (needed when it holds
    /// several), paused at its start.
    pub fn open(path: &Path, device: Option<u8>) -> Result<Self> {
        let mut warnings = Vec::new();
        let opts = InputOptions {
            device,
            ..InputOptions::default()
        };
        let rec = input::read(path, &opts, &mut |n| warnings.push(n.to_string()))?;
        let (Some(t), Some(accel), Some(gyro)) = (
            rec.column(columns::T),
            triples(&rec, columns::ACCEL),
            triples(&rec, columns::GYRO),
        ) else {
            bail!(
                "{}: a replay needs the columns t, ax, ay, az, gx, gy, gz",
                path.display()
            );
        };
        if t.is_empty() || t.iter().any(|x| !x.is_finite()) {
            bail!(
                "{}: the time column is empty or not finite: nothing to replay",
                path.display()
            );
        }
        if t.windows(2).any(|w| w[1] < w[0]) {
            bail!(
                "{}: the time column goes backwards; a replay needs it in order",
                path.display()
            );
        }
        let address = rec
            .meta("device")
            .and_then(|d| d.parse().ok())
            .or(device)
            .unwrap_or(0);
        let rate_hz = rec.rate_hz().unwrap_or(640.0);
        Ok(Self {
            label: Arc::from(format!("file:{}", path.display())),
            path: path.to_path_buf(),
            address,
            rate_hz,
            t: t.to_vec(),
            accel,
            gyro,
            mag: triples(&rec, columns::MAG),
            temp_mcu: rec.column(columns::TEMP).map(<[f64]>::to_vec),
            temp_gyro: rec.column(columns::TEMP_GYRO).map(<[f64]>::to_vec),
            position_s: 0.0,
            speed: 1.0,
            playing: false,
            fed: 0,
            refill: true,
            seq: 0,
            warnings,
        })
    }

    /// The recording's length, s (first to last sample).
    pub fn duration_s(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }

    /// Samples in the recording.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether it holds no samples (never: [`Replay::open`] refuses that).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The playback head, s since the first sample.
    pub fn position_s(&self) -> f64 {
        self.position_s
    }

    /// Device time of the first sample, s (the plots' time axis is the device's).
    pub fn start_s(&self) -> f64 {
        self.t[0]
    }

    /// Moves the head to `position_s` (clamped to the recording).
    pub fn seek(&mut self, position_s: f64) {
        let p = if position_s.is_finite() {
            position_s.clamp(0.0, self.duration_s())
        } else {
            0.0
        };
        if p < self.position_s || p - self.position_s > MAX_WINDOW_S {
            self.refill = true;
        }
        self.position_s = p;
    }

    /// Advances the head by `elapsed` real time at the speed, when playing; stops at the end.
    pub fn advance(&mut self, elapsed: Duration) {
        if !self.playing {
            return;
        }
        let p = self.position_s + elapsed.as_secs_f64() * self.speed;
        self.seek(p);
        if self.position_s >= self.duration_s() {
            self.playing = false;
        }
    }

    /// Starts or pauses playback; playing from the end starts again at the beginning.
    pub fn toggle_playing(&mut self) {
        if !self.playing && self.position_s >= self.duration_s() {
            self.seek(0.0);
        }
        self.playing = !self.playing;
    }

    /// What the views have not seen yet up to the head, as a tap update, and whether the plots
    /// must be cleared first (`None`: nothing new).
    pub fn take_update(&mut self) -> Option<(Arc<TapUpdate>, bool)> {
        let head = self.t[0] + self.position_s;
        let end = self.t.partition_point(|&t| t <= head);
        let refill = std::mem::take(&mut self.refill) || end < self.fed;
        let start = if refill {
            self.t
                .partition_point(|&t| t < head - MAX_WINDOW_S)
                .min(end)
        } else {
            self.fed
        };
        if !refill && start == end && self.seq > 0 {
            return None;
        }
        self.fed = end;
        let samples: Vec<TapSample> = (start..end)
            .map(|i| TapSample {
                device: 0,
                index: i as u64,
                t_s: self.t[i],
                host_time_s: self.t[i],
                accel_mps2: self.accel[i],
                gyro_radps: self.gyro[i],
            })
            .collect();
        let last_valid = |col: &Option<Vec<f64>>| {
            let c = col.as_ref()?;
            c[..end].iter().rev().find(|v| v.is_finite()).copied()
        };
        let mag_ut = self.mag.as_ref().and_then(|m| {
            m[..end]
                .iter()
                .rev()
                .find(|v| v.iter().all(|x| x.is_finite()))
                .copied()
        });
        let last = samples.last().copied();
        let device = DeviceState {
            receiver: 0,
            stream_label: self.label.clone(),
            address: self.address,
            sample_rate_hz: self.rate_hz,
            samples: end as u64,
            // Counted by the replayed samples: the recording's packets are not re-counted.
            packets: end as u64,
            packets_per_s: None,
            packets_lost: 0,
            samples_missing: 0,
            gaps: 0,
            receiver_crc_rejected: None,
            rssi_dbm: None,
            lqi: None,
            drift_ppm: None,
            temp_mcu_c: last_valid(&self.temp_mcu),
            temp_gyro_c: last_valid(&self.temp_gyro),
            mag_ut,
            last_sample: end.checked_sub(1).map(|i| TapSample {
                device: 0,
                index: i as u64,
                t_s: self.t[i],
                host_time_s: self.t[i],
                accel_mps2: self.accel[i],
                gyro_radps: self.gyro[i],
            }),
            last_pose: None,
            calibrated: false,
            tracking: false,
            last_seen_s: last.map(|s| s.host_time_s),
            samples_in_update: u32::try_from(samples.len()).unwrap_or(u32::MAX),
            samples_cut: 0,
        };
        let update = TapUpdate {
            seq: self.seq,
            host_time_s: head,
            last: false,
            devices: vec![device],
            samples,
            poses: Vec::new(),
            samples_cut: 0,
            poses_cut: 0,
        };
        self.seq += 1;
        Some((Arc::new(update), refill))
    }
}
