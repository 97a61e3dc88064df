//! The calibration file (TOML, versioned): one section per sensor, parameters in the paper's
//! convention `measured = S (true + B)`, with standard errors, residuals, the Table III figures
//! and provenance. Format description: `docs/calibration-format.md`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::observability::Observability;
use crate::spline::CubicSpline;
use crate::stats::ResidualStats;
use crate::triad::Triad;

/// Value of the `format` key.
pub const FORMAT: &str = "microimu-calibration";
/// Current format version.
pub const VERSION: u32 = 1;

/// Errors reading or writing a calibration file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// TOML syntax or schema error (message includes line and column).
    #[error("{0}")]
    Parse(String),
    /// Wrong `format` or unsupported `version`.
    #[error("not a microimu calibration file version {VERSION}: {0}")]
    Format(String),
    /// A value that would make the model unusable (non-finite, singular S).
    #[error("invalid calibration: {0}")]
    Invalid(String),
}

/// Where a section came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Provenance {
    /// Input file as given on the command line.
    pub input: String,
    /// Samples in the input.
    pub samples: usize,
    /// Poses / segments / transitions / bins used by the fit.
    pub items: usize,
    /// What `items` counts.
    pub items_kind: String,
    /// Creation time, UTC (RFC 3339).
    pub created_utc: String,
    /// Program and version that wrote the section.
    pub tool: String,
}

/// The paper's Table III for one sensor: RMS of the deviation from the reference, eq. (11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Table3 {
    /// What is compared with what.
    pub metric: String,
    /// Unit of the two figures.
    pub unit: String,
    /// RMS before calibration.
    pub rms_before: f64,
    /// RMS after calibration.
    pub rms_after: f64,
}

/// One triad sensor (accelerometer, gyroscope, magnetometer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TriadSection {
    /// The model in words.
    pub model: String,
    /// Method and criterion used.
    pub method: String,
    /// Unit of the true quantity (and of B).
    pub unit: String,
    /// S, row-major (dimensionless for accel/gyro; raw units per output unit for the magnetometer).
    #[serde(rename = "S")]
    pub s: [[f64; 3]; 3],
    /// B, in `unit`.
    #[serde(rename = "B")]
    pub b: [f64; 3],
    /// Standard errors of S.
    #[serde(rename = "S_std")]
    pub s_std: [[f64; 3]; 3],
    /// Standard errors of B.
    #[serde(rename = "B_std")]
    pub b_std: [f64; 3],
    /// Scale factor per sensing axis (row norms of S).
    pub axis_scale: [f64; 3],
    /// 90° minus the angle between sensing axes (x,y), (x,z), (y,z), rad.
    pub nonorthogonality_rad: [f64; 3],
    /// Magnetometer only: field strength the output is scaled to, µT (absent: ‖M'‖ = 1).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub field_ut: Option<f64>,
    /// Parameters held at nominal because the data could not determine them.
    pub fixed: Vec<String>,
    /// Observability report.
    pub observability: Observability,
    /// Residuals after the fit (unit given in `table3.unit`).
    pub residuals: ResidualStats,
    /// Eq. (11) before/after.
    pub table3: Table3,
    /// Provenance.
    pub provenance: Provenance,
}

impl TriadSection {
    /// A section holding only the error model `t` (S and B), without fit statistics or
    /// provenance: what `apply` and the live correction need, e.g. in their tests.
    pub fn from_triad(t: &Triad) -> Self {
        Self {
            model: String::new(),
            method: String::new(),
            unit: String::new(),
            s: rows(&t.s),
            b: t.b.into(),
            s_std: [[0.0; 3]; 3],
            b_std: [0.0; 3],
            axis_scale: [1.0; 3],
            nonorthogonality_rad: [0.0; 3],
            field_ut: None,
            fixed: Vec::new(),
            observability: Default::default(),
            residuals: Default::default(),
            table3: Default::default(),
            provenance: Default::default(),
        }
    }

    /// The error model.
    pub fn triad(&self) -> Triad {
        Triad {
            s: Matrix3::from_fn(|i, j| self.s[i][j]),
            b: Vector3::from(self.b),
        }
    }
}

/// Temperature drift of one axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TempAxis {
    /// Interior knots, °C.
    pub knots_c: Vec<f64>,
    /// Cubic B-spline coefficients (sensor units), `knots_c.len() + 4` of them.
    pub coef: Vec<f64>,
    /// Cross-validated RMS per candidate number of interior knots (−1: candidate not fittable).
    pub cv_rms: Vec<f64>,
    /// Largest standard error of the curve over the range.
    pub max_std_error: f64,
    /// Residuals of the temperature-bin means after the fit.
    pub residuals: ResidualStats,
}

/// Temperature drift of a sensor's offset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TempSection {
    /// The model in words.
    pub model: String,
    /// Unit of the offsets.
    pub unit: String,
    /// Calibrated range, °C.
    pub t_min_c: f64,
    /// Calibrated range, °C.
    pub t_max_c: f64,
    /// If present the correction is f(T) − f(reference); absent, f(T) is the whole offset.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reference_c: Option<f64>,
    /// What happens outside the range.
    pub outside_range: String,
    /// x axis.
    pub x: TempAxis,
    /// y axis.
    pub y: TempAxis,
    /// z axis.
    pub z: TempAxis,
    /// Eq. (11) before/after.
    pub table3: Table3,
    /// Provenance.
    pub provenance: Provenance,
}

