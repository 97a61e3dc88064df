//! Calibration: `calibrate_accel`, `calibrate_gyro`, `calibrate_mag`, `calibrate_temperature`
//! (each `offline::calibrate::calibrate`, the function behind `basestation calibrate`), their
//! sections (`TriadSection`, `TemperatureSection`) and the whole file (`Calibration`: the same
//! TOML the CLI reads and writes, through `offline::calfile`; applied by `offline::apply`).

use std::path::{Path, PathBuf};

use calib::Loss;
use calib::detect::DetectorOptions;
use calib::file::{CalibrationFile, TempSection, TempSections, TriadSection as FileTriad};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use offline::calibrate::{
    self as lib, CalibrateOptions, GyroMethod, Kind, MagMethod, Report, Section, TempSensor,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array1, array2, input, view1, view2};
use crate::error::{error, library};
use crate::rec::{Recording, path_arg};

/// What an in-memory calibration is called in messages and in a corrected recording's
/// `calibrated` metadata.
const IN_MEMORY: &str = "calibration (in memory)";

/// The tool a section's provenance names.
fn tool() -> String {
    format!("microimu (Python) {}", env!("CARGO_PKG_VERSION"))
}

/// A serialisable value (provenance, statistics) as plain Python objects.
fn plain<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let j = serde_json::to_value(v).map_err(|e| error(e.to_string()))?;
    json(py, &j)
}

fn json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(f)) => f.into_pyobject(py)?.into_any(),
            _ => py.None().into_bound(py),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn matrix<'py>(py: Python<'py>, m: &[[f64; 3]; 3]) -> Bound<'py, PyArray2<f64>> {
    array2(py, m)
}

fn vector<'py>(py: Python<'py>, v: &[f64; 3]) -> Bound<'py, PyArray1<f64>> {
    array1(py, v.to_vec())
}

