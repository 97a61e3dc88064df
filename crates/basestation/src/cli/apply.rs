//! `basestation apply CAL.toml INPUT --out OUTPUT.csv`: writes the recording with the sensor
//! columns corrected by every section the calibration file has — first the temperature drift
//! (from the `temp` column), then the inverse of eq. (2)/(7)/(9): true = S⁻¹·measured − B.
//! Other columns and metadata are copied unchanged; empty cells stay empty. The arithmetic is
//! `offline::apply`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use offline::apply::ApplyOptions;

/// The correction the daemon's tests compare their live path with.
#[cfg(test)]
pub use offline::apply::correct;

/// Apply a calibration file to a recording.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Calibration file written by `basestation calibrate`.
    pub cal: PathBuf,
    /// Recording to correct (CSV; MCAP through the common loader).
    pub input: PathBuf,
    /// Corrected recording (CSV).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Temperature column for the drift correction.
    #[arg(long, default_value = "temp")]
    pub temp_column: String,
    /// Foreign units of a CSV input, converted to SI on import: e.g. `g,deg/s,mG,ms` or
    /// `accel=g,gyro=deg/s,mag=gauss,t=ms` (docs/FORMATS.md).
    #[arg(long)]
    pub units: Option<String>,
}

/// Runs `basestation apply`.
pub fn run(args: Args) -> Result<ExitCode> {
    let opts = ApplyOptions {
        temp_column: args.temp_column.clone(),
        input: offline::input::InputOptions {
            units: args.units.clone(),
            ..Default::default()
        },
    };
    let applied = offline::apply::apply_file(&args.cal, &args.input, &args.out, &opts, &mut |n| {
        eprintln!("{n}")
    })?;
    println!(
        "applied {} to {} rows; wrote {}",
        applied.sections.join(", "),
        applied.recording.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
