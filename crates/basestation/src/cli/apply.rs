//! `basestation apply CAL.toml INPUT --out OUTPUT.csv`: writes the recording with the sensor
//! columns corrected by every section the calibration file has — first the temperature drift
//! (from the `temp` column), then the inverse of eq. (2)/(7)/(9): true = S⁻¹·measured − B.
//! Other columns and metadata are copied unchanged; empty cells stay empty.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use calib::file::{CalibrationFile, TempSection, TriadSection};
use nalgebra::Vector3;
use recording::columns;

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
}

/// Subtracts the drift of `sec` from `v` using temperatures `t` (an empty cell holds the last
/// valid temperature). Returns the number of samples outside the calibrated range (clamped).
pub fn subtract_drift(sec: &TempSection, t: &[f64], v: &mut [[f64; 3]]) -> usize {
    let mut last = t.iter().copied().find(|x| x.is_finite());
    let mut clamped = 0;
    for (i, s) in v.iter_mut().enumerate() {
        if t.get(i).is_some_and(|x| x.is_finite()) {
            last = Some(t[i]);
        }
        let Some(tc) = last else { continue };
        let (b, c) = sec.bias(tc);
        clamped += usize::from(c);
        for a in 0..3 {
            s[a] -= b[a];
        }
    }
    clamped
}

/// Three columns as samples (NaN where empty), or `None` when a column is missing.
pub fn columns3(rec: &recording::Recording, names: [&str; 3]) -> Option<Vec<[f64; 3]>> {
    let [a, b, c] = rec.require3(names).ok()?;
    Some((0..a.len()).map(|i| [a[i], b[i], c[i]]).collect())
}

/// Inverts eq. (2)/(7)/(9) in place: A' = S⁻¹ A − B.
pub fn correct(sec: &TriadSection, v: &mut [[f64; 3]]) -> Result<()> {
    let t = sec.triad();
    let c = t.correction().context("calibration S is singular")?;
    for s in v.iter_mut() {
        // NaN (no sample) propagates per sample: the output cell stays empty.
        *s = (c * Vector3::from(*s) - t.b).into();
    }
    Ok(())
}

/// Sensor name, its columns, its triad section and its temperature section.
type SensorPlan<'a> = (
    &'a str,
    [&'a str; 3],
    Option<&'a TriadSection>,
    Option<&'a TempSection>,
);

/// Runs `basestation apply`.
pub fn run(args: Args) -> Result<ExitCode> {
    let text = std::fs::read_to_string(&args.cal)
        .with_context(|| format!("reading {}", args.cal.display()))?;
    let cal = CalibrationFile::parse(&text).with_context(|| format!("{}", args.cal.display()))?;
    let mut rec = crate::input::load(&args.input)?;
    let temp = rec.column(&args.temp_column).map(<[f64]>::to_vec);
    let mut done = Vec::new();
    let sensors: [SensorPlan; 3] = [
        (
            "accel",
            columns::ACCEL,
            cal.accel.as_ref(),
            cal.temp.as_ref().and_then(|t| t.accel.as_ref()),
        ),
        (
            "gyro",
            columns::GYRO,
            cal.gyro.as_ref(),
            cal.temp.as_ref().and_then(|t| t.gyro.as_ref()),
        ),
        ("mag", columns::MAG, cal.mag.as_ref(), None),
    ];
    for (name, cols, sec, tsec) in sensors {
        if sec.is_none() && tsec.is_none() {
            continue;
        }
        let Some(mut v) = columns3(&rec, cols) else {
            eprintln!(
                "note: {} has a [{name}] section but {} has no {} columns",
                args.cal.display(),
                args.input.display(),
                cols.join("/")
            );
            continue;
        };
        if let Some(ts) = tsec {
            match &temp {
                Some(t) => {
                    let n = subtract_drift(ts, t, &mut v);
                    if n > 0 {
                        eprintln!(
                            "warning: {name}: {n} samples outside the calibrated temperature range {:.1}–{:.1} °C; drift clamped to the end value",
                            ts.t_min_c, ts.t_max_c
                        );
                    }
                    done.push(format!("temp.{name}"));
                }
                None => eprintln!(
                    "warning: {name}: no `{}` column, the temperature drift is not removed",
                    args.temp_column
                ),
            }
        }
        if let Some(s) = sec {
            correct(s, &mut v)?;
            done.push(name.to_string());
            if name == "mag" {
                rec.set_meta(
                    "mag_unit",
                    match s.field_ut {
                        Some(_) => "uT".to_string(),
                        None => "normalised".to_string(),
                    },
                );
            }
        }
        for (a, col) in cols.iter().enumerate() {
            rec.push_column(col, v.iter().map(|s| s[a]).collect())?;
        }
    }
    if done.is_empty() {
        bail!(
            "{}: none of the calibration's sections matches the columns of {}",
            args.cal.display(),
            args.input.display()
        );
    }
    rec.set_meta(
        "calibrated",
        format!("{} ({})", args.cal.display(), done.join(", ")),
    );
    let tmp = {
        let dir = args
            .out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map(PathBuf::from)
            .unwrap_or_else(|| ".".into());
        let name = args
            .out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        dir.join(format!(".{name}.tmp{}", std::process::id()))
    };
    rec.write_csv(&tmp)?;
    std::fs::rename(&tmp, &args.out).with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "applied {} to {} rows; wrote {}",
        done.join(", "),
        rec.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
