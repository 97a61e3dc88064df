//! `microimu.read`, `Recording` and `Recording.from_arrays`: the project's recordings (CSV,
//! MCAP, raw `.bin`) as columns of float64 arrays.
//!
//! A `Recording` holds the library's `recording::Recording` itself, so what Python passes to
//! `calibrate_*`, `track` or `Calibration.apply` is exactly what the CLI reads from the file.

use std::path::{Path, PathBuf};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyDictMethods};
use recording::{Recording as Rec, columns};

use crate::convert::{array1, input, same_rows, view1, view2};
use crate::error::{error, file_error, library, recording as rec_err};

/// What a recording built from arrays is called in messages and calibration provenance.
pub(crate) const FROM_ARRAYS: &str = "recording (in memory)";

/// The file system path of a `str` or `os.PathLike` argument.
pub(crate) fn path_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<PathBuf> {
    obj.extract::<PathBuf>().map_err(|_| {
        error(format!(
            "{name}: expected a path (str or os.PathLike), got {}",
            obj.repr()
                .map_or_else(|_| "?".to_string(), |r| r.to_string())
        ))
    })
}

/// A recording: named float64 columns of equal length in SI units (s, m/s², rad/s, µT, °C)
/// plus `key=value` metadata; see docs/FORMATS.md for the column names.
#[pyclass(module = "microimu", frozen)]
pub struct Recording {
    pub(crate) inner: Rec,
}

impl Recording {
    /// The name of this recording in messages: its file, or that it was made from arrays.
    pub(crate) fn name(&self) -> PathBuf {
        self.inner
            .source()
            .map_or_else(|| PathBuf::from(FROM_ARRAYS), Path::to_path_buf)
    }

    fn column_or_nan(&self, name: &str) -> Vec<f64> {
        self.inner
            .column(name)
            .map_or_else(|| vec![f64::NAN; self.inner.len()], <[f64]>::to_vec)
    }

    fn triple<'py>(
        &self,
        py: Python<'py>,
        names: [&str; 3],
        required: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.len();
        let cols: Vec<Vec<f64>> = if required {
            let [a, b, c] = self.inner.require3(names).map_err(|e| {
                error(format!(
                    "{}; the recording's columns are {}",
                    rec_msg(&e),
                    self.inner.names().join(", ")
                ))
            })?;
            vec![a.to_vec(), b.to_vec(), c.to_vec()]
        } else {
            names.iter().map(|c| self.column_or_nan(c)).collect()
        };
        let a = Array2::from_shape_fn((n, 3), |(i, j)| cols[j][i]);
        Ok(a.into_pyarray(py))
    }
}

fn rec_msg(e: &recording::Error) -> String {
    e.to_string()
}

