//! Foot-mounted pedestrian tracking of a recording (paper section V): the configuration from
//! typed options, the calibration applied in memory, the tracker, the trajectory CSV, and the
//! metrics of docs/tracking.md against a reference. States are in a right-handed z-up navigation
//! frame starting at the origin. The defaults are the published configuration.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use anyhow::{Result, bail};
use calib::file::{CalibrationFile, TempSection, TriadSection};
use ekf::detect::{AdaptiveConfig, Detector, ShoeWeights};
use ekf::eskf::EskfConfig;
use ekf::mag::MagConfig;
use ekf::metrics::{self, Metrics};
use ekf::track::{self as ekf_track, Filter, Track, TrackConfig};
use ekf::{ImuSample, NavState};
use nalgebra::Vector3;
use recording::Recording;

use crate::apply::{columns3, correct, subtract_drift};
use crate::notice::{Notice, Notify};

/// Which filter to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FilterKind {
    /// The paper's orientation Kalman filter with ZUPT velocity reset (Fig. 28).
    Paper,
    /// 15-state zero-velocity-aided error-state EKF (position, velocity, attitude, biases).
    #[default]
    Eskf,
}

/// Which stance detector to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectorKind {
    /// SHOE with a threshold that adapts to the recording's gait (default for the ESKF).
    Adaptive,
    /// SHOE/GLRT with a fixed threshold (default 8.5e7, pyshoe's scale).
    Shoe,
    /// Angular-rate energy, threshold in rad²/s² (default 0.55).
    Are,
    /// Acceleration moving variance, threshold in m²/s⁴ (default 0.5).
    Mv,
    /// The paper's ‖ω‖ < threshold, in rad/s (default 0.6; default for the paper filter).
    Gyro,
}

impl FilterKind {
    /// The name as on a command line (`paper`, `eskf`).
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Paper => "paper",
            FilterKind::Eskf => "eskf",
        }
    }
}

impl DetectorKind {
    /// The name as on a command line (`adaptive`, `shoe`, `are`, `mv`, `gyro`).
    pub fn name(self) -> &'static str {
        match self {
            DetectorKind::Adaptive => "adaptive",
            DetectorKind::Shoe => "shoe",
            DetectorKind::Are => "are",
            DetectorKind::Mv => "mv",
            DetectorKind::Gyro => "gyro",
        }
    }
}

impl fmt::Display for FilterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for DetectorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for FilterKind {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "paper" => Ok(FilterKind::Paper),
            "eskf" => Ok(FilterKind::Eskf),
            _ => bail!("unknown filter {s:?} (paper or eskf)"),
        }
    }
}

impl FromStr for DetectorKind {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "adaptive" => Ok(DetectorKind::Adaptive),
            "shoe" => Ok(DetectorKind::Shoe),
            "are" => Ok(DetectorKind::Are),
            "mv" => Ok(DetectorKind::Mv),
            "gyro" => Ok(DetectorKind::Gyro),
            _ => bail!("unknown detector {s:?} (adaptive, shoe, are, mv or gyro)"),
        }
    }
}

/// How to track.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackOptions {
    /// Filter.
    pub filter: FilterKind,
    /// Stance detector (`None`: adaptive for the ESKF, gyro for the paper filter).
    pub detector: Option<DetectorKind>,
    /// Threshold of a fixed-threshold detector, in its unit (see [`DetectorKind`]).
    pub threshold: Option<f64>,
    /// ESKF: zero-angular-rate update during stance with this standard deviation, rad/s.
    pub zaru: Option<f64>,
    /// ESKF: magnetometer heading updates while the field is undisturbed.
    pub mag_heading: bool,
    /// Start the gyro-bias estimate at the mean rate of the initial rest (≥ 0.5 s of stance at
    /// the start); for an uncalibrated gyro.
    pub gyro_bias_from_rest: bool,
    /// ESKF: smooth the whole run offline (forward filter, then a backward RTS pass; about
    /// 1.4 kB of memory per sample, at most 1,000,000 samples).
    pub smooth: bool,
}