/// An (N, 3) argument as samples; NaN is kept (it marks "no sample" and stays NaN).
fn samples3(obj: &Bound<'_, PyAny>, name: &str, what: &str) -> PyResult<Vec<[f64; 3]>> {
    let a = input(obj, name)?;
    let v = view2(&a, name, 3, what, true)?;
    Ok(v.outer_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

fn rows3<'py>(py: Python<'py>, v: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let a = Array2::from_shape_fn((v.len(), 3), |(i, j)| v[i][j]);
    a.into_pyarray(py)
}

/// One sensor's error model A = S (A' + B) (paper eq. 2, 7, 9): a section of a calibration
/// file, as fitted (with its summary and report data) or as read from a file.
///
/// Units are those of the sensor (`unit`): m/s² (accel), rad/s (gyro), the file's units (mag:
/// B is in the output units, µT with field_ut, else normalised).
#[pyclass(module = "microimu", frozen)]
pub struct TriadSection {
    sensor: &'static str,
    sec: FileTriad,
    summary: Option<String>,
    report: Option<Report>,
    notices: Vec<String>,
}

#[pymethods]
impl TriadSection {
    /// "accel", "gyro" or "mag".
    #[getter]
    fn sensor(&self) -> &'static str {
        self.sensor
    }

    /// S, shape (3, 3): scale factors, misalignment (and for the gyro the rotation into the
    /// reference frame), dimensionless.
    #[getter(S)]
    fn s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, &self.sec.s)
    }

    /// B, shape (3,): offset in the sensor's unit (`unit`).
    #[getter(B)]
    fn b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.sec.b)
    }

    /// Standard errors of S, shape (3, 3) (0 for terms held fixed).
    #[getter(S_std)]
    fn s_std<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, &self.sec.s_std)
    }

    /// Standard errors of B, shape (3,), in `unit`.
    #[getter(B_std)]
    fn b_std<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.sec.b_std)
    }

    /// Scale factor of each axis, shape (3,) (norms of S's rows), dimensionless.
    #[getter]
    fn axis_scale<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.sec.axis_scale)
    }

    /// Non-orthogonality of the axis pairs (xy, xz, yz), rad, shape (3,).
    #[getter]
    fn nonorthogonality<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.sec.nonorthogonality_rad)
    }

    /// The field strength the magnetometer is scaled to, µT (None: ‖M'‖ = 1, or not a mag).
    #[getter]
    fn field_ut(&self) -> Option<f64> {
        self.sec.field_ut
    }

    /// The unit of B and of the corrected output ("m/s^2", "rad/s", "uT", …).
    #[getter]
    fn unit(&self) -> &str {
        &self.sec.unit
    }

    /// The model in words, with how it is applied.
    #[getter]
    fn model(&self) -> &str {
        &self.sec.model
    }

    /// How it was fitted.
    #[getter]
    fn method(&self) -> &str {
        &self.sec.method
    }

    /// Terms the data could not determine (held at nominal).
    #[getter]
    fn fixed(&self) -> Vec<String> {
        self.sec.fixed.clone()
    }

    /// condition_number, unobservable and poorly_conditioned terms of the fit.
    #[getter]
    fn observability<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        plain(py, &self.sec.observability)
    }

    /// Residuals after the fit: n, rms, mean, max_abs (in the unit of `table3`).
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        plain(py, &self.sec.residuals)
    }

    /// The paper's Table III figure: metric, unit, rms_before, rms_after.
    #[getter]
    fn table3<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        plain(py, &self.sec.table3)
    }

    /// Where it came from: input, samples, items, items_kind, created_utc, tool.
    #[getter]
    fn provenance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        plain(py, &self.sec.provenance)
    }

    /// One line saying what was fitted and how well (None when read from a file).
    #[getter]
    fn summary(&self) -> Option<String> {
        self.summary.clone()
    }

    /// The fit's warnings (terms the data cannot determine), as text.
    #[getter]
    fn notices(&self) -> Vec<String> {
        self.notices.clone()
    }

    /// The data of the report figure (None when read from a file): accel: "before", "after"
    /// (norm error per static pose, m/s²); gyro table: "reference" (|ω_ref| per segment),
    /// "before", "after" (rad/s); gyro imu_tk: "before", "after" (gravity-direction error per
    /// transition, rad); mag: "raw", "calibrated" (samples, (N, 3)).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(r) = &self.report else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        match r {
            Report::Accel { before, after } | Report::GyroTransitions { before, after } => {
                d.set_item("before", array1(py, before.clone()))?;
                d.set_item("after", array1(py, after.clone()))?;
            }
            Report::GyroTable {
                reference,
                before,
                after,
            } => {
                d.set_item("reference", array1(py, reference.clone()))?;
                d.set_item("before", array1(py, before.clone()))?;
                d.set_item("after", array1(py, after.clone()))?;
            }
            Report::Mag { raw, calibrated } => {
                d.set_item("raw", rows3(py, raw))?;
                d.set_item("calibrated", rows3(py, calibrated))?;
            }
            Report::Temp { .. } => {}
        }
        Ok(Some(d))
    }

    /// The corrected samples A' = S⁻¹ A − B of measured samples `x` (shape (N, 3) or (3,), in
    /// the sensor's file units), shape (N, 3); a NaN row stays NaN. The same arithmetic as
    /// Calibration.apply (offline::apply::correct), without the temperature drift.
    fn apply<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut v = samples3(x, "x", "sensor samples x, y, z")?;
        offline::apply::correct(&self.sec, &mut v).map_err(|e| library(&e))?;
        Ok(rows3(py, &v))
    }

    fn __repr__(&self) -> String {
        format!(
            "TriadSection({}, B = {:?} {}, Table III RMS {:.4e} → {:.4e})",
            self.sensor,
            self.sec.b,
            self.sec.unit,
            self.sec.table3.rms_before,
            self.sec.table3.rms_after
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<TriadSection>()
            .is_ok_and(|o| o.get().sensor == self.sensor && o.get().sec == self.sec)
    }
}

/// A sensor's offset drift against temperature (paper eq. 1): a cubic B-spline per axis over
/// the calibrated range, clamped outside it.
#[pyclass(module = "microimu", frozen)]
pub struct TemperatureSection {
    sensor: TempSensor,
    sec: TempSection,
    summary: Option<String>,
    bins: Option<Vec<(f64, [f64; 3], usize)>>,
}