#[pymethods]
impl Recording {
    /// Time stamps, s, shape (N,). Raises microimu.Error when the recording has no `t` column.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = self.inner.require(columns::T).map_err(|e| {
            error(format!(
                "{}; the recording's columns are {}",
                rec_msg(&e),
                self.inner.names().join(", ")
            ))
        })?;
        Ok(array1(py, t.to_vec()))
    }

    /// Specific force, m/s², shape (N, 3) (columns ax, ay, az; NaN in empty cells). Raises
    /// microimu.Error when a column is missing.
    #[getter]
    fn accel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.triple(py, columns::ACCEL, true)
    }

    /// Angular rate, rad/s, shape (N, 3) (columns gx, gy, gz). Raises microimu.Error when a
    /// column is missing.
    #[getter]
    fn gyro<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.triple(py, columns::GYRO, true)
    }

    /// Magnetic field, µT, shape (N, 3) (columns mx, my, mz): NaN rows where no reading (the
    /// magnetometer runs slower than the IMU), all NaN when the recording has none.
    #[getter]
    fn mag<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.triple(py, columns::MAG, false)
    }

    /// Temperature, °C, shape (N,) (column temp): NaN where no reading, all NaN when absent.
    #[getter]
    fn temp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.column_or_nan(columns::TEMP))
    }

    /// Column names in file order.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.inner.names().to_vec()
    }

    /// Metadata (`# key=value` lines of the CSV, the MCAP session), as a new dict of str.
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.inner.meta_pairs() {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Sample rate, Hz: the `rate_hz` metadata, else 1 / median time step; None without either.
    #[getter]
    fn rate_hz(&self) -> Option<f64> {
        self.inner.rate_hz()
    }

    /// The file it was read from (None for a recording made from arrays or simulated).
    #[getter]
    fn source(&self) -> Option<String> {
        self.inner.source().map(|p| p.display().to_string())
    }

    /// The column `name` as a new array, shape (N,), in its SI unit (NaN in empty cells).
    fn column<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match self.inner.column(name) {
            Some(c) => Ok(array1(py, c.to_vec())),
            None => Err(error(format!(
                "name: the recording has no column {name:?}; its columns are {}",
                self.inner.names().join(", ")
            ))),
        }
    }

    /// A recording from arrays: t in s (N,), accel in m/s² and gyro in rad/s (N, 3), mag in
    /// µT (N, 3, NaN rows where no reading) or None, temp in °C (N,) or None, meta a dict of
    /// str → str, columns further named (N,) columns (e.g. x, y, z reference positions in m).
    ///
    /// t must be finite and non-decreasing; a NaN in a sensor value is an empty cell ("no
    /// sample"), which calibration and tracking refuse naming the row. Raises microimu.Error
    /// for a wrong shape, mismatched lengths, an infinite value or a bad column name.
    #[staticmethod]
    #[pyo3(signature = (t, accel, gyro, mag=None, temp=None, meta=None, columns=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        t: &Bound<'_, PyAny>,
        accel: &Bound<'_, PyAny>,
        gyro: &Bound<'_, PyAny>,
        mag: Option<&Bound<'_, PyAny>>,
        temp: Option<&Bound<'_, PyAny>>,
        meta: Option<&Bound<'_, PyDict>>,
        columns: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Recording> {
        let mut rec = Rec::new();
        let ti = input(t, "t")?;
        let tv = view1(&ti, "t", "time stamp in s")?;
        let n = tv.len();
        for (i, w) in tv.iter().enumerate() {
            if !w.is_finite() {
                return Err(error(format!(
                    "t: row {i} is {w}; every time stamp must be a finite number of s"
                )));
            }
            if i > 0 && *w < tv[i - 1] {
                return Err(error(format!(
                    "t: row {i} ({w} s) is before row {} ({} s); t must be non-decreasing",
                    i - 1,
                    tv[i - 1]
                )));
            }
        }
        rec.push_column(columns::T, tv.to_vec()).map_err(rec_err)?;
        let mut push3 =
            |obj: &Bound<'_, PyAny>, name: &str, cols: [&str; 3], what: &str| -> PyResult<()> {
                let a = input(obj, name)?;
                let v = view2(&a, name, 3, what, false)?;
                same_rows(name, v.nrows(), "t", n)?;
                if let Some((i, j)) = v
                    .indexed_iter()
                    .find(|(_, x)| x.is_infinite())
                    .map(|(ij, _)| ij)
                {
                    return Err(error(format!(
                        "{name}: row {i} column {j} is infinite; use a finite value, or NaN for \
                     \"no sample\""
                    )));
                }
                for (k, c) in cols.iter().enumerate() {
                    rec.push_column(c, v.column(k).to_vec()).map_err(rec_err)?;
                }
                Ok(())
            };
        push3(
            accel,
            "accel",
            columns::ACCEL,
            "specific force x, y, z in m/s²",
        )?;
        push3(gyro, "gyro", columns::GYRO, "angular rate x, y, z in rad/s")?;
        if let Some(m) = mag {
            push3(m, "mag", columns::MAG, "magnetic field x, y, z in µT")?;
        }
        let push1 =
            |rec: &mut Rec, obj: &Bound<'_, PyAny>, name: &str, col: &str| -> PyResult<()> {
                let a = input(obj, name)?;
                let v = view1(&a, name, "value")?;
                same_rows(name, v.len(), "t", n)?;
                if let Some(i) = v.iter().position(|x| x.is_infinite()) {
                    return Err(error(format!(
                        "{name}: row {i} is infinite; use a finite value, or NaN for \"no sample\""
                    )));
                }
                rec.push_column(col, v.to_vec())
                    .map_err(|e| error(format!("{name}: {e}")))
            };
        if let Some(temp) = temp {
            push1(&mut rec, temp, "temp", columns::TEMP)?;
        }
        if let Some(cols) = columns {
            for (k, v) in cols.iter() {
                let k: String = k
                    .extract()
                    .map_err(|_| error("columns: every key must be a column name (str)"))?;
                if rec.column(&k).is_some() {
                    return Err(error(format!(
                        "columns: {k:?} is already given by t, accel, gyro, mag or temp"
                    )));
                }
                push1(&mut rec, &v, &format!("columns[{k:?}]"), &k)?;
            }
        }
        if let Some(meta) = meta {
            for (k, v) in meta.iter() {
                let (Ok(k), Ok(v)) = (k.extract::<String>(), v.str().map(|s| s.to_string())) else {
                    return Err(error("meta: expected a dict of str keys and values"));
                };
                if k.is_empty() || k.contains(['=', '\n', '\r']) {
                    return Err(error(format!(
                        "meta: {k:?} cannot be a metadata key (no '=', no line break)"
                    )));
                }
                rec.set_meta(&k, v);
            }
        }
        Ok(Recording { inner: rec })
    }

    /// Writes the recording as CSV (docs/FORMATS.md) to `path`, replacing a file there whole
    /// (never half-written). Refuses the file it was read from. Raises microimu.FileError.
    fn write(&self, py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = path_arg(path, "path")?;
        if let Some(src) = self.inner.source() {
            recording::output::ensure_not_input(&path, &[src]).map_err(rec_err)?;
        }
        recording::output::ensure_writable(&path).map_err(rec_err)?;
        let inner = &self.inner;
        py.detach(|| inner.write_csv(&path)).map_err(rec_err)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        let what = self
            .inner
            .source()
            .map_or_else(String::new, |p| format!(" from {}", p.display()));
        format!(
            "Recording({} rows, columns {}{what})",
            self.inner.len(),
            self.inner.names().join(",")
        )
    }
}