/// The tracker configuration for `opts`.
pub fn config(opts: &TrackOptions) -> Result<TrackConfig> {
    crate::checks::positive_opt("--zaru", opts.zaru, "rad/s")?;
    crate::checks::positive_opt("--threshold", opts.threshold, "")?;
    let mut cfg = match opts.filter {
        FilterKind::Eskf => TrackConfig::default(),
        FilterKind::Paper => TrackConfig::paper(),
    };
    if let Filter::Eskf(e) = &mut cfg.filter {
        *e = EskfConfig {
            zaru_std: opts.zaru,
            mag: opts.mag_heading.then(MagConfig::default),
            ..*e
        };
    } else if opts.zaru.is_some() || opts.mag_heading {
        bail!("--zaru and --mag-heading apply to --filter eskf only");
    }
    cfg.gyro_bias_from_rest = opts.gyro_bias_from_rest;
    set_detector(&mut cfg, opts.detector, opts.threshold)?;
    Ok(cfg)
}

/// The tracker configuration for a filter and detector choice with their defaults (what
/// `basestation run --track` uses).
pub fn config_for(filter: FilterKind, detector: Option<DetectorKind>) -> Result<TrackConfig> {
    let mut cfg = match filter {
        FilterKind::Eskf => TrackConfig::default(),
        FilterKind::Paper => TrackConfig::paper(),
    };
    set_detector(&mut cfg, detector, None)?;
    Ok(cfg)
}

fn set_detector(
    cfg: &mut TrackConfig,
    detector: Option<DetectorKind>,
    thr: Option<f64>,
) -> Result<()> {
    if let Some(d) = detector {
        cfg.detector = match d {
            DetectorKind::Adaptive => {
                if thr.is_some() {
                    bail!("--threshold does not apply to the adaptive detector");
                }
                Detector::Adaptive(AdaptiveConfig::default())
            }
            DetectorKind::Shoe => Detector::Shoe {
                window: 0.025,
                weights: ShoeWeights::default(),
                threshold: thr.unwrap_or(8.5e7),
            },
            DetectorKind::Are => Detector::Are {
                window: 0.025,
                threshold: thr.unwrap_or(0.55),
            },
            DetectorKind::Mv => Detector::Mv {
                window: 0.025,
                threshold: thr.unwrap_or(0.5),
            },
            DetectorKind::Gyro => Detector::GyroNorm {
                threshold: thr.unwrap_or(0.6),
            },
        };
    } else if let Some(t) = thr {
        match &mut cfg.detector {
            Detector::GyroNorm { threshold } => *threshold = t,
            _ => bail!("--threshold needs a fixed-threshold --detector"),
        }
    }
    Ok(())
}

/// Accel, gyro and mag samples (NaN where empty; `None` for a sensor without columns) with
/// `cal`'s temperature-drift (from the `temp` column) and triad sections applied, the same way
/// as [`crate::apply`].
pub fn calibrated(
    rec: &Recording,
    cal: &CalibrationFile,
    notify: Notify,
) -> Result<[Option<Vec<[f64; 3]>>; 3]> {
    let temp = rec.column("temp");
    let sensors: [([&str; 3], Option<&TriadSection>, Option<&TempSection>); 3] = [
        (
            ["ax", "ay", "az"],
            cal.accel.as_ref(),
            cal.temp.as_ref().and_then(|t| t.accel.as_ref()),
        ),
        (
            ["gx", "gy", "gz"],
            cal.gyro.as_ref(),
            cal.temp.as_ref().and_then(|t| t.gyro.as_ref()),
        ),
        (["mx", "my", "mz"], cal.mag.as_ref(), None),
    ];
    let mut out: [Option<Vec<[f64; 3]>>; 3] = [None, None, None];
    for (slot, (cols, sec, tsec)) in out.iter_mut().zip(sensors) {
        let Some(mut v) = columns3(rec, cols) else {
            continue;
        };
        if let (Some(ts), Some(t)) = (tsec, temp) {
            subtract_drift(ts, t, &mut v);
        } else if tsec.is_some() {
            notify(Notice::warning(format!(
                "no `temp` column: {} temperature drift not removed",
                cols[0]
            )));
        }
        if let Some(s) = sec {
            correct(s, &mut v)?;
        }
        *slot = Some(v);
    }
    Ok(out)
}