#[pymethods]
impl TemperatureSection {
    /// "gyro" (the spline is the whole offset) or "accel" (its change from reference_c).
    #[getter]
    fn sensor(&self) -> &'static str {
        self.sensor.name()
    }

    /// Unit of the drift: "rad/s" or "m/s^2".
    #[getter]
    fn unit(&self) -> &str {
        &self.sec.unit
    }

    /// Lowest calibrated temperature, °C.
    #[getter]
    fn t_min(&self) -> f64 {
        self.sec.t_min_c
    }

    /// Highest calibrated temperature, °C.
    #[getter]
    fn t_max(&self) -> f64 {
        self.sec.t_max_c
    }

    /// Reference temperature of an accelerometer drift, °C (None for the gyro).
    #[getter]
    fn reference_c(&self) -> Option<f64> {
        self.sec.reference_c
    }

    /// Interior knots of the x, y, z splines, °C: three arrays.
    #[getter]
    fn knots<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        [&self.sec.x, &self.sec.y, &self.sec.z]
            .iter()
            .map(|a| array1(py, a.knots_c.clone()))
            .collect()
    }

    /// B-spline coefficients of the x, y, z splines, in `unit`: three arrays.
    #[getter]
    fn coef<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        [&self.sec.x, &self.sec.y, &self.sec.z]
            .iter()
            .map(|a| array1(py, a.coef.clone()))
            .collect()
    }

    /// Largest standard error of each axis's spline, in `unit`, shape (3,).
    #[getter]
    fn max_std_error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(
            py,
            vec![
                self.sec.x.max_std_error,
                self.sec.y.max_std_error,
                self.sec.z.max_std_error,
            ],
        )
    }

    /// Per axis residual statistics (n, rms, mean, max_abs in `unit`): a list of three dicts.
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        [&self.sec.x, &self.sec.y, &self.sec.z]
            .iter()
            .map(|a| plain(py, &a.residuals))
            .collect()
    }

    /// The paper's Table III figure: metric, unit, rms_before, rms_after.
    #[getter]
    fn table3<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        plain(py, &self.sec.table3)
    }

    /// Where it came from: input, samples, items, items_kind, created_utc, tool.
    #[getter]
    fn provenance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        plain(py, &self.sec.provenance)
    }

    /// One line saying what was fitted and how well (None when read from a file).
    #[getter]
    fn summary(&self) -> Option<String> {
        self.summary.clone()
    }

    /// The report data (None when read from a file): "temperature" (bin centres, °C, (M,)),
    /// "mean" (bin means, `unit`, (M, 3)), "count" (samples per bin, (M,)).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(bins) = &self.bins else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item(
            "temperature",
            array1(py, bins.iter().map(|b| b.0).collect()),
        )?;
        let means: Vec<[f64; 3]> = bins.iter().map(|b| b.1).collect();
        d.set_item("mean", rows3(py, &means))?;
        d.set_item(
            "count",
            array1(py, bins.iter().map(|b| b.2 as f64).collect()),
        )?;
        Ok(Some(d))
    }

    /// The drift at temperatures `temp` (°C, shape (N,)), shape (N, 3) in `unit` (clamped
    /// outside t_min..t_max).
    fn bias<'py>(
        &self,
        py: Python<'py>,
        temp: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = input(temp, "temp")?;
        let t = view1(&a, "temp", "temperature in °C")?;
        let v: Vec<[f64; 3]> = t.iter().map(|&x| self.sec.bias(x).0).collect();
        Ok(rows3(py, &v))
    }

    /// `x` (shape (N, 3), in `unit`) with the drift at `temp` (°C, shape (N,)) subtracted, as
    /// Calibration.apply does it (offline::apply::subtract_drift: a NaN temperature holds the
    /// last valid one).
    fn apply<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        temp: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut v = samples3(x, "x", "sensor samples x, y, z")?;
        let a = input(temp, "temp")?;
        let t = view1(&a, "temp", "temperature in °C")?;
        crate::convert::same_rows("temp", t.len(), "x", v.len())?;
        offline::apply::subtract_drift(&self.sec, &t.to_vec(), &mut v);
        Ok(rows3(py, &v))
    }

    fn __repr__(&self) -> String {
        format!(
            "TemperatureSection({}, {:.1}–{:.1} °C, {})",
            self.sensor.name(),
            self.sec.t_min_c,
            self.sec.t_max_c,
            self.sec.unit
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<TemperatureSection>()
            .is_ok_and(|o| o.get().sensor == self.sensor && o.get().sec == self.sec)
    }
}

fn triad_object(sensor: &'static str, sec: &FileTriad) -> TriadSection {
    TriadSection {
        sensor,
        sec: sec.clone(),
        summary: None,
        report: None,
        notices: Vec::new(),
    }
}

