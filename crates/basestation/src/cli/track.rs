//! `basestation track INPUT [--calibration CAL.toml] [--filter paper|eskf] [--detector …]
//! [--reference REF.csv] [--smooth] --out TRAJ.csv [--plot TRAJ.png]`: foot-mounted pedestrian tracking
//! (paper section V). Writes one state per input sample in a right-handed z-up navigation frame
//! starting at the origin; with a reference (`--reference`, or `x,y,z` columns in the input)
//! prints the metrics of docs/tracking.md. The defaults are the published configuration. The
//! tracking is `offline::track`, the figure `plots::trajectory`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use ekf::metrics::Metrics;
use ekf::track::TrackConfig;
use offline::input::InputOptions;
use offline::track::{DetectorKind, Evaluation, FilterKind, TrackOptions, Tracked};
use recording::Recording;

pub use offline::track::write_states;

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
    /// Foreign units of a CSV input, converted to SI on import: e.g. `g,deg/s,mG,ms` or
    /// `accel=g,gyro=deg/s,mag=gauss,t=ms` (docs/FORMATS.md).
    #[arg(long)]
    units: Option<String>,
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

impl From<FilterArg> for FilterKind {
    fn from(f: FilterArg) -> Self {
        match f {
            FilterArg::Paper => FilterKind::Paper,
            FilterArg::Eskf => FilterKind::Eskf,
        }
    }
}

impl From<DetectorArg> for DetectorKind {
    fn from(d: DetectorArg) -> Self {
        match d {
            DetectorArg::Adaptive => DetectorKind::Adaptive,
            DetectorArg::Shoe => DetectorKind::Shoe,
            DetectorArg::Are => DetectorKind::Are,
            DetectorArg::Mv => DetectorKind::Mv,
            DetectorArg::Gyro => DetectorKind::Gyro,
        }
    }
}

/// The tracker configuration for a filter and detector choice with their defaults (what
/// `basestation run --track` uses).
pub fn config_for(filter: FilterArg, detector: Option<DetectorArg>) -> Result<TrackConfig> {
    offline::track::config_for(filter.into(), detector.map(Into::into))
}

fn options(args: &Args) -> TrackOptions {
    TrackOptions {
        filter: args.filter.into(),
        detector: args.detector.map(Into::into),
        threshold: args.threshold,
        zaru: args.zaru,
        mag_heading: args.mag_heading,
        gyro_bias_from_rest: args.gyro_bias_from_rest,
        smooth: args.smooth,
    }
}

/// Runs `basestation track`.
pub fn run(args: Args) -> Result<ExitCode> {
    let opts = options(&args);
    let cfg = offline::track::config(&opts)?;
    let inputs: Vec<&Path> = [
        Some(&args.input),
        args.calibration.as_ref(),
        args.reference.as_ref(),
    ]
    .into_iter()
    .flatten()
    .map(|p| p.as_path())
    .collect();
    let outputs: Vec<&Path> = [Some(&args.out), args.plot.as_ref()]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    recording::output::check_outputs(&inputs, &outputs)?;
    let notify = &mut |n: offline::Notice| eprintln!("{n}");
    let input_opts = InputOptions {
        units: args.units.clone(),
        ..Default::default()
    };
    let rec = offline::input::read(&args.input, &input_opts, notify)?;
    let cal = args
        .calibration
        .as_deref()
        .map(offline::calfile::read)
        .transpose()?;
    let tracked = offline::track::track_with(&rec, &args.input, cal.as_ref(), cfg, &opts, notify)?;
    offline::track::write_trajectory(&args.out, &tracked)?;
    present(
        &tracked,
        &rec,
        &args.input,
        &args.out,
        args.reference.as_deref(),
        args.plot.as_deref(),
    )?;
    Ok(ExitCode::SUCCESS)
}

/// After the trajectory of `rec` (named `input`) was written to `out`: prints the run, the
/// metrics against the reference (the file `reference`, else `rec`'s own `x y z`) and draws the
/// figure when asked.
pub fn present(
    tracked: &Tracked,
    rec: &Recording,
    input: &Path,
    out: &Path,
    reference: Option<&Path>,
    figure: Option<&Path>,
) -> Result<()> {
    print_tracked(tracked, out);
    let reference = match reference {
        Some(p) => Some(offline::input::read(
            p,
            &InputOptions::default(),
            &mut |n| eprintln!("{n}"),
        )?),
        None => None,
    };
    let evaluation = match offline::track::reference(rec, reference.as_ref())? {
        Some(r) => Some(offline::track::evaluate(tracked, &r)?),
        None => None,
    };
    if let Some(e) = &evaluation {
        print_metrics(&e.metrics);
    }
    if let Some(p) = figure {
        plot(p, input, tracked, evaluation.as_ref())?;
    }
    Ok(())
}

/// Prints the run's summary, the estimated path length and the closure error.
pub fn print_tracked(tracked: &Tracked, out: &Path) {
    let r = &tracked.track.report;
    println!(
        "{} samples at {:.1} Hz, g = {:.4} m/s², stance {:.0} %, {} gaps ({:.3} s), {} repeated rows; wrote {}",
        tracked.samples,
        r.rate_hz,
        r.gravity,
        100.0 * r.stance_fraction,
        r.gaps,
        r.gap_time,
        r.duplicates,
        out.display()
    );
    let (ch, c3) = tracked.closure();
    println!(
        "estimated horizontal path   {:.2} m",
        tracked.path_length_2d()
    );
    println!("closure |end − start| 2-D / 3-D {ch:.3} m / {c3:.3} m");
}

/// Prints the metrics against the reference.
pub fn print_metrics(m: &Metrics) {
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

/// Draws the trajectory of `input` to `path` and says so.
fn plot(
    path: &Path,
    input: &Path,
    tracked: &Tracked,
    evaluation: Option<&Evaluation>,
) -> Result<()> {
    let name = input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = format!("{name}: {}", tracked.filter_label());
    plots::save_trajectory(path, &plots::TrackFigure::new(title, tracked, evaluation))?;
    println!("plot: {}", path.display());
    Ok(())
}
