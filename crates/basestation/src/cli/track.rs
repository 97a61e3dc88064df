//! `basestation track INPUT [--calibration CAL.toml] [--filter paper|eskf] [--detector …]
//! [--reference REF.csv] [--smooth] --out TRAJ.csv [--plot TRAJ.png]`: foot-mounted pedestrian tracking
//! (paper section V). Writes one state per input sample in a right-handed z-up navigation frame
//! starting at the origin; with a reference (`--reference`, or `x,y,z` columns in the input)
//! prints the metrics of docs/tracking.md. The defaults are the published configuration.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use calib::file::{CalibrationFile, TempSection, TriadSection};
use ekf::detect::{AdaptiveConfig, Detector, ShoeWeights};
use ekf::eskf::EskfConfig;
use ekf::mag::MagConfig;
use ekf::metrics::{self, Metrics};
use ekf::track::{self, Filter, Track, TrackConfig};
use ekf::{ImuSample, NavState};
use nalgebra::Vector3;
use plotters::prelude::*;
use recording::Recording;

use crate::plot::{Figure, de, save};

/// Filter choice on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterArg {
    /// The paper's orientation Kalman filter with ZUPT velocity reset (Fig. 28).
    Paper,
    /// 15-state zero-velocity-aided error-state EKF (position, velocity, attitude, biases).
    Eskf,
}

/// Stance-detector choice on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectorArg {
    /// SHOE with a threshold that adapts to the recording's gait (default).
    Adaptive,
    /// SHOE/GLRT with a fixed threshold (default 8.5e7, pyshoe's scale).
    Shoe,
    /// Angular-rate energy, threshold in rad²/s² (default 0.55).
    Are,
    /// Acceleration moving variance, threshold in m²/s⁴ (default 0.5).
    Mv,
    /// The paper's ‖ω‖ < threshold, in rad/s (default 0.6).
    Gyro,
}

/// Track a foot-mounted IMU recording (zero-velocity-aided inertial navigation).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Recording with t, ax ay az (m/s²), gx gy gz (rad/s), optionally mx my mz (µT) and a
    /// reference trajectory x y z (m).
    input: PathBuf,
    /// Calibration file (`basestation calibrate`) applied to the sensor columns first.
    #[arg(long)]
    calibration: Option<PathBuf>,
    /// Filter.
    #[arg(long, value_enum, default_value_t = FilterArg::Eskf)]
    filter: FilterArg,
    /// Stance detector (default: adaptive for eskf, gyro for paper).
    #[arg(long, value_enum)]
    detector: Option<DetectorArg>,
    /// Threshold of a fixed-threshold detector (its unit, see --detector).
    #[arg(long)]
    threshold: Option<f64>,
    /// ESKF: zero-angular-rate update during stance with this standard deviation (rad/s).
    #[arg(long)]
    zaru: Option<f64>,
    /// ESKF: magnetometer heading updates while the field is undisturbed.
    #[arg(long)]
    mag_heading: bool,
    /// Start the gyro-bias estimate at the mean rate of the initial rest (≥ 0.5 s of stance at
    /// the start); for an uncalibrated gyro.
    #[arg(long)]
    gyro_bias_from_rest: bool,
    /// ESKF: smooth the whole run offline (forward filter, then a backward RTS pass; about
    /// 1.4 kB of memory per sample, at most 1,000,000 samples).
    #[arg(long)]
    smooth: bool,
    /// Reference trajectory (CSV with x y z, one row per input sample, or with t: interpolated).
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Output trajectory CSV.
    #[arg(short, long)]
    out: PathBuf,
    /// Plot of the trajectory over the reference, stance phases marked (.png or .svg).
    #[arg(long)]
    plot: Option<PathBuf>,
}

fn config(args: &Args) -> Result<TrackConfig> {
    let mut cfg = match args.filter {
        FilterArg::Eskf => TrackConfig::default(),
        FilterArg::Paper => TrackConfig::paper(),
    };
    if let Filter::Eskf(e) = &mut cfg.filter {
        *e = EskfConfig {
            zaru_std: args.zaru,
            mag: args.mag_heading.then(MagConfig::default),
            ..*e
        };
    } else if args.zaru.is_some() || args.mag_heading {
        bail!("--zaru and --mag-heading apply to --filter eskf only");
    }
    cfg.gyro_bias_from_rest = args.gyro_bias_from_rest;
    set_detector(&mut cfg, args.detector, args.threshold)?;
    Ok(cfg)
}

