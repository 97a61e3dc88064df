//! The live calibration wizard: the accelerometer's multi-position calibration and the
//! magnetometer's rotation, captured from one live device and written to a calibration file.
//!
//! While capturing, the wizard keeps the device's samples as the tap delivers them (nominal
//! scale: the daemon must run without a calibration) and tells, as they come, which static poses
//! the calibration's own detector finds in them ([`calib::detect::static_intervals`]), which of
//! the nine parameters the poses so far leave undetermined and how large the norm residual is
//! (the norm fit on the pose means, [`calib::normfit::fit`], with its observability analysis).
//! At the end it fits with the same library function as `basestation calibrate accel|mag`
//! ([`offline::calibrate::accel`], [`offline::calibrate::mag`]) on the samples it collected and
//! updates only that sensor's section of the file ([`offline::calfile`]).

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use calib::accel::AccelOptions;
use calib::detect;
use calib::normfit;
use daemon::TapUpdate;
use offline::calibrate::{self as cal, CalibrateOptions, MagMethod};
use recording::{Recording, columns};

/// Collected seconds between two pose analyses while capturing (the detector reads every
/// sample again).
pub const ANALYSE_EVERY_S: f64 = 1.0;
/// Most accelerometer samples kept: 10 min at 640 Hz (a 12-pose protocol takes about 3).
pub const MAX_ACCEL_SAMPLES: usize = 384_000;
/// Most magnetometer readings kept: 30 min at 10 Hz.
pub const MAX_MAG_READINGS: usize = 18_000;
/// Readings between two live magnetometer fits.
const MAG_FIT_EVERY: usize = 50;

/// What is being captured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Static poses for the accelerometer.
    Accel,
    /// A rotation about all axes for the magnetometer.
    Mag,
}

/// One static pose found so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Mean specific force over the pose, m/s² (nominal scale).
    pub mean_mps2: [f64; 3],
    /// Its length, s.
    pub duration_s: f64,
}

impl Pose {
    /// The direction "up" points to in the sensor frame (unit vector of the mean).
    pub fn up(&self) -> [f64; 3] {
        let [x, y, z] = self.mean_mps2;
        let n = (x * x + y * y + z * z).sqrt().max(f64::MIN_POSITIVE);
        [x / n, y / n, z / n]
    }
}

/// The accelerometer capture as analysed so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AccelProgress {
    /// Static poses found.
    pub poses: Vec<Pose>,
    /// Parameters the poses cannot determine yet (held at nominal by the fit).
    pub unobservable: Vec<String>,
    /// Parameters determined only poorly.
    pub poorly_determined: Vec<String>,
    /// RMS of ‖pose mean‖ − g before calibration, m/s².
    pub rms_before_mps2: Option<f64>,
    /// RMS after the fit on the poses so far, m/s².
    pub rms_after_mps2: Option<f64>,
    /// Why there is no fit yet, if there is none.
    pub note: Option<String>,
}

/// What the wizard wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The sensor.
    pub step: Step,
    /// The file.
    pub path: PathBuf,
    /// The fit's one-line summary (as `basestation calibrate` prints it).
    pub summary: String,
    /// Warnings of the fit (observability).
    pub warnings: Vec<String>,
}

/// The wizard's state for one device.
#[derive(Debug)]
pub struct Wizard {
    /// The device (index into the tap's devices).
    pub device: u32,
    /// Its name, as in the table (`receiver/address`).
    pub device_name: String,
    /// What is being captured.
    pub step: Step,
    /// Whether samples are being collected.
    pub capturing: bool,
    /// The calibration file to create or update.
    pub out: PathBuf,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    t: Vec<f64>,
    accel: Vec<[f64; 3]>,
    mag: Vec<[f64; 3]>,
    last_index: Option<u64>,
    last_mag: Option<[f64; 3]>,
    analysed_at: usize,
    mag_fit_at: usize,
    /// The accelerometer capture as analysed last.
    pub accel_progress: AccelProgress,
    /// Residual RMS after each analysis: (collected seconds, m/s²), to show it falling.
    pub residual_history: Vec<[f64; 2]>,
    /// The live magnetometer fit (algebraic, SVD): RMS of ‖M‖/F − 1 over the readings before
    /// (F their mean norm) and after it, if there is one yet.
    pub mag_spread: Option<(f64, f64)>,
    /// Tap updates lost while capturing (samples missing from the capture).
    pub updates_lost: u64,
    /// Samples the tap cut from updates while capturing.
    pub samples_cut: u64,
    /// The device is calibrated live: its samples are not raw.
    pub calibrated_live: bool,
    last_seq: Option<u64>,
    /// What the last write did (or why it failed).
    pub result: Option<Result<Written, String>>,
}

