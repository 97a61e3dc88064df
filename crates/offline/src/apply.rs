//! A calibration applied to a recording: the sensor columns corrected by every section the
//! calibration file has — first the temperature drift (from the `temp` column), then the inverse
//! of eq. (2)/(7)/(9): true = S⁻¹·measured − B. Other columns and metadata are kept; empty cells
//! stay empty. The daemon's live correction uses the same arithmetic.

use std::path::Path;

use anyhow::{Context, Result, bail};
use calib::file::{CalibrationFile, TempSection, TriadSection};
use nalgebra::Vector3;
use recording::{Recording, columns};

use crate::input::InputOptions;
use crate::notice::{Notice, Notify};

/// Subtracts the drift of `sec` from `v` using temperatures `t` (°C; an empty cell holds the
/// last valid temperature). Returns the number of samples outside the calibrated range
/// (clamped to the end value).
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
pub fn columns3(rec: &Recording, names: [&str; 3]) -> Option<Vec<[f64; 3]>> {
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

/// How to apply a calibration.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ApplyOptions {
    /// Temperature column (°C) for the drift correction.
    pub temp_column: String,
    /// How [`apply_file`] reads its input (foreign units of a CSV file).
    pub input: InputOptions,
}

impl Default for ApplyOptions {
    fn default() -> Self {
        Self {
            temp_column: columns::TEMP.into(),
            input: InputOptions::default(),
        }
    }
}

/// A corrected recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Applied {
    /// The recording with its sensor columns corrected and metadata `calibrated` (and
    /// `mag_unit` when the magnetometer was corrected) set.
    pub recording: Recording,
    /// Sections applied, in order (`temp.accel`, `accel`, `temp.gyro`, `gyro`, `mag`).
    pub sections: Vec<String>,
}

/// Sensor name, its columns, its triad section and its temperature section.
type SensorPlan<'a> = (
    &'a str,
    [&'a str; 3],
    Option<&'a TriadSection>,
    Option<&'a TempSection>,
);

/// Applies `cal` (named `cal_name` in messages and metadata) to `rec` (named `input`). Sections
/// whose columns the recording lacks are skipped with a note; none applying is an error.
pub fn apply(
    cal: &CalibrationFile,
    cal_name: &Path,
    mut rec: Recording,
    input: &Path,
    opts: &ApplyOptions,
    notify: Notify,
) -> Result<Applied> {
    let temp = rec.column(&opts.temp_column).map(<[f64]>::to_vec);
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
            notify(Notice::note(format!(
                "{} has a [{name}] section but {} has no {} columns",
                cal_name.display(),
                input.display(),
                cols.join("/")
            )));
            continue;
        };
        if let Some(ts) = tsec {
            match &temp {
                Some(t) => {
                    let n = subtract_drift(ts, t, &mut v);
                    if n > 0 {
                        notify(Notice::warning(format!(
                            "{name}: {n} samples outside the calibrated temperature range {:.1}–{:.1} °C; drift clamped to the end value",
                            ts.t_min_c, ts.t_max_c
                        )));
                    }
                    done.push(format!("temp.{name}"));
                }
                None => notify(Notice::warning(format!(
                    "{name}: no `{}` column, the temperature drift is not removed",
                    opts.temp_column
                ))),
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
            cal_name.display(),
            input.display()
        );
    }
    rec.set_meta(
        "calibrated",
        format!("{} ({})", cal_name.display(), done.join(", ")),
    );
    Ok(Applied {
        recording: rec,
        sections: done,
    })
}

/// Reads the calibration file `cal` and the recording `input`, applies the one to the other and
/// writes the result to `out` as CSV (atomically, so `out` may be `input`).
pub fn apply_file(
    cal: &Path,
    input: &Path,
    out: &Path,
    opts: &ApplyOptions,
    notify: Notify,
) -> Result<Applied> {
    recording::output::check_outputs(&[cal, input], &[out])?;
    let file = crate::calfile::read(cal)?;
    let rec = crate::input::read(input, &opts.input, notify)?;
    let applied = apply(&file, cal, rec, input, opts, notify)?;
    applied.recording.write_csv(out)?;
    Ok(applied)
}