/// The tracker configuration for a filter and detector choice with their defaults (what
/// `basestation run --track` uses).
pub fn config_for(filter: FilterArg, detector: Option<DetectorArg>) -> Result<TrackConfig> {
    let mut cfg = match filter {
        FilterArg::Eskf => TrackConfig::default(),
        FilterArg::Paper => TrackConfig::paper(),
    };
    set_detector(&mut cfg, detector, None)?;
    Ok(cfg)
}

fn set_detector(
    cfg: &mut TrackConfig,
    detector: Option<DetectorArg>,
    thr: Option<f64>,
) -> Result<()> {
    if let Some(d) = detector {
        cfg.detector = match d {
            DetectorArg::Adaptive => {
                if thr.is_some() {
                    bail!("--threshold does not apply to the adaptive detector");
                }
                Detector::Adaptive(AdaptiveConfig::default())
            }
            DetectorArg::Shoe => Detector::Shoe {
                window: 0.025,
                weights: ShoeWeights::default(),
                threshold: thr.unwrap_or(8.5e7),
            },
            DetectorArg::Are => Detector::Are {
                window: 0.025,
                threshold: thr.unwrap_or(0.55),
            },
            DetectorArg::Mv => Detector::Mv {
                window: 0.025,
                threshold: thr.unwrap_or(0.5),
            },
            DetectorArg::Gyro => Detector::GyroNorm {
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

/// Applies the calibration's temperature-drift and triad sections to accel, gyro and mag, in
/// memory, the same way as `basestation apply`.
fn calibrate(rec: &Recording, path: &Path) -> Result<[Option<Vec<[f64; 3]>>; 3]> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let cal = CalibrationFile::parse(&text).with_context(|| format!("{}", path.display()))?;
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
        let Some(mut v) = crate::cli::apply::columns3(rec, cols) else {
            continue;
        };
        if let (Some(ts), Some(t)) = (tsec, temp) {
            crate::cli::apply::subtract_drift(ts, t, &mut v);
        } else if tsec.is_some() {
            eprintln!(
                "warning: no `temp` column: {} temperature drift not removed",
                cols[0]
            );
        }
        if let Some(s) = sec {
            crate::cli::apply::correct(s, &mut v)?;
        }
        *slot = Some(v);
    }
    Ok(out)
}

fn samples(rec: &Recording, cal: Option<&Path>) -> Result<Vec<ImuSample>> {
    let t = rec.require("t")?;
    let [mut acc, mut gyro, mut mag] = [
        crate::cli::apply::columns3(rec, ["ax", "ay", "az"]),
        crate::cli::apply::columns3(rec, ["gx", "gy", "gz"]),
        crate::cli::apply::columns3(rec, ["mx", "my", "mz"]),
    ];
    if let Some(p) = cal {
        let [a, g, m] = calibrate(rec, p)?;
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

/// Reference positions, one per input sample: from `--reference` (same row count, or by time
/// with linear interpolation when it has a `t` column) or the input's own x y z columns.
fn reference(args: &Args, rec: &Recording) -> Result<Option<Vec<Vector3<f64>>>> {
    let (r, own) = match &args.reference {
        Some(p) => (crate::input::load(p)?, false),
        None => (rec.clone(), true),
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
    let pts: Vec<Vector3<f64>> = (0..x.len())
        .map(|i| Vector3::new(x[i], y[i], z[i]))
        .collect();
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

fn interpolate(t: &[f64], p: &[Vector3<f64>], at: f64) -> Vector3<f64> {
    let k = t.partition_point(|&x| x <= at);
    match k {
        0 => p[0],
        k if k >= t.len() => p[t.len() - 1],
        k => {
            let (t0, t1) = (t[k - 1], t[k]);
            let u = if t1 > t0 { (at - t0) / (t1 - t0) } else { 0.0 };
            p[k - 1] + (p[k] - p[k - 1]) * u
        }
    }
}

fn write_trajectory(path: &Path, tr: &Track, cfg: &TrackConfig, smoothed: bool) -> Result<()> {
    let mut out = Recording::new();
    out.set_meta(
        "frame",
        "navigation, right-handed, z up, origin at the start",
    );
    out.set_meta("filter", format!("{:?}", cfg.filter));
    out.set_meta("detector", format!("{:?}", cfg.detector));
    out.set_meta("smoothed", format!("{smoothed}"));
    out.set_meta("rate_hz", format!("{:.3}", tr.report.rate_hz));
    write_states(out, &tr.states, path)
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

/// Trajectory figure like the paper's Figs. 31–33.
struct TrackFigure {
    title: String,
    est: Vec<Vector3<f64>>,
    reference: Option<Vec<Vector3<f64>>>,
    /// First sample of every stance phase (footfalls).
    steps: Vec<usize>,
}

impl Figure for TrackFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let all = self.est.iter().chain(self.reference.iter().flatten());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in all {
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        if !(x0 < x1 || y0 < y1) {
            bail!("nothing to plot: the trajectory does not move");
        }
        // Equal scale on both axes, with a margin.
        let (w, h) = root.dim_in_pixel();
        let span = ((x1 - x0) / f64::from(w.max(1))).max((y1 - y0) / f64::from(h.max(1))) * 1.15;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hw, hh) = (0.5 * span * f64::from(w), 0.5 * span * f64::from(h));
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(cx - hw..cx + hw, cy - hh..cy + hh)
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(de)?;
        if let Some(r) = &self.reference {
            chart
                .draw_series(LineSeries::new(
                    r.iter().map(|p| (p.x, p.y)),
                    BLACK.stroke_width(2),
                ))
                .map_err(de)?
                .label("reference")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
        let blue = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(
                self.est.iter().map(|p| (p.x, p.y)),
                blue.stroke_width(2),
            ))
            .map_err(de)?
            .label("estimate")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2))
            });
        let red = RGBColor(214, 39, 40);
        chart
            .draw_series(
                self.steps
                    .iter()
                    .map(|&k| Circle::new((self.est[k].x, self.est[k].y), 3, red.filled())),
            )
            .map_err(de)?
            .label("stance (footfall)")
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, red.filled()));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(de)?;
        Ok(())
    }
}