impl Wizard {
    /// A wizard for device `device` (`device_name` as in the table), writing to `out`.
    pub fn new(device: u32, device_name: String, rate_hz: f64, out: PathBuf) -> Self {
        Self {
            device,
            device_name,
            step: Step::Accel,
            capturing: false,
            out,
            rate_hz,
            t: Vec::new(),
            accel: Vec::new(),
            mag: Vec::new(),
            last_index: None,
            last_mag: None,
            analysed_at: 0,
            mag_fit_at: 0,
            accel_progress: AccelProgress::default(),
            residual_history: Vec::new(),
            mag_spread: None,
            updates_lost: 0,
            samples_cut: 0,
            calibrated_live: false,
            last_seq: None,
            result: None,
        }
    }

    /// Accelerometer samples collected.
    pub fn accel_samples(&self) -> usize {
        self.accel.len()
    }

    /// Magnetometer readings collected.
    pub fn mag_readings(&self) -> usize {
        self.mag.len()
    }

    /// Collected seconds of accelerometer data.
    pub fn collected_s(&self) -> f64 {
        self.accel.len() as f64 / self.rate_hz.max(1.0)
    }

    /// Starts (or resumes) capturing for `step`.
    pub fn start(&mut self, step: Step) {
        if step != self.step {
            self.step = step;
        }
        self.capturing = true;
        self.last_seq = None;
    }

    /// Drops what `step` collected.
    pub fn reset(&mut self, step: Step) {
        match step {
            Step::Accel => {
                self.t.clear();
                self.accel.clear();
                self.last_index = None;
                self.analysed_at = 0;
                self.accel_progress = AccelProgress::default();
                self.residual_history.clear();
            }
            Step::Mag => {
                self.mag.clear();
                self.last_mag = None;
                self.mag_fit_at = 0;
                self.mag_spread = None;
            }
        }
        self.updates_lost = 0;
        self.samples_cut = 0;
    }

    /// Takes the device's samples (accelerometer step) or its new magnetometer reading
    /// (magnetometer step) from one tap update.
    pub fn ingest(&mut self, u: &TapUpdate) {
        if !self.capturing {
            return;
        }
        if let Some(prev) = self.last_seq {
            self.updates_lost += u.seq.saturating_sub(prev + 1);
        }
        self.last_seq = Some(u.seq);
        let Some(d) = u.devices.get(self.device as usize) else {
            return;
        };
        self.calibrated_live |= d.calibrated;
        self.device_name = format!("{}/{}", d.receiver, d.address);
        if d.sample_rate_hz.is_finite() && d.sample_rate_hz > 0.0 {
            self.rate_hz = d.sample_rate_hz;
        }
        self.samples_cut += u64::from(d.samples_cut);
        match self.step {
            Step::Accel => {
                for s in u.samples_of(self.device as usize) {
                    if self.accel.len() >= MAX_ACCEL_SAMPLES {
                        break;
                    }
                    // A sample index that does not move on is a duplicate, not a new sample.
                    if self.last_index.is_some_and(|i| s.index <= i) {
                        continue;
                    }
                    self.last_index = Some(s.index);
                    self.t.push(s.t_s);
                    self.accel.push(s.accel_mps2);
                }
            }
            Step::Mag => {
                // The tap shows the device's last reading per update (25 a second beside a
                // 10 Hz magnetometer): a reading equal to the one before is taken for the same.
                if let Some(m) = d.mag_ut
                    && self.last_mag != Some(m)
                    && self.mag.len() < MAX_MAG_READINGS
                {
                    self.last_mag = Some(m);
                    self.mag.push(m);
                }
            }
        }
    }