impl TempSection {
    /// Offset to subtract from the raw output at `t_c` and whether `t_c` was clamped.
    pub fn bias(&self, t_c: f64) -> ([f64; 3], bool) {
        let sp = |a: &TempAxis| CubicSpline {
            lo: self.t_min_c,
            hi: self.t_max_c,
            interior: a.knots_c.clone(),
            coef: a.coef.clone(),
        };
        let s = [sp(&self.x), sp(&self.y), sp(&self.z)];
        crate::temperature::bias_from(&s, self.t_min_c, self.t_max_c, self.reference_c, t_c)
    }
}

/// Temperature sections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TempSections {
    /// Gyroscope offset drift.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub gyro: Option<TempSection>,
    /// Accelerometer offset drift.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub accel: Option<TempSection>,
}

/// A whole calibration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`] when written by this version.
    pub version: u32,
    /// Accelerometer.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub accel: Option<TriadSection>,
    /// Gyroscope.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub gyro: Option<TriadSection>,
    /// Magnetometer.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub mag: Option<TriadSection>,
    /// Temperature drift.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub temp: Option<TempSections>,
}

impl Default for CalibrationFile {
    fn default() -> Self {
        CalibrationFile {
            format: FORMAT.into(),
            version: VERSION,
            accel: None,
            gyro: None,
            mag: None,
            temp: None,
        }
    }
}

fn check_finite_value(v: &toml::Value, path: &str) -> Result<(), FileError> {
    match v {
        toml::Value::Float(f) if !f.is_finite() => {
            Err(FileError::Invalid(format!("{path} is {f}")))
        }
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| check_finite_value(x, &format!("{path}[{i}]"))),
        toml::Value::Table(t) => t.iter().try_for_each(|(k, x)| {
            check_finite_value(
                x,
                &if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                },
            )
        }),
        _ => Ok(()),
    }
}

impl CalibrationFile {
    /// Parses and validates a calibration file's text.
    pub fn parse(text: &str) -> Result<CalibrationFile, FileError> {
        let value: toml::Value =
            toml::from_str(text).map_err(|e| FileError::Parse(e.to_string()))?;
        check_finite_value(&value, "")?;
        let f: CalibrationFile =
            toml::from_str(text).map_err(|e| FileError::Parse(e.to_string()))?;
        if f.format != FORMAT {
            return Err(FileError::Format(format!("format = {:?}", f.format)));
        }
        if f.version != VERSION {
            return Err(FileError::Format(format!("version = {}", f.version)));
        }
        f.validate()?;
        Ok(f)
    }

    /// Checks the invariants apply relies on: finite numbers, invertible S, spline sizes.
    pub fn validate(&self) -> Result<(), FileError> {
        for (name, s) in [
            ("accel", &self.accel),
            ("gyro", &self.gyro),
            ("mag", &self.mag),
        ] {
            if let Some(s) = s {
                let t = s.triad();
                let det = t.s.determinant();
                if !(det.is_finite() && det.abs() > 1e-12) {
                    return Err(FileError::Invalid(format!(
                        "[{name}] S is singular (det {det})"
                    )));
                }
                if name == "mag" && det <= 0.0 {
                    return Err(FileError::Invalid(
                        "[mag] S has negative determinant (a reflection)".into(),
                    ));
                }
            }
        }
        if let Some(t) = &self.temp {
            for (name, s) in [("temp.gyro", &t.gyro), ("temp.accel", &t.accel)] {
                if let Some(s) = s {
                    if !(s.t_max_c > s.t_min_c) {
                        return Err(FileError::Invalid(format!(
                            "[{name}] t_max_c must exceed t_min_c"
                        )));
                    }
                    for (ax, a) in [("x", &s.x), ("y", &s.y), ("z", &s.z)] {
                        if a.coef.len() != a.knots_c.len() + 4 {
                            return Err(FileError::Invalid(format!(
                                "[{name}.{ax}] needs knots + 4 coefficients, has {} knots and {} coefficients",
                                a.knots_c.len(),
                                a.coef.len()
                            )));
                        }
                        if a.knots_c.windows(2).any(|w| !(w[1] >= w[0]))
                            || a.knots_c
                                .iter()
                                .any(|k| !(*k > s.t_min_c && *k < s.t_max_c))
                        {
                            return Err(FileError::Invalid(format!(
                                "[{name}.{ax}] knots must be increasing and inside the range"
                            )));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Serialises, refusing non-finite values (a calibration file never contains NaN).
    pub fn to_toml(&self) -> Result<String, FileError> {
        self.validate()?;
        let value = toml::Value::try_from(self).map_err(|e| FileError::Invalid(e.to_string()))?;
        check_finite_value(&value, "")?;
        toml::to_string(self).map_err(|e| FileError::Invalid(e.to_string()))
    }
}

/// Converts a matrix to rows.
pub fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    // `+ 0.0` turns −0.0 (from inverting a triangular matrix) into 0.0 in the file.
    let e = |i: usize, j: usize| m[(i, j)] + 0.0;
    [
        [e(0, 0), e(0, 1), e(0, 2)],
        [e(1, 0), e(1, 1), e(1, 2)],
        [e(2, 0), e(2, 1), e(2, 2)],
    ]
}

/// RFC 3339 UTC timestamp of a UNIX time in seconds (civil-from-days, H. Hinnant's algorithm).
pub fn rfc3339_utc(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let secs = unix_s % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        secs / 3600,
        secs % 3600 / 60,
        secs % 60
    )
}