/// Reads a recording in SI units: CSV in the project format (foreign units with `units`, e.g.
/// "g,deg/s,mG"), an MCAP recording of `basestation run --record` or a raw USB byte stream
/// (`.bin`), the reader chosen by extension. `device` chooses a radio address when several
/// devices were recorded, `receiver` a receiver of an MCAP file (0 = the first).
///
/// Warnings about a damaged MCAP file (its readable part is used) go to Python's `warnings`.
/// Raises microimu.FileError for a file that cannot be read, microimu.Error for one whose
/// content is wrong (the message names the file, line and column).
#[pyfunction]
#[pyo3(signature = (path, device=None, receiver=0, units=None))]
pub fn read(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    device: Option<u8>,
    receiver: u32,
    units: Option<String>,
) -> PyResult<Recording> {
    let path = path_arg(path, "path")?;
    if !path.exists() {
        return Err(file_error(format!(
            "{}: no such file (check the path)",
            path.display()
        )));
    }
    let opts = offline::input::InputOptions {
        units,
        receiver,
        device,
    };
    let mut notices = Vec::new();
    let r = py.detach(|| offline::input::read(&path, &opts, &mut |n| notices.push(n)));
    crate::notices::warn(py, &notices)?;
    Ok(Recording {
        inner: r.map_err(|e| library(&e))?,
    })
}
