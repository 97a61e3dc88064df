//! One sensor's error model (paper section IV-A) fitted from a recording, as a section of the
//! calibration file (docs/calibration.md, docs/calibration-format.md).
//!
//! Nothing is written when the fit fails: the whole section is computed and validated first, and
//! [`calibrate_file`] replaces the file atomically (see [`crate::calfile`]).

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use anyhow::{Context, Result, bail};
use calib::Loss;
use calib::accel::STANDARD_GRAVITY;
use calib::detect::DetectorOptions;
use calib::file::{CalibrationFile, Provenance, TempSection, TempSections, TriadSection};
use calib::temperature::TempFit;
use recording::Recording;

use crate::input::InputOptions;
use crate::notice::Notify;

mod columns;
mod drift;
mod inertial;
mod magnetic;
mod section;

pub use columns::{present_triples, triples};
pub use drift::temperature;
pub use inertial::{accel, gyro};
pub use magnetic::mag;
pub use section::observability_warnings;

/// Which sensor to calibrate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Accelerometer, multi-position (static poses found automatically or from `pose`).
    Accel,
    /// Gyroscope: rotation table (`wx_ref…` columns) or imu_tk's pose-to-pose integration.
    Gyro,
    /// Magnetometer ellipsoid (rotation about all axes).
    Mag,
    /// Offset drift against temperature (climate chamber, static), for a [`TempSensor`].
    Temp,
}

/// Sensor of a temperature calibration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TempSensor {
    /// Gyroscope: the spline is the whole offset.
    Gyro,
    /// Accelerometer: the spline's change from the mean temperature (gravity stays in the output).
    Accel,
}

/// Magnetometer criterion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MagMethod {
    /// L1 algebraic start (clarabel LP), geometric refinement, gross outliers set aside.
    #[default]
    Robust,
    /// Algebraic L1 only (linear program, clarabel).
    L1,
    /// The paper's algebraic least squares by SVD.
    Svd,
}

/// Gyroscope method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GyroMethod {
    /// `Table` when the recording has `wx_ref wy_ref wz_ref`, else `ImuTk`.
    #[default]
    Auto,
    /// Rotation table with the reference rate vector (full 3×3 S).
    Table,
    /// Rotation table with only |ω_ref| (paper eq. 8; S lower-triangular).
    TableScalar,
    /// Integrate between static poses, match the calibrated gravity direction (needs [accel]).
    ImuTk,
}

/// Names as on a command line: `accel`, `gyro`, `mag`, `temp`; `robust`, `l1`, `svd`;
/// `auto`, `table`, `table-scalar`, `imu-tk`.
macro_rules! named {
    ($t:ty, $what:literal, $($v:ident = $n:literal),+) => {
        impl $t {
            /// The name as on a command line.
            pub fn name(self) -> &'static str {
                match self { $(Self::$v => $n),+ }
            }
        }
        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }
        impl FromStr for $t {
            type Err = anyhow::Error;
            fn from_str(s: &str) -> Result<Self> {
                match s {
                    $($n => Ok(Self::$v),)+
                    _ => bail!("unknown {} {s:?} (one of: {})", $what, [$($n),+].join(", ")),
                }
            }
        }
    };
}
named!(
    Kind,
    "sensor",
    Accel = "accel",
    Gyro = "gyro",
    Mag = "mag",
    Temp = "temp"
);
named!(
    TempSensor,
    "temperature sensor",
    Gyro = "gyro",
    Accel = "accel"
);
named!(
    MagMethod,
    "magnetometer method",
    Robust = "robust",
    L1 = "l1",
    Svd = "svd"
);
named!(
    GyroMethod,
    "gyroscope method",
    Auto = "auto",
    Table = "table",
    TableScalar = "table-scalar",
    ImuTk = "imu-tk"
);

/// How to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateOptions {
    /// Loss for accel and gyro fits.
    pub loss: Loss,
    /// Local gravity, m/s².
    pub gravity: f64,
    /// Sensor full scale (m/s², rad/s or µT): samples within 0.5 % of it are refused as saturated.
    pub full_scale: Option<f64>,
    /// Magnetometer criterion.
    pub mag_method: MagMethod,
    /// Scale the calibrated magnetometer to this field strength, µT (`None`: ‖M'‖ = 1).
    pub field_ut: Option<f64>,
    /// Gyroscope method.
    pub gyro_method: GyroMethod,
    /// Static-pose detector.
    pub detector: DetectorOptions,
    /// Temperature column (°C) for `temp` and for removing the drift before `gyro`.
    pub temp_column: String,
    /// For [`Kind::Temp`]: which sensor's offset drift.
    pub sensor: Option<TempSensor>,
    /// Recorded in the section's provenance as the tool that made it.
    pub tool: String,
    /// How [`calibrate_file`] reads its input (foreign units of a CSV file).
    pub input: InputOptions,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        Self {
            loss: Loss::default(),
            gravity: STANDARD_GRAVITY,
            full_scale: None,
            mag_method: MagMethod::default(),
            field_ut: None,
            gyro_method: GyroMethod::default(),
            detector: DetectorOptions::default(),
            temp_column: recording::columns::TEMP.into(),
            sensor: None,
            tool: format!("microimu offline {}", env!("CARGO_PKG_VERSION")),
            input: Default::default(),
        }
    }
}