fn temp_object(sensor: TempSensor, sec: &TempSection) -> TemperatureSection {
    TemperatureSection {
        sensor,
        sec: sec.clone(),
        summary: None,
        bins: None,
    }
}

/// A whole calibration file (docs/calibration-format.md): any of the sections accel, gyro,
/// mag, temp_gyro, temp_accel. The same TOML `basestation calibrate` writes and `basestation
/// apply`, `track --calibration` and `run --calibration` read.
#[pyclass(module = "microimu")]
pub struct Calibration {
    file: CalibrationFile,
    /// The file it was loaded from or saved to (names it in messages and in `calibrated`).
    path: Option<PathBuf>,
}

impl Calibration {
    pub(crate) fn file(&self) -> &CalibrationFile {
        &self.file
    }

    /// The file it came from, as text (None in memory).
    pub(crate) fn path_name(&self) -> Option<String> {
        self.path.as_ref().map(|p| p.display().to_string())
    }

    pub(crate) fn name(&self) -> PathBuf {
        self.path
            .clone()
            .unwrap_or_else(|| PathBuf::from(IN_MEMORY))
    }
}

fn set_triad(
    slot: &mut Option<FileTriad>,
    sensor: &str,
    value: Option<&Bound<'_, TriadSection>>,
) -> PyResult<()> {
    match value {
        None => *slot = None,
        Some(s) => {
            let s = s.get();
            if s.sensor != sensor {
                return Err(error(format!(
                    "{sensor}: expected a {sensor} section, got a {} section",
                    s.sensor
                )));
            }
            *slot = Some(s.sec.clone());
        }
    }
    Ok(())
}

fn set_temp(
    file: &mut CalibrationFile,
    sensor: TempSensor,
    value: Option<&Bound<'_, TemperatureSection>>,
) -> PyResult<()> {
    let name = format!("temp_{}", sensor.name());
    let sec = match value {
        Some(s) => {
            let s = s.get();
            if s.sensor != sensor {
                return Err(error(format!(
                    "{name}: expected a {} temperature section, got a {} one",
                    sensor.name(),
                    s.sensor.name()
                )));
            }
            Some(s.sec.clone())
        }
        None => None,
    };
    let t = file.temp.get_or_insert_with(TempSections::default);
    match sensor {
        TempSensor::Gyro => t.gyro = sec,
        TempSensor::Accel => t.accel = sec,
    }
    if t.gyro.is_none() && t.accel.is_none() {
        file.temp = None;
    }
    Ok(())
}

#[pymethods]
impl Calibration {
    /// A calibration from sections (each None or the section of that sensor).
    #[new]
    #[pyo3(signature = (accel=None, gyro=None, mag=None, temp_gyro=None, temp_accel=None))]
    fn new(
        accel: Option<&Bound<'_, TriadSection>>,
        gyro: Option<&Bound<'_, TriadSection>>,
        mag: Option<&Bound<'_, TriadSection>>,
        temp_gyro: Option<&Bound<'_, TemperatureSection>>,
        temp_accel: Option<&Bound<'_, TemperatureSection>>,
    ) -> PyResult<Self> {
        let mut file = CalibrationFile::default();
        set_triad(&mut file.accel, "accel", accel)?;
        set_triad(&mut file.gyro, "gyro", gyro)?;
        set_triad(&mut file.mag, "mag", mag)?;
        set_temp(&mut file, TempSensor::Gyro, temp_gyro)?;
        set_temp(&mut file, TempSensor::Accel, temp_accel)?;
        Ok(Self { file, path: None })
    }

    /// Reads a calibration file (TOML). Raises microimu.FileError for a file that cannot be
    /// read, microimu.Error for one that is not a valid calibration (naming the file).
    #[staticmethod]
    fn load(path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let path = path_arg(path, "path")?;
        let file = offline::calfile::read(&path).map_err(|e| library(&e))?;
        Ok(Self {
            file,
            path: Some(path),
        })
    }