    /// Analyses the capture again if enough came since the last time (once a collected second
    /// for the accelerometer, every 50 readings for the magnetometer).
    pub fn analyse_if_due(&mut self) {
        match self.step {
            Step::Accel => {
                let every = (ANALYSE_EVERY_S * self.rate_hz).max(1.0) as usize;
                if self.accel.len() >= self.analysed_at + every {
                    self.analyse_accel();
                }
            }
            Step::Mag => {
                if self.mag.len() >= self.mag_fit_at + MAG_FIT_EVERY {
                    self.mag_fit_at = self.mag.len();
                    self.mag_spread = self.mag_preview();
                }
            }
        }
    }

    /// Finds the static poses in what was collected, and fits the poses so far.
    pub fn analyse_accel(&mut self) {
        self.analysed_at = self.accel.len();
        let opts = AccelOptions::default();
        let mut p = AccelProgress::default();
        let intervals = match detect::static_intervals(&self.accel, self.rate_hz, &opts.detector) {
            Ok(iv) => iv,
            Err(e) => {
                p.note = Some(e.to_string());
                self.accel_progress = p;
                return;
            }
        };
        p.poses = intervals
            .iter()
            .map(|iv| Pose {
                mean_mps2: detect::interval_mean(&self.accel, iv),
                duration_s: iv.len() as f64 / self.rate_hz,
            })
            .collect();
        if p.poses.is_empty() {
            p.note = Some("no static pose yet: hold the device still for a few seconds".into());
        } else {
            let means: Vec<[f64; 3]> = p.poses.iter().map(|q| q.mean_mps2).collect();
            let targets = vec![opts.gravity; means.len()];
            // What the poses so far determine, at any count; the fit itself needs ten.
            match normfit::observability_at_nominal(&means, &targets) {
                Ok(o) => {
                    p.unobservable = o.unobservable;
                    p.poorly_determined = o.poorly_conditioned;
                }
                Err(e) => p.note = Some(e.to_string()),
            }
            if means.len() >= Self::poses_needed() {
                match normfit::fit(&means, &targets, opts.loss) {
                    Ok(f) => {
                        // The fit's own verdict, as the written section will state it.
                        p.unobservable = f.fixed.clone();
                        p.poorly_determined = f.observability.poorly_conditioned.clone();
                        p.rms_before_mps2 = Some(f.before.rms);
                        p.rms_after_mps2 = Some(f.after.rms);
                        self.residual_history
                            .push([self.collected_s(), f.after.rms]);
                    }
                    Err(e) => p.note = Some(e.to_string()),
                }
            }
        }
        self.accel_progress = p;
    }

    fn mag_preview(&self) -> Option<(f64, f64)> {
        let opts = CalibrateOptions {
            mag_method: MagMethod::Svd,
            ..CalibrateOptions::default()
        };
        let c = cal::mag(&self.mag_recording(), Path::new("live"), &opts).ok()?;
        let cal::Section::Mag(s) = &c.section else {
            return None;
        };
        Some((s.table3.rms_before, s.table3.rms_after))
    }

    /// Poses the accelerometer fit needs (as `basestation calibrate accel`).
    pub fn poses_needed() -> usize {
        let o = AccelOptions::default();
        o.min_poses.max(10)
    }

    /// The collected accelerometer samples as a recording: `t` (device time, s), `ax ay az`
    /// (m/s²), the sample rate in its metadata; what the fit reads.
    pub fn accel_recording(&self) -> Recording {
        let mut rec = Recording::new();
        rec.set_meta("rate_hz", format!("{}", self.rate_hz));
        rec.set_meta("source", self.input_name());
        let cols: [(&str, Vec<f64>); 4] = [
            (columns::T, self.t.clone()),
            (columns::ACCEL[0], self.accel.iter().map(|a| a[0]).collect()),
            (columns::ACCEL[1], self.accel.iter().map(|a| a[1]).collect()),
            (columns::ACCEL[2], self.accel.iter().map(|a| a[2]).collect()),
        ];
        for (name, v) in cols {
            // Columns of equal length with fresh names: pushing cannot fail.
            let _ = rec.push_column(name, v);
        }
        rec
    }