/// The fitted section, ready to merge into a calibration file.
#[derive(Debug, Clone, PartialEq)]
pub enum Section {
    /// `[accel]`.
    Accel(TriadSection),
    /// `[gyro]`.
    Gyro(TriadSection),
    /// `[mag]`.
    Mag(TriadSection),
    /// `[temp.gyro]` or `[temp.accel]`.
    Temp(TempSensor, TempSection),
}

/// What a calibration report figure shows (drawn by the `plots` crate).
#[derive(Debug, Clone)]
pub enum Report {
    /// Norm error per static pose, m/s².
    Accel {
        /// Before calibration.
        before: Vec<f64>,
        /// After.
        after: Vec<f64>,
    },
    /// Error per table segment (rad/s) against the reference rate magnitude.
    GyroTable {
        /// |ω_ref| per segment, rad/s.
        reference: Vec<f64>,
        /// Error before, rad/s.
        before: Vec<f64>,
        /// Error after, rad/s.
        after: Vec<f64>,
    },
    /// Gravity-direction error per transition, rad.
    GyroTransitions {
        /// Before.
        before: Vec<f64>,
        /// After.
        after: Vec<f64>,
    },
    /// Magnetometer samples (file units before, calibrated units after).
    Mag {
        /// Raw.
        raw: Vec<[f64; 3]>,
        /// Calibrated.
        calibrated: Vec<[f64; 3]>,
    },
    /// Temperature drift.
    Temp {
        /// The fit.
        fit: Box<TempFit>,
        /// Sensor unit.
        unit: String,
    },
}

/// One sensor's calibration.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The section.
    pub section: Section,
    /// One line saying what was fitted and how well.
    pub summary: String,
    /// The data of the report figure.
    pub report: Report,
}

impl Calibration {
    /// Puts the section into `cal`, replacing that sensor's section and keeping every other.
    pub fn merge_into(&self, cal: &mut CalibrationFile) {
        match &self.section {
            Section::Accel(s) => cal.accel = Some(s.clone()),
            Section::Gyro(s) => cal.gyro = Some(s.clone()),
            Section::Mag(s) => cal.mag = Some(s.clone()),
            Section::Temp(sensor, s) => {
                let temp = cal.temp.get_or_insert_with(TempSections::default);
                match sensor {
                    TempSensor::Gyro => temp.gyro = Some(s.clone()),
                    TempSensor::Accel => temp.accel = Some(s.clone()),
                }
            }
        }
    }
}

/// Fits `kind` from the recording `input` and creates or updates only that sensor's section of
/// the calibration file `out`. Nothing is written when the fit fails.
pub fn calibrate_file(
    kind: Kind,
    input: &Path,
    out: &Path,
    opts: &CalibrateOptions,
    notify: Notify,
) -> Result<Calibration> {
    // The calibration file `out` may exist: it is merged into, through a temporary file.
    recording::output::check_outputs(&[input], &[out])?;
    let mut cal = crate::calfile::read_or_new(out)?;
    let rec = crate::input::read(input, &opts.input, notify)?;
    let c = calibrate(kind, &rec, input, &cal, out, opts, notify)?;
    c.merge_into(&mut cal);
    crate::calfile::write(out, &cal)?;
    Ok(c)
}

/// Refuses options no fit can use (before any work).
fn check_options(o: &CalibrateOptions) -> Result<()> {
    use crate::checks::{gravity, non_negative, positive, positive_opt};
    gravity(o.gravity)?;
    positive_opt("--full-scale", o.full_scale, "(sensor units)")?;
    positive_opt("--field-ut", o.field_ut, "µT")?;
    positive("--window", o.detector.window_s, "s")?;
    positive("--threshold", o.detector.k, "")?;
    positive_opt("--init-rest", o.detector.init_s, "s")?;
    non_negative("--min-pose", o.detector.min_duration_s, "s")?;
    Ok(())
}

/// Fits `kind` from `rec` (named `input` in messages and provenance). `existing` is the
/// calibration being updated (named `existing_name`): the gyroscope uses its `[temp.gyro]` and,
/// for the imu_tk method, its `[accel]` section.
pub fn calibrate(
    kind: Kind,
    rec: &Recording,
    input: &Path,
    existing: &CalibrationFile,
    existing_name: &Path,
    opts: &CalibrateOptions,
    notify: Notify,
) -> Result<Calibration> {
    if rec.is_empty() {
        bail!("{}: recording has no samples", input.display());
    }
    check_options(opts)?;
    match kind {
        Kind::Accel => accel(rec, input, opts, notify),
        Kind::Gyro => gyro(rec, input, existing, existing_name, opts, notify),
        Kind::Mag => mag(rec, input, opts),
        Kind::Temp => {
            let Some(sensor) = opts.sensor else {
                bail!("`calibrate temp` needs --sensor gyro or --sensor accel");
            };
            temperature(rec, input, sensor, opts)
        }
    }
}