    /// A calibration from the text of a calibration file.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        let file = CalibrationFile::parse(text)
            .map_err(|e| error(format!("text: not a calibration file: {e}")))?;
        Ok(Self { file, path: None })
    }

    /// The calibration file's text (validated first).
    fn to_toml(&self) -> PyResult<String> {
        self.file
            .to_toml()
            .map_err(|e| error(format!("refusing to write the calibration: {e}")))
    }

    /// Writes the calibration file to `path` (validated, replaced atomically).
    fn save(&mut self, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        offline::calfile::write(&path, &self.file).map_err(|e| library(&e))?;
        self.path = Some(path);
        Ok(())
    }

    /// `rec` with its sensor columns corrected by every section: first the temperature drift
    /// (from the `temp_column` column, °C), then A' = S⁻¹ A − B; other columns kept, empty
    /// cells stay empty, metadata `calibrated` (and `mag_unit`) set. The same function as
    /// `basestation apply` (offline::apply::apply). Sections whose columns the recording lacks
    /// are skipped with a warning; none applying raises microimu.Error.
    #[pyo3(signature = (rec, temp_column="temp"))]
    fn apply(
        &self,
        py: Python<'_>,
        rec: &Bound<'_, Recording>,
        temp_column: &str,
    ) -> PyResult<Recording> {
        let r = rec.get();
        let input = r.name();
        let opts = offline::apply::ApplyOptions {
            temp_column: temp_column.to_string(),
            ..Default::default()
        };
        let name = self.name();
        let file = &self.file;
        let owned = r.inner.clone();
        let mut notices = Vec::new();
        let out = py.detach(|| {
            offline::apply::apply(file, &name, owned, &input, &opts, &mut |n| notices.push(n))
        });
        crate::notices::warn(py, &notices)?;
        let applied = out.map_err(|e| library(&e))?;
        Ok(Recording {
            inner: applied.recording,
        })
    }

    /// The accelerometer section, or None.
    #[getter]
    fn get_accel(&self) -> Option<TriadSection> {
        self.file.accel.as_ref().map(|s| triad_object("accel", s))
    }

    #[setter]
    fn set_accel(&mut self, value: Option<&Bound<'_, TriadSection>>) -> PyResult<()> {
        set_triad(&mut self.file.accel, "accel", value)
    }

    /// The gyroscope section, or None.
    #[getter]
    fn get_gyro(&self) -> Option<TriadSection> {
        self.file.gyro.as_ref().map(|s| triad_object("gyro", s))
    }

    #[setter]
    fn set_gyro(&mut self, value: Option<&Bound<'_, TriadSection>>) -> PyResult<()> {
        set_triad(&mut self.file.gyro, "gyro", value)
    }

    /// The magnetometer section, or None.
    #[getter]
    fn get_mag(&self) -> Option<TriadSection> {
        self.file.mag.as_ref().map(|s| triad_object("mag", s))
    }

    #[setter]
    fn set_mag(&mut self, value: Option<&Bound<'_, TriadSection>>) -> PyResult<()> {
        set_triad(&mut self.file.mag, "mag", value)
    }

    /// The gyroscope's temperature drift ([temp.gyro]), or None.
    #[getter]
    fn get_temp_gyro(&self) -> Option<TemperatureSection> {
        self.file
            .temp
            .as_ref()
            .and_then(|t| t.gyro.as_ref())
            .map(|s| temp_object(TempSensor::Gyro, s))
    }

    #[setter]
    fn set_temp_gyro(&mut self, value: Option<&Bound<'_, TemperatureSection>>) -> PyResult<()> {
        set_temp(&mut self.file, TempSensor::Gyro, value)
    }

    /// The accelerometer's temperature drift ([temp.accel]), or None.
    #[getter]
    fn get_temp_accel(&self) -> Option<TemperatureSection> {
        self.file
            .temp
            .as_ref()
            .and_then(|t| t.accel.as_ref())
            .map(|s| temp_object(TempSensor::Accel, s))
    }

    #[setter]
    fn set_temp_accel(&mut self, value: Option<&Bound<'_, TemperatureSection>>) -> PyResult<()> {
        set_temp(&mut self.file, TempSensor::Accel, value)
    }

    /// Names of the sections present, in file order.
    #[getter]
    fn sections(&self) -> Vec<&'static str> {
        let f = &self.file;
        let t = f.temp.as_ref();
        [
            ("accel", f.accel.is_some()),
            ("gyro", f.gyro.is_some()),
            ("mag", f.mag.is_some()),
            ("temp_gyro", t.is_some_and(|t| t.gyro.is_some())),
            ("temp_accel", t.is_some_and(|t| t.accel.is_some())),
        ]
        .into_iter()
        .filter_map(|(n, p)| p.then_some(n))
        .collect()
    }

    /// The file it was loaded from or last saved to (None for one made in memory).
    #[getter]
    fn path(&self) -> Option<String> {
        self.path.as_ref().map(|p| p.display().to_string())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Calibration>()
            .is_ok_and(|o| o.try_borrow().is_ok_and(|o| o.file == self.file))
    }

    fn __repr__(&self) -> String {
        format!("Calibration({})", self.sections().join(", "))
    }
}

