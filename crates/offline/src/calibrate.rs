//! One sensor's error model (paper section IV-A) fitted from a recording, as a section of the
//! calibration file (docs/calibration.md, docs/calibration-format.md).
//!
//! Nothing is written when the fit fails: the whole section is computed and validated first, and
//! [`calibrate_file`] replaces the file atomically (see [`crate::calfile`]).

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use anyhow::{Context, Result, bail};
use calib::accel::{self, AccelOptions};
use calib::detect::{self, DetectorOptions};
use calib::file::{
    CalibrationFile, Provenance, Table3, TempAxis, TempSection, TempSections, TriadSection, rows,
};
use calib::normfit::NormFit;
use calib::temperature::TempFit;
use calib::{Loss, Triad, gyro, mag, temperature};
use nalgebra::{Matrix3, Vector3};
use recording::Recording;

use crate::input::InputOptions;
use crate::notice::{Notice, Notify};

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
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        Self {
            loss: Loss::default(),
            gravity: accel::STANDARD_GRAVITY,
            full_scale: None,
            mag_method: MagMethod::default(),
            field_ut: None,
            gyro_method: GyroMethod::default(),
            detector: DetectorOptions::default(),
            temp_column: recording::columns::TEMP.into(),
            sensor: None,
            tool: format!("microimu offline {}", env!("CARGO_PKG_VERSION")),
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
    let mut cal = crate::calfile::read_or_new(out)?;
    let rec = crate::input::read(input, &InputOptions::default(), notify)?;
    let c = calibrate(kind, &rec, input, &cal, out, opts, notify)?;
    c.merge_into(&mut cal);
    crate::calfile::write(out, &cal)?;
    Ok(c)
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

/// Accelerometer, multi-position norm fit on static-pose means.
pub fn accel(
    rec: &Recording,
    input: &Path,
    opts: &CalibrateOptions,
    notify: Notify,
) -> Result<Calibration> {
    let loss = opts.loss;
    let acc = triples(rec, recording::columns::ACCEL, input)?;
    let rate = rate(rec, input)?;
    let opt = AccelOptions {
        gravity: opts.gravity,
        loss,
        detector: opts.detector,
        full_scale: opts.full_scale,
        ..Default::default()
    };
    let res = accel::calibrate(&acc, rate, rec.column(recording::columns::POSE), &opt)
        .map_err(|e| lib_err(e, input))?;
    let sec = norm_section(
        &res.fit,
        "A = S (A' + B): A measured specific force, A' true, m/s²; S = diag(scale)·Nᵀ with N the \
         unit sensing-axis directions, upper-triangular (x axis = frame x, y axis in the frame's x–y plane); apply: A' = S⁻¹ A − B",
        format!("multi-position norm fit ‖A'ᵢ‖ = g = {} m/s², {} loss, on static-pose means", opts.gravity, loss.name()),
        "m/s^2",
        Table3 {
            metric: "RMS over static poses of ‖A_pose‖ − g (before: nominal scale; after: calibrated), eq. (11)".into(),
            unit: "m/s^2".into(),
            rms_before: res.fit.before.rms,
            rms_after: res.fit.after.rms,
        },
        provenance(rec, input, opts, res.intervals.len(), "static poses"),
    );
    let summary = format!(
        "accel: {} static poses, norm error RMS {:.5} → {:.5} m/s² (leave-one-pose-out {:.5}), loss {}",
        res.intervals.len(),
        res.fit.before.rms,
        res.fit.after.rms,
        res.loo_rms,
        loss.name()
    );
    observability(&sec, notify);
    Ok(Calibration {
        section: Section::Accel(sec),
        summary,
        report: Report::Accel {
            before: res.fit.residuals_before.clone(),
            after: res.fit.residuals.clone(),
        },
    })
}

/// Gyroscope: rotation table (reference vector or its magnitude) or imu_tk's pose-to-pose
/// integration, after removing `existing`'s `[temp.gyro]` drift when the recording has
/// temperatures.
pub fn gyro(
    rec: &Recording,
    input: &Path,
    existing: &CalibrationFile,
    existing_name: &Path,
    opts: &CalibrateOptions,
    notify: Notify,
) -> Result<Calibration> {
    let loss = opts.loss;
    let prov = |items: usize, kind: &str| provenance(rec, input, opts, items, kind);
    let mut g = triples(rec, recording::columns::GYRO, input)?;
    let removed = remove_temperature(
        existing,
        rec,
        &opts.temp_column,
        &mut g,
        TempSensor::Gyro,
        notify,
    );
    if let Some(fs) = opts.full_scale {
        check_full_scale(&g, fs, "gyroscope")?;
    }
    let has_ref = rec.has(&recording::columns::W_REF);
    let method = match opts.gyro_method {
        GyroMethod::Auto if has_ref => GyroMethod::Table,
        GyroMethod::Auto => GyroMethod::ImuTk,
        m => m,
    };
    let note = if removed {
        " after removing the [temp.gyro] drift"
    } else {
        ""
    };
    if let GyroMethod::Table | GyroMethod::TableScalar = method {
        // Empty reference cells mark ramps between table rates: no segment there.
        let [rx, ry, rz] = rec.require3(recording::columns::W_REF)?;
        let r: Vec<[f64; 3]> = (0..rx.len()).map(|i| [rx[i], ry[i], rz[i]]).collect();
        let rate = rate(rec, input)?;
        let segs = gyro::reference_segments(&r, (0.5 * rate) as usize, (0.1 * rate) as usize);
        let means: Vec<[f64; 3]> = segs.iter().map(|s| detect::interval_mean(&g, s)).collect();
        let refs: Vec<[f64; 3]> = segs.iter().map(|s| r[s.start]).collect();
        if method == GyroMethod::Table {
            let f = gyro::fit_table_vector(&means, &refs, loss).map_err(|e| lib_err(e, input))?;
            let summary = format!(
                "gyro (table, reference vector): {} segments, component RMS {:.3} → {:.4} °/s",
                segs.len(),
                f.before.rms.to_degrees(),
                f.after.rms.to_degrees()
            );
            let sec = full_section(
                &f,
                format!(
                    "rotation table, C·Ω̄ − B = ω_ref per segment{note}, {} loss",
                    loss.name()
                ),
                Table3 {
                    metric: "RMS over segments and axes of Ω − ω_ref, eq. (11)".into(),
                    unit: "rad/s".into(),
                    rms_before: f.before.rms,
                    rms_after: f.after.rms,
                },
                prov(segs.len(), "rate segments"),
            );
            observability(&sec, notify);
            return Ok(Calibration {
                section: Section::Gyro(sec),
                summary,
                report: Report::GyroTable {
                    reference: refs.iter().map(|v| Vector3::from(*v).norm()).collect(),
                    before: f.per_item_before.clone(),
                    after: f.per_item_after.clone(),
                },
            });
        }
        let rabs: Vec<f64> = refs.iter().map(|v| Vector3::from(*v).norm()).collect();
        let f = gyro::fit_table_scalar(&means, &rabs, loss).map_err(|e| lib_err(e, input))?;
        let summary = format!(
            "gyro (table, scalar eq. 8): {} segments, norm error RMS {:.3} → {:.4} °/s",
            segs.len(),
            f.before.rms.to_degrees(),
            f.after.rms.to_degrees()
        );
        let sec = norm_section(
            &f,
            GYRO_MODEL_TRI,
            format!(
                "rotation table, ‖Ω'ᵢ‖ = |ω_ref| (paper eq. 8){note}, {} loss",
                loss.name()
            ),
            "rad/s",
            Table3 {
                metric: "RMS over segments of ‖Ω‖ − |ω_ref|, eq. (11)".into(),
                unit: "rad/s".into(),
                rms_before: f.before.rms,
                rms_after: f.after.rms,
            },
            prov(segs.len(), "rate segments"),
        );
        observability(&sec, notify);
        return Ok(Calibration {
            section: Section::Gyro(sec),
            summary,
            report: Report::GyroTable {
                reference: rabs,
                before: f.residuals_before.iter().map(|v| v.abs()).collect(),
                after: f.residuals.iter().map(|v| v.abs()).collect(),
            },
        });
    }
    let Some(acc_sec) = &existing.accel else {
        bail!(
            "{}: the gyro calibration without a rotation table needs the accelerometer calibration: run `basestation calibrate accel {} --out {}` first",
            existing_name.display(),
            input.display(),
            existing_name.display()
        );
    };
    let acc = triples(rec, recording::columns::ACCEL, input)?;
    let t = rec.require(recording::columns::T)?;
    let rate = rate(rec, input)?;
    let intervals = match rec.column(recording::columns::POSE) {
        Some(p) => detect::pose_intervals(p, 1),
        None => {
            detect::static_intervals(&acc, rate, &opts.detector).map_err(|e| lib_err(e, input))?
        }
    };
    let tri = acc_sec.triad();
    let c = tri.correction().context("accelerometer S is singular")?;
    let acc_cal: Vec<[f64; 3]> = acc
        .iter()
        .map(|a| (c * Vector3::from(*a) - tri.b).into())
        .collect();
    let f = gyro::fit_imu_tk(&g, t, &acc_cal, &intervals, loss).map_err(|e| lib_err(e, input))?;
    let summary = format!(
        "gyro (imu_tk, {} transitions): gravity-direction error RMS {:.2}° → {:.3}° (max {:.3}°)",
        f.per_item_after.len(),
        f.before.rms.to_degrees(),
        f.after.rms.to_degrees(),
        f.after.max_abs.to_degrees()
    );
    let sec = full_section(
        &f,
        format!(
            "integration between consecutive static poses matching the calibrated gravity direction (imu_tk){note}; bias = mean rate over the static poses; {} loss; gyro frame aligned to the accelerometer frame",
            loss.name()
        ),
        Table3 {
            metric: "RMS over transitions of the angle between the calibrated gravity direction after the transition and the one before rotated by the integrated gyro".into(),
            unit: "rad".into(),
            rms_before: f.before.rms,
            rms_after: f.after.rms,
        },
        prov(f.per_item_after.len(), "transitions"),
    );
    observability(&sec, notify);
    Ok(Calibration {
        section: Section::Gyro(sec),
        summary,
        report: Report::GyroTransitions {
            before: f.per_item_before.clone(),
            after: f.per_item_after.clone(),
        },
    })
}

/// Magnetometer ellipsoid (hard and soft iron).
pub fn mag(rec: &Recording, input: &Path, opts: &CalibrateOptions) -> Result<Calibration> {
    let m = present_triples(rec, recording::columns::MAG, input)?;
    if let Some(fs) = opts.full_scale {
        check_full_scale(&m, fs, "magnetometer")?;
    }
    if let Some(f) = opts.field_ut
        && !(f.is_finite() && f > 0.0)
    {
        bail!("--field-ut must be a positive number of µT, got {f}");
    }
    let f = match opts.mag_method {
        MagMethod::Svd => mag::fit_svd(&m, opts.field_ut),
        MagMethod::L1 => mag::fit_l1(&m, opts.field_ut),
        MagMethod::Robust => mag::fit_robust(&m, opts.field_ut),
    }
    .map_err(|e| lib_err(e, input))?;
    let unit = if opts.field_ut.is_some() {
        "uT"
    } else {
        "normalised (|M'| = 1)"
    };
    let summary = format!(
        "mag ({:?}{}): {} samples, norm spread std/mean {:.3} % → {:.3} %",
        opts.mag_method,
        if f.constrained {
            ", definiteness constraint active"
        } else {
            ""
        },
        f.n,
        100.0 * f.spread_before,
        100.0 * f.spread
    );
    let sec = TriadSection {
        model: "M = S (M' + B): M measured field (file units), M' true field (norm 1, or field_ut µT); S⁻¹ symmetric positive definite (soft iron), B hard iron in output units; apply: M' = S⁻¹ M − B".into(),
        method: match opts.mag_method {
            MagMethod::Svd => "algebraic ellipsoid fit by SVD (paper eq. 10)".into(),
            MagMethod::Robust => format!(
                "L1 algebraic ellipsoid (linear program, clarabel){}, then geometric Huber and least-squares refinement of ‖S⁻¹M − B‖ = F; {} gross outliers (> {} robust sd) set aside",
                if f.constrained { " with M diagonally dominant" } else { "" },
                f.rejected,
                mag::OUTLIER_SIGMAS
            ),
            MagMethod::L1 => format!(
                "algebraic ellipsoid fit, L1 criterion (linear program, clarabel){}",
                if f.constrained { ", M diagonally dominant" } else { "" }
            ),
        },
        unit: unit.into(),
        s: rows(&f.triad.s),
        b: f.triad.b.into(),
        s_std: rows(&f.s_std),
        b_std: f.b_std.into(),
        axis_scale: f.triad.axis_scales().into(),
        nonorthogonality_rad: f.triad.nonorthogonality().into(),
        field_ut: opts.field_ut,
        fixed: Vec::new(),
        observability: Default::default(),
        residuals: f.after,
        table3: Table3 {
            metric: "RMS over samples of ‖M‖/F − 1 (before: F = mean raw norm; after: F = 1 or field_ut), eq. (11)".into(),
            unit: "1 (relative)".into(),
            rms_before: f.before.rms,
            rms_after: f.after.rms,
        },
        provenance: provenance(rec, input, opts, f.n, "samples"),
    };
    let tri = f.triad;
    let c = tri.correction().context("singular soft-iron matrix")?;
    let calibrated = m
        .iter()
        .map(|x| (c * Vector3::from(*x) - tri.b).into())
        .collect();
    Ok(Calibration {
        section: Section::Mag(sec),
        summary,
        report: Report::Mag { raw: m, calibrated },
    })
}

/// Offset drift of `sensor` against the temperature column (climate chamber, static).
pub fn temperature(
    rec: &Recording,
    input: &Path,
    sensor: TempSensor,
    opts: &CalibrateOptions,
) -> Result<Calibration> {
    let cols = match sensor {
        TempSensor::Gyro => recording::columns::GYRO,
        TempSensor::Accel => recording::columns::ACCEL,
    };
    let v = triples(rec, cols, input)?;
    let t = rec.require(&opts.temp_column)?;
    if let Some(fs) = opts.full_scale {
        check_full_scale(&v, fs, "sensor")?;
    }
    let f = temperature::fit(t, &v, sensor == TempSensor::Accel).map_err(|e| lib_err(e, input))?;
    let unit = if sensor == TempSensor::Gyro {
        "rad/s"
    } else {
        "m/s^2"
    };
    let ax = |a: &temperature::AxisFit| TempAxis {
        knots_c: a.spline.interior.clone(),
        coef: a.spline.coef.clone(),
        cv_rms: a.cv_rms.clone(),
        max_std_error: a.max_std_error,
        residuals: a.after,
    };
    let comb = |g: &dyn Fn(&temperature::AxisFit) -> f64| {
        (f.axes.iter().map(|a| g(a).powi(2)).sum::<f64>() / 3.0).sqrt()
    };
    let (before, after) = (comb(&|a| a.before.rms), comb(&|a| a.after.rms));
    let summary = format!(
        "temp ({sensor:?}): {} samples over {:.1}–{:.1} °C, knots per axis {:?}, offset RMS {:.3e} → {:.3e} {unit}",
        f.n,
        f.t_min,
        f.t_max,
        f.axes
            .iter()
            .map(|a| a.spline.interior.len())
            .collect::<Vec<_>>(),
        before,
        after
    );
    let sec = TempSection {
        model: match sensor {
            TempSensor::Gyro => "O(T) = B + C(T) (eq. 1): raw output at rest = f(T), a cubic B-spline per axis in sensor output units; apply: Ω ← Ω − f(T) before eq. (7) is inverted".into(),
            TempSensor::Accel => "C(T) (eq. 1): change of the raw output at rest with temperature, f(T) − f(reference_c), a cubic B-spline per axis; apply: A ← A − (f(T) − f(reference_c)) before eq. (2) is inverted".into(),
        },
        unit: unit.into(),
        t_min_c: f.t_min,
        t_max_c: f.t_max,
        reference_c: f.reference_c,
        outside_range: "clamp: below t_min_c the value at t_min_c is used, above t_max_c the value at t_max_c; apply warns with the number of clamped samples".into(),
        x: ax(&f.axes[0]),
        y: ax(&f.axes[1]),
        z: ax(&f.axes[2]),
        table3: Table3 {
            metric: "sample-weighted RMS over temperature bins and axes of the static output minus its reference (gyro: 0; accel: f(reference_c)), before and after subtracting the spline".into(),
            unit: unit.into(),
            rms_before: before,
            rms_after: after,
        },
        provenance: provenance(rec, input, opts, f.bins.len(), "temperature bins"),
    };
    Ok(Calibration {
        section: Section::Temp(sensor, sec),
        summary,
        report: Report::Temp {
            fit: Box::new(f),
            unit: unit.to_string(),
        },
    })
}

const GYRO_MODEL_TRI: &str = "Ω = S (Ω' + B) (eq. 7): Ω measured rate after the temperature drift is removed, Ω' true, rad/s; S lower-triangular (norm criterion: x axis = frame x); apply: Ω' = S⁻¹ Ω − B";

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

/// Three columns as samples; an empty cell is an error naming the row.
pub fn triples(rec: &Recording, names: [&str; 3], input: &Path) -> Result<Vec<[f64; 3]>> {
    let [a, b, c] = rec.require3(names)?;
    let v: Vec<[f64; 3]> = (0..a.len()).map(|i| [a[i], b[i], c[i]]).collect();
    if let Some(i) = v.iter().position(|s| s.iter().any(|x| !x.is_finite())) {
        bail!(
            "{}: data row {} has an empty or non-finite {}/{}/{} value; calibration needs complete samples",
            input.display(),
            i + 1,
            names[0],
            names[1],
            names[2]
        );
    }
    Ok(v)
}

/// Three columns as samples, skipping rows where all three are empty ("no sample": the
/// magnetometer runs at 10 Hz beside a 640 Hz IMU); a partly empty row is an error.
pub fn present_triples(rec: &Recording, names: [&str; 3], input: &Path) -> Result<Vec<[f64; 3]>> {
    let [a, b, c] = rec.require3(names)?;
    let mut v = Vec::new();
    for i in 0..a.len() {
        let s = [a[i], b[i], c[i]];
        match s.iter().filter(|x| x.is_nan()).count() {
            0 => v.push(s),
            3 => {}
            _ => bail!(
                "{}: data row {} has only some of {}/{}/{}; a sample needs all three or none",
                input.display(),
                i + 1,
                names[0],
                names[1],
                names[2]
            ),
        }
    }
    Ok(v)
}

fn check_full_scale(v: &[[f64; 3]], fs: f64, what: &str) -> Result<()> {
    let lim = 0.995 * fs;
    if let Some(i) = v.iter().position(|s| s.iter().any(|x| x.abs() >= lim)) {
        bail!(
            "saturated {what} at data row {} (|value| ≥ {lim:.4}, full scale {fs}); re-record within range",
            i + 1
        );
    }
    Ok(())
}

/// Subtracts the stored temperature drift; returns whether it did.
fn remove_temperature(
    cal: &CalibrationFile,
    rec: &Recording,
    column: &str,
    v: &mut [[f64; 3]],
    sensor: TempSensor,
    notify: Notify,
) -> bool {
    let sec = match sensor {
        TempSensor::Gyro => cal.temp.as_ref().and_then(|t| t.gyro.as_ref()),
        TempSensor::Accel => cal.temp.as_ref().and_then(|t| t.accel.as_ref()),
    };
    let (Some(sec), Some(t)) = (sec, rec.column(column)) else {
        return false;
    };
    let clamped = crate::apply::subtract_drift(sec, t, v);
    if clamped > 0 {
        notify(Notice::warning(format!(
            "{clamped} samples outside the calibrated temperature range {:.1}–{:.1} °C (drift clamped)",
            sec.t_min_c, sec.t_max_c
        )));
    }
    true
}

/// The section's observability problems, as warnings.
pub fn observability_warnings(sec: &TriadSection) -> Vec<Notice> {
    let mut out = Vec::new();
    if !sec.fixed.is_empty() {
        out.push(Notice::warning(format!(
            "the data cannot determine {}; held at nominal (add poses/segments that excite them)",
            sec.fixed.join(", ")
        )));
    }
    if !sec.observability.poorly_conditioned.is_empty() {
        out.push(Notice::warning(format!(
            "poorly determined: {}",
            sec.observability.poorly_conditioned.join(", ")
        )));
    }
    out
}

fn observability(sec: &TriadSection, notify: Notify) {
    for n in observability_warnings(sec) {
        notify(n);
    }
}

fn norm_section(
    f: &NormFit,
    model: &str,
    method: String,
    unit: &str,
    table3: Table3,
    provenance: Provenance,
) -> TriadSection {
    triad_section(
        &f.triad,
        &f.s_std,
        &f.b_std,
        model.into(),
        method,
        unit,
        f.fixed.clone(),
        f.observability.clone(),
        f.after,
        table3,
        provenance,
    )
}

fn full_section(
    f: &gyro::FullFit,
    method: String,
    table3: Table3,
    provenance: Provenance,
) -> TriadSection {
    triad_section(
        &f.triad,
        &f.s_std,
        &f.b_std,
        "Ω = S (Ω' + B) (eq. 7): Ω measured rate after the temperature drift is removed, Ω' true, rad/s; S full 3×3 (scale, misalignment and the rotation into the reference frame); apply: Ω' = S⁻¹ Ω − B".into(),
        method,
        "rad/s",
        f.fixed.clone(),
        f.observability.clone(),
        f.after,
        table3,
        provenance,
    )
}

#[allow(clippy::too_many_arguments)]
fn triad_section(
    t: &Triad,
    s_std: &Matrix3<f64>,
    b_std: &Vector3<f64>,
    model: String,
    method: String,
    unit: &str,
    fixed: Vec<String>,
    observability: calib::observability::Observability,
    residuals: calib::stats::ResidualStats,
    table3: Table3,
    provenance: Provenance,
) -> TriadSection {
    TriadSection {
        model,
        method,
        unit: unit.into(),
        s: rows(&t.s),
        b: t.b.into(),
        s_std: rows(s_std),
        b_std: (*b_std).into(),
        axis_scale: t.axis_scales().into(),
        nonorthogonality_rad: t.nonorthogonality().into(),
        field_ut: None,
        fixed,
        observability,
        residuals,
        table3,
        provenance,
    }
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