/// The tracker's input samples from `t, ax…gz` (and `mx…mz` when present), calibrated with
/// `cal` when given.
pub fn samples(
    rec: &Recording,
    cal: Option<&CalibrationFile>,
    notify: Notify,
) -> Result<Vec<ImuSample>> {
    let t = rec.require("t")?;
    let [mut acc, mut gyro, mut mag] = [
        columns3(rec, ["ax", "ay", "az"]),
        columns3(rec, ["gx", "gy", "gz"]),
        columns3(rec, ["mx", "my", "mz"]),
    ];
    if let Some(c) = cal {
        let [a, g, m] = calibrated(rec, c, notify)?;
        acc = a.or(acc);
        gyro = g.or(gyro);
        mag = m.or(mag);
    }
    let (Some(acc), Some(gyro)) = (acc, gyro) else {
        bail!("the input needs columns t, ax, ay, az, gx, gy, gz");
    };
    Ok((0..t.len())
        .map(|i| ImuSample {
            t: t[i],
            acc: acc[i].into(),
            gyro: gyro[i].into(),
            // An empty magnetometer cell is "no sample", not an error.
            mag: mag
                .as_ref()
                .map(|m| Vector3::from(m[i]))
                .filter(|m| m.iter().all(|x| x.is_finite())),
        })
        .collect())
}

/// A tracked recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracked {
    /// States (one per input sample), stance flags and the run's report.
    pub track: Track,
    /// The configuration used.
    pub config: TrackConfig,
    /// The options it came from.
    pub options: TrackOptions,
    /// Input samples.
    pub samples: usize,
}

impl Tracked {
    /// Estimated positions, m, navigation frame.
    pub fn positions(&self) -> Vec<[f64; 3]> {
        self.track.states.iter().map(|s| s.pos.into()).collect()
    }

    /// Horizontal path length of the estimate, m.
    pub fn path_length_2d(&self) -> f64 {
        metrics::path_length_2d(&self.pos())
    }

    /// |end − start| of the estimate: (horizontal, 3-D), m.
    pub fn closure(&self) -> (f64, f64) {
        metrics::closure(&self.pos())
    }

    /// First sample of every stance phase (footfalls).
    pub fn footfalls(&self) -> Vec<usize> {
        let st = &self.track.stance;
        (0..st.len())
            .filter(|&k| st[k] && (k == 0 || !st[k - 1]))
            .collect()
    }

    /// The filter as a figure title names it.
    pub fn filter_label(&self) -> &'static str {
        match (self.options.filter, self.options.smooth) {
            (FilterKind::Eskf, false) => "ESKF",
            (FilterKind::Eskf, true) => "ESKF + RTS smoother",
            (FilterKind::Paper, _) => "paper filter",
        }
    }

    fn pos(&self) -> Vec<Vector3<f64>> {
        self.track.states.iter().map(|s| s.pos).collect()
    }
}

/// Tracks `rec` (named `input` in errors), calibrated with `cal` when given.
pub fn track(
    rec: &Recording,
    input: &Path,
    cal: Option<&CalibrationFile>,
    opts: &TrackOptions,
    notify: Notify,
) -> Result<Tracked> {
    let cfg = config(opts)?;
    track_with(rec, input, cal, cfg, opts, notify)
}

/// [`track`] with a configuration already made by [`config`] from `opts`.
pub fn track_with(
    rec: &Recording,
    input: &Path,
    cal: Option<&CalibrationFile>,
    cfg: TrackConfig,
    opts: &TrackOptions,
    notify: Notify,
) -> Result<Tracked> {
    let imu = samples(rec, cal, notify)?;
    let tracked = if opts.smooth {
        ekf_track::track_smoothed(&imu, &cfg)
    } else {
        ekf_track::track(&imu, &cfg)
    };
    // ekf errors name the 0-based sample index; say which data row that is.
    let tr = tracked.map_err(|e| {
        let row = match &e {
            ekf::Error::NonFinite { index, .. } | ekf::Error::NonIncreasingTime { index, .. } => {
                format!(
                    " (data row {}, not counting comment and header lines)",
                    index + 1
                )
            }
            _ => String::new(),
        };
        anyhow::anyhow!("{}: {e}{row}", input.display())
    })?;
    Ok(Tracked {
        track: tr,
        config: cfg,
        options: *opts,
        samples: imu.len(),
    })
}

/// Writes the trajectory CSV (`t,x,y,z,vx,vy,vz,qw,qx,qy,qz,stance`) with metadata naming the
/// frame, filter, detector and rate.
pub fn write_trajectory(path: &Path, tracked: &Tracked) -> Result<()> {
    let mut out = Recording::new();
    out.set_meta(
        "frame",
        "navigation, right-handed, z up, origin at the start",
    );
    out.set_meta("filter", format!("{:?}", tracked.config.filter));
    out.set_meta("detector", format!("{:?}", tracked.config.detector));
    out.set_meta("smoothed", format!("{}", tracked.options.smooth));
    out.set_meta("rate_hz", format!("{:.3}", tracked.track.report.rate_hz));
    write_states(out, &tracked.track.states, path)
}

