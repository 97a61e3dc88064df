//! `basestation calibrate accel|gyro|mag|temp INPUT --out CAL.toml [--report REPORT.png]`: fits one
//! sensor's error model (paper section IV-A) and creates or updates only that sensor's section of
//! the calibration file (docs/calibration.md, docs/calibration-format.md). The fit is
//! `offline::calibrate`, the report figure `plots::calib_report`; nothing is written when the fit
//! fails.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use calib::Loss;
use calib::accel;
use calib::detect::DetectorOptions;
use offline::calibrate::{self as lib, CalibrateOptions, Calibration};

/// Which sensor to calibrate.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Accelerometer, multi-position (static poses found automatically or from `pose`).
    Accel,
    /// Gyroscope: rotation table (`wx_ref…` columns) or imu_tk's pose-to-pose integration.
    Gyro,
    /// Magnetometer ellipsoid (rotation about all axes).
    Mag,
    /// Offset drift against temperature (climate chamber, static), for `--sensor`.
    Temp,
}

/// Sensor of a temperature calibration.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TempSensor {
    /// Gyroscope: the spline is the whole offset.
    Gyro,
    /// Accelerometer: the spline's change from the mean temperature (gravity stays in the output).
    Accel,
}

/// Magnetometer criterion.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MagMethod {
    /// L1 algebraic start (clarabel LP), geometric refinement, gross outliers set aside.
    Robust,
    /// Algebraic L1 only (linear program, clarabel).
    L1,
    /// The paper's algebraic least squares by SVD.
    Svd,
}

/// Gyroscope method.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum GyroMethod {
    /// `table` when the recording has `wx_ref wy_ref wz_ref`, else `imu-tk`.
    Auto,
    /// Rotation table with the reference rate vector (full 3×3 S).
    Table,
    /// Rotation table with only |ω_ref| (paper eq. 8; S lower-triangular).
    TableScalar,
    /// Integrate between static poses, match the calibrated gravity direction (needs [accel]).
    ImuTk,
}

impl From<Kind> for lib::Kind {
    fn from(k: Kind) -> Self {
        match k {
            Kind::Accel => lib::Kind::Accel,
            Kind::Gyro => lib::Kind::Gyro,
            Kind::Mag => lib::Kind::Mag,
            Kind::Temp => lib::Kind::Temp,
        }
    }
}

impl From<TempSensor> for lib::TempSensor {
    fn from(s: TempSensor) -> Self {
        match s {
            TempSensor::Gyro => lib::TempSensor::Gyro,
            TempSensor::Accel => lib::TempSensor::Accel,
        }
    }
}

impl From<MagMethod> for lib::MagMethod {
    fn from(m: MagMethod) -> Self {
        match m {
            MagMethod::Robust => lib::MagMethod::Robust,
            MagMethod::L1 => lib::MagMethod::L1,
            MagMethod::Svd => lib::MagMethod::Svd,
        }
    }
}

impl From<GyroMethod> for lib::GyroMethod {
    fn from(m: GyroMethod) -> Self {
        match m {
            GyroMethod::Auto => lib::GyroMethod::Auto,
            GyroMethod::Table => lib::GyroMethod::Table,
            GyroMethod::TableScalar => lib::GyroMethod::TableScalar,
            GyroMethod::ImuTk => lib::GyroMethod::ImuTk,
        }
    }
}

/// Fit a sensor's error model and update its section of a calibration file.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Sensor to calibrate.
    #[arg(value_enum)]
    kind: Kind,
    /// Recording (CSV; MCAP through the common loader).
    input: PathBuf,
    /// Foreign units of a CSV input, converted to SI on import: e.g. `g,deg/s,mG,ms` or
    /// `accel=g,gyro=deg/s,mag=gauss,t=ms` (docs/FORMATS.md).
    #[arg(long)]
    units: Option<String>,
    /// Calibration file to create or update (only this sensor's section changes).
    #[arg(short, long)]
    out: PathBuf,
    /// Report figure (PNG or SVG).
    #[arg(long)]
    report: Option<PathBuf>,
    /// For `temp`: which sensor's offset drift.
    #[arg(long, value_enum)]
    sensor: Option<TempSensor>,
    /// Temperature column for `temp` and for removing the drift before `gyro`.
    #[arg(long, default_value = "temp")]
    temp_column: String,
    /// Loss for accel and gyro fits: huber (default), cauchy, l2, or l1 (the paper's criterion).
    #[arg(long, default_value = "huber", value_parser = ["huber", "cauchy", "l2", "l1"])]
    loss: String,
    /// Local gravity, m/s².
    #[arg(long, default_value_t = accel::STANDARD_GRAVITY)]
    gravity: f64,
    /// Sensor full scale (m/s² or rad/s): samples within 0.5 % of it are refused as saturated.
    #[arg(long)]
    full_scale: Option<f64>,
    /// Magnetometer criterion.
    #[arg(long, value_enum, default_value = "robust")]
    mag_method: MagMethod,
    /// Scale the calibrated magnetometer to this field strength, µT (default: ‖M'‖ = 1).
    #[arg(long)]
    field_ut: Option<f64>,
    /// Gyroscope method.
    #[arg(long, value_enum, default_value = "auto")]
    gyro_method: GyroMethod,
    /// Static detector: window length, s.
    #[arg(long, default_value_t = DetectorOptions::default().window_s)]
    window: f64,
    /// Static detector: threshold multiplier on the noise floor.
    #[arg(long, default_value_t = DetectorOptions::default().k)]
    threshold: f64,
    /// Static detector: take the noise floor from the first S seconds (imu_tk's rule).
    #[arg(long, value_name = "S")]
    init_rest: Option<f64>,
    /// Static detector: minimum pose duration, s.
    #[arg(long, default_value_t = DetectorOptions::default().min_duration_s)]
    min_pose: f64,
}

/// The options of a command line; the provenance names this program.
fn options(args: &Args) -> CalibrateOptions {
    CalibrateOptions {
        loss: Loss::parse(&args.loss).unwrap_or_default(),
        gravity: args.gravity,
        full_scale: args.full_scale,
        mag_method: args.mag_method.into(),
        field_ut: args.field_ut,
        gyro_method: args.gyro_method.into(),
        detector: DetectorOptions {
            window_s: args.window,
            k: args.threshold,
            init_s: args.init_rest,
            min_duration_s: args.min_pose,
            ..Default::default()
        },
        temp_column: args.temp_column.clone(),
        sensor: args.sensor.map(Into::into),
        tool: tool(),
        input: offline::input::InputOptions {
            units: args.units.clone(),
            ..Default::default()
        },
    }
}

/// The tool named in a section's provenance.
pub fn tool() -> String {
    format!("basestation {}", env!("CARGO_PKG_VERSION"))
}

/// Runs `basestation calibrate`.
pub fn run(args: Args) -> Result<ExitCode> {
    let opts = options(&args);
    if let Some(report) = &args.report {
        recording::output::check_outputs(&[&args.input], &[&args.out, report])?;
    }
    let c = lib::calibrate_file(args.kind.into(), &args.input, &args.out, &opts, &mut |n| {
        eprintln!("{n}")
    })?;
    report(&c, &args.out, args.report.as_deref())?;
    Ok(ExitCode::SUCCESS)
}

/// Prints what was fitted and written, and draws the report figure when asked.
pub fn report(c: &Calibration, out: &Path, figure: Option<&Path>) -> Result<()> {
    println!("{}", c.summary);
    println!("wrote {}", out.display());
    if let Some(path) = figure {
        plots::save_report(path, &c.report)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