fn provenance(
    rec: &Recording,
    input: &Path,
    opts: &CalibrateOptions,
    items: usize,
    kind: &str,
) -> Provenance {
    Provenance {
        input: input.display().to_string(),
        samples: rec.len(),
        items,
        items_kind: kind.to_string(),
        created_utc: calib::file::rfc3339_utc(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        ),
        tool: opts.tool.clone(),
    }
}

fn lib_err(e: calib::Error, input: &Path) -> anyhow::Error {
    anyhow::anyhow!("{}: {e}", input.display())
}

fn rate(rec: &Recording, input: &Path) -> Result<f64> {
    rec.rate_hz().with_context(|| {
        format!(
            "{}: no `# rate_hz=` metadata and no usable `t` column",
            input.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAG: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../calib/tests/data/mag_icm20948.csv"
    );

    fn run(kind: Kind, input: &Path, out: &Path, opts: &CalibrateOptions) -> Result<Calibration> {
        calibrate_file(kind, input, out, opts, &mut crate::notice::ignore)
    }

    #[test]
    fn mag_then_apply_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let cal = dir.path().join("cal.toml");
        let opts = CalibrateOptions {
            field_ut: Some(49.9),
            ..Default::default()
        };
        run(Kind::Mag, MAG.as_ref(), &cal, &opts).unwrap();
        let f = CalibrationFile::parse(&std::fs::read_to_string(&cal).unwrap()).unwrap();
        let m = f.mag.as_ref().unwrap();
        assert!(m.table3.rms_after < 0.1 * m.table3.rms_before);
        assert!(m.triad().s.determinant() > 0.0);
        let out = dir.path().join("out.csv");
        crate::apply::apply_file(
            &cal,
            MAG.as_ref(),
            &out,
            &Default::default(),
            &mut crate::notice::ignore,
        )
        .unwrap();
        let rec = crate::input::read_csv(&out, None).unwrap();
        let [x, y, z] = rec.require3(recording::columns::MAG).unwrap();
        let n: Vec<f64> = (0..x.len())
            .map(|i| (x[i] * x[i] + y[i] * y[i] + z[i] * z[i]).sqrt())
            .collect();
        let mean = n.iter().sum::<f64>() / n.len() as f64;
        assert!((mean - 49.9).abs() < 0.2, "mean corrected field {mean} µT");
        assert_eq!(rec.meta("mag_unit"), Some("uT"));
    }

    #[test]
    fn bad_input_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let cal = dir.path().join("cal.toml");
        let d = CalibrateOptions::default();
        // Planar magnetometer data: rotation about z only.
        let planar = dir.path().join("planar.csv");
        let mut text = String::from("mx,my,mz\n");
        for i in 0..100 {
            let a = i as f64 * 0.07;
            text += &format!("{},{},20\n", 40.0 * a.cos(), 40.0 * a.sin());
        }
        std::fs::write(&planar, text).unwrap();
        let e = run(Kind::Mag, &planar, &cal, &d).unwrap_err();
        assert!(format!("{e:#}").contains("plane"), "{e:#}");
        assert!(!cal.exists());
        // Missing columns.
        let e = run(Kind::Accel, MAG.as_ref(), &cal, &d).unwrap_err();
        assert!(format!("{e:#}").contains("ax"), "{e:#}");
        // An empty cell in a used column.
        let holes = dir.path().join("holes.csv");
        std::fs::write(&holes, "mx,my,mz\n1,2,3\n4,,6\n").unwrap();
        let e = run(Kind::Mag, &holes, &cal, &d).unwrap_err();
        assert!(format!("{e:#}").contains("row 2"), "{e:#}");
        // gyro without a table and without [accel].
        let e = run(Kind::Gyro, MAG.as_ref(), &cal, &d).unwrap_err();
        assert!(!format!("{e:#}").is_empty());
        // temp without a sensor.
        let e = run(Kind::Temp, MAG.as_ref(), &cal, &d).unwrap_err();
        assert!(format!("{e:#}").contains("--sensor"), "{e:#}");
        assert!(!cal.exists());
        // A file that is not a calibration is never overwritten.
        std::fs::write(&cal, "hello = 1\n").unwrap();
        assert!(run(Kind::Mag, MAG.as_ref(), &cal, &d).is_err());
        assert_eq!(std::fs::read_to_string(&cal).unwrap(), "hello = 1\n");
    }

    #[test]
    fn names_read_back() {
        for k in [Kind::Accel, Kind::Gyro, Kind::Mag, Kind::Temp] {
            assert_eq!(k.to_string().parse::<Kind>().unwrap(), k);
        }
        for m in [
            GyroMethod::Auto,
            GyroMethod::Table,
            GyroMethod::TableScalar,
            GyroMethod::ImuTk,
        ] {
            assert_eq!(m.to_string().parse::<GyroMethod>().unwrap(), m);
        }
        assert_eq!("svd".parse::<MagMethod>().unwrap(), MagMethod::Svd);
        assert!("furlong".parse::<MagMethod>().is_err());
    }
}