/// The detector and fit options shared by the accelerometer and gyroscope fits.
struct Common {
    loss: String,
    full_scale: Option<f64>,
    window_s: f64,
    threshold: f64,
    init_rest_s: Option<f64>,
    min_pose_s: f64,
}

fn options(c: &Common) -> PyResult<CalibrateOptions> {
    let loss = Loss::parse(&c.loss).ok_or_else(|| {
        error(format!(
            "loss: unknown {:?}; use \"huber\" (default), \"cauchy\", \"l2\" or \"l1\" (the paper's)",
            c.loss
        ))
    })?;
    for (name, v) in [("window_s", c.window_s), ("min_pose_s", c.min_pose_s)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(error(format!(
                "{name}: expected a positive duration in s, got {v}"
            )));
        }
    }
    if !(c.threshold.is_finite() && c.threshold > 0.0) {
        return Err(error(format!(
            "threshold: expected a positive multiple of the noise floor, got {}",
            c.threshold
        )));
    }
    if let Some(f) = c.full_scale
        && !(f.is_finite() && f > 0.0)
    {
        return Err(error(format!(
            "full_scale: expected a positive full scale in the sensor's unit, got {f}"
        )));
    }
    Ok(CalibrateOptions {
        loss,
        full_scale: c.full_scale,
        detector: DetectorOptions {
            window_s: c.window_s,
            k: c.threshold,
            init_s: c.init_rest_s,
            min_duration_s: c.min_pose_s,
            ..Default::default()
        },
        tool: tool(),
        ..Default::default()
    })
}

/// Runs the library's fit without the GIL and turns the result into a section object.
fn fit(
    py: Python<'_>,
    kind: Kind,
    rec: &Recording,
    existing: &CalibrationFile,
    existing_name: &Path,
    opts: &CalibrateOptions,
) -> PyResult<Py<PyAny>> {
    let input = rec.name();
    let inner = &rec.inner;
    let mut notices = Vec::new();
    let c = py.detach(|| {
        lib::calibrate(
            kind,
            inner,
            &input,
            existing,
            existing_name,
            opts,
            &mut |n| notices.push(n),
        )
    });
    crate::notices::warn(py, &notices)?;
    let c = c.map_err(|e| library(&e))?;
    let texts: Vec<String> = notices.iter().map(|n| n.text.clone()).collect();
    Ok(match c.section {
        Section::Accel(s) | Section::Gyro(s) | Section::Mag(s) => {
            let sensor = match kind {
                Kind::Accel => "accel",
                Kind::Gyro => "gyro",
                _ => "mag",
            };
            TriadSection {
                sensor,
                sec: s,
                summary: Some(c.summary),
                report: Some(c.report),
                notices: texts,
            }
            .into_pyobject(py)?
            .into_any()
            .unbind()
        }
        Section::Temp(sensor, s) => {
            let bins = match c.report {
                Report::Temp { fit, .. } => Some(fit.bins.clone()),
                _ => None,
            };
            TemperatureSection {
                sensor,
                sec: s,
                summary: Some(c.summary),
                bins,
            }
            .into_pyobject(py)?
            .into_any()
            .unbind()
        }
    })
}