    /// The collected magnetometer readings as a recording (`mx my mz`, µT).
    pub fn mag_recording(&self) -> Recording {
        let mut rec = Recording::new();
        rec.set_meta("source", self.input_name());
        for (a, name) in columns::MAG.iter().enumerate() {
            let _ = rec.push_column(name, self.mag.iter().map(|m| m[a]).collect());
        }
        rec
    }

    /// How the calibration's provenance names the input.
    pub fn input_name(&self) -> String {
        format!("live device {}", self.device_name)
    }

    /// The options of the final fits: `basestation calibrate`'s defaults, this program named.
    pub fn options() -> CalibrateOptions {
        CalibrateOptions {
            tool: concat!("microimu-dashboard ", env!("CARGO_PKG_VERSION")).to_string(),
            ..CalibrateOptions::default()
        }
    }

    /// Fits `step` from what was collected with `basestation calibrate`'s function and updates
    /// that sensor's section of [`Wizard::out`]; nothing is written when the fit fails.
    pub fn fit_and_write(&mut self, step: Step) -> Result<Written> {
        if self.calibrated_live {
            bail!(
                "device {} is calibrated live (--calibration): its samples are not raw; run the dashboard without --calibration to calibrate it",
                self.device_name
            );
        }
        let opts = Self::options();
        let input = PathBuf::from(self.input_name());
        let mut warnings = Vec::new();
        let c = match step {
            Step::Accel => {
                if self.accel.is_empty() {
                    bail!("no accelerometer samples collected yet: start the capture");
                }
                cal::accel(&self.accel_recording(), &input, &opts, &mut |n| {
                    warnings.push(n.to_string())
                })?
            }
            Step::Mag => {
                if self.mag.is_empty() {
                    bail!("no magnetometer readings collected yet: start the capture");
                }
                cal::mag(&self.mag_recording(), &input, &opts)?
            }
        };
        if let cal::Section::Accel(s) | cal::Section::Mag(s) = &c.section {
            for n in cal::observability_warnings(s) {
                let n = n.to_string();
                if !warnings.contains(&n) {
                    warnings.push(n);
                }
            }
        }
        let mut file = offline::calfile::read_or_new(&self.out)?;
        c.merge_into(&mut file);
        offline::calfile::write(&self.out, &file)?;
        Ok(Written {
            step,
            path: self.out.clone(),
            summary: c.summary,
            warnings,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Fleet;

    #[test]
    fn a_device_calibrated_live_is_refused_and_nothing_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("cal.toml");
        let mut fleet = Fleet::new(1, 640.0);
        let mut w = Wizard::new(0, "0/0".into(), 640.0, out.clone());
        w.start(Step::Accel);
        let mut u = (*fleet.next_update()).clone();
        u.devices[0].calibrated = true;
        w.ingest(&u);
        assert!(w.calibrated_live);
        let e = format!("{:#}", w.fit_and_write(Step::Accel).unwrap_err());
        assert!(e.contains("--calibration"), "{e}");
        assert!(!out.exists());
    }

    #[test]
    fn nothing_collected_says_so_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("cal.toml");
        let mut w = Wizard::new(0, "0/0".into(), 640.0, out.clone());
        for step in [Step::Accel, Step::Mag] {
            let e = format!("{:#}", w.fit_and_write(step).unwrap_err());
            assert!(e.contains("start the capture"), "{e}");
        }
        assert!(!out.exists());
    }

    #[test]
    fn samples_are_taken_once_and_only_while_capturing() {
        let mut fleet = Fleet::new(2, 640.0);
        let mut w = Wizard::new(1, "0/1".into(), 640.0, "x.toml".into());
        let u = fleet.next_update();
        w.ingest(&u);
        assert_eq!(w.accel_samples(), 0, "not capturing yet");
        w.start(Step::Accel);
        w.ingest(&u);
        w.ingest(&u);
        assert_eq!(w.accel_samples(), 26, "the same update twice counts once");
        let next = fleet.next_update();
        w.ingest(&next);
        assert_eq!(w.accel_samples(), 52);
        assert_eq!(w.updates_lost, 0);
        fleet.next_update();
        w.ingest(&fleet.next_update());
        assert_eq!(w.updates_lost, 1, "a jump in the sequence is counted");
    }
}