fn print_metrics(m: &Metrics) {
    println!("reference horizontal path   {:.2} m", m.path_length_2d);
    println!("ARMSE-2D (pyshoe)           {:.3} m", m.armse_2d);
    println!("mean horizontal error       {:.3} m", m.mean_error_2d);
    println!("error std at 4 Hz           {:.3} m", m.error_std_4hz);
    println!(
        "final error 2-D / 3-D       {:.3} m / {:.3} m ({:.2} % of distance)",
        m.final_error_2d, m.final_error_3d, m.final_error_pct
    );
    println!(
        "velocity error RMS / max    {:.3} m/s / {:.3} m/s",
        m.vel_rms_2d, m.vel_max_2d
    );
}

/// Runs `basestation track`.
pub fn run(args: Args) -> Result<ExitCode> {
    let cfg = config(&args)?;
    let rec = crate::input::load(&args.input)?;
    let imu = samples(&rec, args.calibration.as_deref())?;
    // ekf errors name the 0-based sample index; say which data row that is.
    let tracked = if args.smooth {
        track::track_smoothed(&imu, &cfg)
    } else {
        track::track(&imu, &cfg)
    };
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
        anyhow::anyhow!("{}: {e}{row}", args.input.display())
    })?;
    write_trajectory(&args.out, &tr, &cfg, args.smooth)?;
    let r = &tr.report;
    println!(
        "{} samples at {:.1} Hz, g = {:.4} m/s², stance {:.0} %, {} gaps ({:.3} s), {} repeated rows; wrote {}",
        imu.len(),
        r.rate_hz,
        r.gravity,
        100.0 * r.stance_fraction,
        r.gaps,
        r.gap_time,
        r.duplicates,
        args.out.display()
    );
    let pos: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.pos).collect();
    let (ch, c3) = metrics::closure(&pos);
    println!(
        "estimated horizontal path   {:.2} m",
        metrics::path_length_2d(&pos)
    );
    println!("closure |end − start| 2-D / 3-D {ch:.3} m / {c3:.3} m");
    let reference = reference(&args, &rec)?;
    let mut plot_est = pos.clone();
    let mut plot_ref = None;
    if let Some(refp) = &reference {
        let t: Vec<f64> = tr.states.iter().map(|s| s.t).collect();
        let vel: Vec<Vector3<f64>> = tr.states.iter().map(|s| s.vel).collect();
        let m = metrics::evaluate(&t, &pos, &vel, refp)?;
        print_metrics(&m);
        let a = metrics::align_pyshoe(&pos, refp)?;
        plot_est = a.est;
        plot_ref = Some(a.reference);
    }
    if let Some(p) = &args.plot {
        let steps = (0..tr.stance.len())
            .filter(|&k| tr.stance[k] && (k == 0 || !tr.stance[k - 1]))
            .collect();
        let name = args
            .input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let filter = match (args.filter, args.smooth) {
            (FilterArg::Eskf, false) => "ESKF",
            (FilterArg::Eskf, true) => "ESKF + RTS smoother",
            (FilterArg::Paper, _) => "paper filter",
        };
        let fig = TrackFigure {
            title: format!("{name}: {filter}"),
            est: plot_est,
            reference: plot_ref,
            steps,
        };
        save(&fig, p, (900, 800))?;
        println!("plot: {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