/// Accelerometer multi-position calibration (paper section IV-A, eq. 2): static poses found
/// automatically (or from a `pose` column), S and B fitted so that every pose's mean has the
/// norm `gravity`. The function behind `basestation calibrate accel`; the result equals the
/// section it writes.
///
/// rec: a Recording with t (s) and ax, ay, az (m/s², nominal scale), e.g. microimu.read(path).
/// gravity: local gravity, m/s² (default 9.80665).
/// loss: "huber" (default), "cauchy", "l2" or "l1".
/// full_scale: sensor full scale, m/s²: samples within 0.5 % of it are refused as saturated.
/// window_s, threshold, init_rest_s, min_pose_s: the static detector's window (s, default 1),
///     threshold on the noise floor (default 6), noise floor from the first init_rest_s s, and
///     shortest pose (s, default 1).
///
/// Runs without the GIL. Raises microimu.Error naming the column, row or problem.
#[pyfunction]
// 9.80665 m/s² is calib::accel::STANDARD_GRAVITY, the CLI's default (a path cannot be a
// Python default); the CLI-equality tests would see any difference.
#[pyo3(signature = (rec, *, gravity=9.80665, loss="huber", full_scale=None, window_s=1.0, threshold=6.0, init_rest_s=None, min_pose_s=1.0))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate_accel(
    py: Python<'_>,
    rec: &Bound<'_, Recording>,
    gravity: f64,
    loss: &str,
    full_scale: Option<f64>,
    window_s: f64,
    threshold: f64,
    init_rest_s: Option<f64>,
    min_pose_s: f64,
) -> PyResult<Py<PyAny>> {
    if !(gravity.is_finite() && gravity > 0.0) {
        return Err(error(format!(
            "gravity: expected a positive magnitude in m/s², got {gravity}"
        )));
    }
    let opts = CalibrateOptions {
        gravity,
        ..options(&Common {
            loss: loss.into(),
            full_scale,
            window_s,
            threshold,
            init_rest_s,
            min_pose_s,
        })?
    };
    let none = CalibrationFile::default();
    fit(
        py,
        Kind::Accel,
        rec.get(),
        &none,
        Path::new(IN_MEMORY),
        &opts,
    )
}

/// Gyroscope calibration (paper eq. 7): with a rotation table (columns wx_ref, wy_ref, wz_ref
/// in rad/s) the commanded rates, else imu_tk's integration between static poses matching the
/// calibrated gravity direction, which needs the accelerometer calibration `accel`. The
/// function behind `basestation calibrate gyro`.
///
/// rec: a Recording with t (s), gx, gy, gz (rad/s) and, without a table, ax, ay, az (m/s²).
/// accel: the accelerometer section (calibrate_accel's result) or a Calibration holding one;
///     a Calibration's [temp.gyro] drift is removed first, as the CLI does with its file.
/// method: "auto" (table when the reference columns exist, else "imu-tk"), "table",
///     "table-scalar" (only |ω_ref|, paper eq. 8) or "imu-tk".
/// temperature: a gyro TemperatureSection whose drift is removed first (from column temp).
/// loss, full_scale (rad/s), window_s, threshold, init_rest_s, min_pose_s: as calibrate_accel.
#[pyfunction]
#[pyo3(signature = (rec, accel=None, *, method="auto", temperature=None, loss="huber", full_scale=None, window_s=1.0, threshold=6.0, init_rest_s=None, min_pose_s=1.0))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate_gyro(
    py: Python<'_>,
    rec: &Bound<'_, Recording>,
    accel: Option<&Bound<'_, PyAny>>,
    method: &str,
    temperature: Option<&Bound<'_, TemperatureSection>>,
    loss: &str,
    full_scale: Option<f64>,
    window_s: f64,
    threshold: f64,
    init_rest_s: Option<f64>,
    min_pose_s: f64,
) -> PyResult<Py<PyAny>> {
    let gyro_method: GyroMethod = method.parse().map_err(|_| {
        error(format!(
            "method: unknown {method:?}; use \"auto\", \"table\", \"table-scalar\" or \"imu-tk\""
        ))
    })?;
    let opts = CalibrateOptions {
        gyro_method,
        ..options(&Common {
            loss: loss.into(),
            full_scale,
            window_s,
            threshold,
            init_rest_s,
            min_pose_s,
        })?
    };
    let (mut existing, name) = match accel {
        None => (CalibrationFile::default(), PathBuf::from(IN_MEMORY)),
        Some(a) => {
            if let Ok(c) = a.cast::<Calibration>() {
                let c = c.try_borrow()?;
                (c.file.clone(), c.name())
            } else if let Ok(s) = a.cast::<TriadSection>() {
                let mut f = CalibrationFile::default();
                set_triad(&mut f.accel, "accel", Some(s))?;
                (f, PathBuf::from(IN_MEMORY))
            } else {
                return Err(error(
                    "accel: expected the accelerometer section (calibrate_accel's result) or a \
                     Calibration",
                ));
            }
        }
    };
    if let Some(t) = temperature {
        set_temp(&mut existing, TempSensor::Gyro, Some(t))?;
    }
    let r = fit(py, Kind::Gyro, rec.get(), &existing, &name, &opts);
    match r {
        Err(e)
            if existing.accel.is_none() && e.to_string().contains("accelerometer calibration") =>
        {
            Err(error(format!(
                "{}; from Python: give accel=microimu.calibrate_accel(rec) (or a Calibration \
                 with an accel section)",
                e.value(py)
            )))
        }
        r => r,
    }
}