/// Writes navigation states as the trajectory CSV (`t,x,y,z,vx,vy,vz,qw,qx,qy,qz,stance`) with
/// the metadata already set on `out`.
pub fn write_states(mut out: Recording, s: &[NavState], path: &Path) -> Result<()> {
    let col = |f: &dyn Fn(&NavState) -> f64| s.iter().map(f).collect::<Vec<f64>>();
    out.push_column("t", col(&|x| x.t))?;
    out.push_column("x", col(&|x| x.pos.x))?;
    out.push_column("y", col(&|x| x.pos.y))?;
    out.push_column("z", col(&|x| x.pos.z))?;
    out.push_column("vx", col(&|x| x.vel.x))?;
    out.push_column("vy", col(&|x| x.vel.y))?;
    out.push_column("vz", col(&|x| x.vel.z))?;
    out.push_column("qw", col(&|x| x.q_nb.w))?;
    out.push_column("qx", col(&|x| x.q_nb.i))?;
    out.push_column("qy", col(&|x| x.q_nb.j))?;
    out.push_column("qz", col(&|x| x.q_nb.k))?;
    out.push_column("stance", col(&|x| f64::from(u8::from(x.stance))))?;
    out.write_csv(path)?;
    Ok(())
}

/// Reference positions (m), one per sample of `rec`: from `reference` (same row count, or by
/// time with linear interpolation when it has a `t` column) or, without one, `rec`'s own
/// `x y z` columns (`None` when it has none).
pub fn reference(rec: &Recording, reference: Option<&Recording>) -> Result<Option<Vec<[f64; 3]>>> {
    let (r, own) = match reference {
        Some(r) => (r, false),
        None => (rec, true),
    };
    let Ok([x, y, z]) = r.require3(["x", "y", "z"]) else {
        if own {
            return Ok(None);
        }
        bail!(
            "{}: the reference needs columns x, y, z",
            r.source()
                .map(|p| p.display().to_string())
                .unwrap_or_default()
        );
    };
    let pts: Vec<[f64; 3]> = (0..x.len()).map(|i| [x[i], y[i], z[i]]).collect();
    if pts.len() == rec.len() && (own || r.column("t").is_none()) {
        return Ok(Some(pts));
    }
    let (Some(tr), Some(ti)) = (r.column("t"), rec.column("t")) else {
        bail!(
            "the reference has {} rows for {} input samples and no t column to match them",
            pts.len(),
            rec.len()
        );
    };
    Ok(Some(ti.iter().map(|&t| interpolate(tr, &pts, t)).collect()))
}

/// The point of the polyline `p` (at non-decreasing times `t`, s) at time `at`, linearly
/// interpolated; the end points outside `t`'s range.
pub fn interpolate(t: &[f64], p: &[[f64; 3]], at: f64) -> [f64; 3] {
    let k = t.partition_point(|&x| x <= at);
    match k {
        0 => p[0],
        k if k >= t.len() => p[t.len() - 1],
        k => {
            let (t0, t1) = (t[k - 1], t[k]);
            let u = if t1 > t0 { (at - t0) / (t1 - t0) } else { 0.0 };
            let (a, b) = (Vector3::from(p[k - 1]), Vector3::from(p[k]));
            (a + (b - a) * u).into()
        }
    }
}

/// A trajectory compared with its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The metrics of docs/tracking.md.
    pub metrics: Metrics,
    /// The estimate after pyshoe's alignment onto the reference, m.
    pub aligned_estimate: Vec<[f64; 3]>,
    /// The reference in the same frame, m.
    pub aligned_reference: Vec<[f64; 3]>,
}

/// Compares the trajectory with `reference` (one position per sample, m).
pub fn evaluate(tracked: &Tracked, reference: &[[f64; 3]]) -> Result<Evaluation> {
    let pos = tracked.pos();
    let refp: Vec<Vector3<f64>> = reference.iter().map(|p| Vector3::from(*p)).collect();
    let t: Vec<f64> = tracked.track.states.iter().map(|s| s.t).collect();
    let vel: Vec<Vector3<f64>> = tracked.track.states.iter().map(|s| s.vel).collect();
    let m = metrics::evaluate(&t, &pos, &vel, &refp)?;
    let a = metrics::align_pyshoe(&pos, &refp)?;
    Ok(Evaluation {
        metrics: m,
        aligned_estimate: a.est.iter().map(|p| (*p).into()).collect(),
        aligned_reference: a.reference.iter().map(|p| (*p).into()).collect(),
    })
}