/// Magnetometer hard- and soft-iron calibration (paper eq. 9, 10): an ellipsoid fitted to
/// samples taken while rotating about all axes. The function behind `basestation calibrate
/// mag`.
///
/// rec_or_array: a Recording with mx, my, mz (rows without a reading are skipped), or the
///     samples themselves, shape (N, 3), in any unit (counts, µT).
/// method: "robust" (default: L1 start, geometric refinement, gross outliers set aside), "l1"
///     or "svd" (the paper's algebraic least squares).
/// field_ut: scale the corrected field to this strength, µT (default: ‖M'‖ = 1).
/// full_scale: sensor full scale in the samples' unit: samples near it are refused.
#[pyfunction]
#[pyo3(signature = (rec_or_array, method="robust", *, field_ut=None, full_scale=None))]
pub fn calibrate_mag(
    py: Python<'_>,
    rec_or_array: &Bound<'_, PyAny>,
    method: &str,
    field_ut: Option<f64>,
    full_scale: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let mag_method: MagMethod = method.parse().map_err(|_| {
        error(format!(
            "method: unknown {method:?}; use \"robust\" (default), \"l1\" or \"svd\""
        ))
    })?;
    if let Some(f) = field_ut
        && !(f.is_finite() && f > 0.0)
    {
        return Err(error(format!(
            "field_ut: expected a positive field strength in µT, got {f}"
        )));
    }
    let opts = CalibrateOptions {
        mag_method,
        field_ut,
        full_scale,
        tool: tool(),
        ..Default::default()
    };
    let none = CalibrationFile::default();
    if let Ok(r) = rec_or_array.cast::<Recording>() {
        return fit(py, Kind::Mag, r.get(), &none, Path::new(IN_MEMORY), &opts);
    }
    let a = input(rec_or_array, "rec_or_array")?;
    let v = view2(
        &a,
        "rec_or_array",
        3,
        "magnetometer samples x, y, z (or give a Recording)",
        false,
    )?;
    let mut rec = recording::Recording::new();
    for (k, c) in recording::columns::MAG.iter().enumerate() {
        rec.push_column(c, v.column(k).to_vec())
            .map_err(crate::error::recording)?;
    }
    let rec = Recording { inner: rec };
    fit(py, Kind::Mag, &rec, &none, Path::new(IN_MEMORY), &opts)
}

/// Offset drift against temperature (paper eq. 1), from a static recording in a climate
/// chamber: a cubic B-spline per axis. The function behind `basestation calibrate temp`.
///
/// rec: a Recording with the sensor's columns and temperatures (°C) in `temp_column`.
/// sensor: "gyro" (default; the spline is the whole offset, rad/s) or "accel" (its change
///     from the mean temperature, m/s²; gravity stays in the output).
/// full_scale: sensor full scale: samples near it are refused.
#[pyfunction]
#[pyo3(signature = (rec, sensor="gyro", *, temp_column="temp", full_scale=None))]
pub fn calibrate_temperature(
    py: Python<'_>,
    rec: &Bound<'_, Recording>,
    sensor: &str,
    temp_column: &str,
    full_scale: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let sensor: TempSensor = sensor.parse().map_err(|_| {
        error(format!(
            "sensor: unknown {sensor:?}; use \"gyro\" or \"accel\""
        ))
    })?;
    let opts = CalibrateOptions {
        sensor: Some(sensor),
        temp_column: temp_column.to_string(),
        full_scale,
        tool: tool(),
        ..Default::default()
    };
    let none = CalibrationFile::default();
    fit(
        py,
        Kind::Temp,
        rec.get(),
        &none,
        Path::new(IN_MEMORY),
        &opts,
    )
}
