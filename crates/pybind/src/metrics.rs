//! Trajectory metrics of `ekf::metrics` against a reference (pyshoe's ARMSE-2D and the rest).

use ekf::metrics;
use nalgebra::Vector3;
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{self, array2, input, same_rows, view1, view2};
use crate::error::error;

/// Accuracy of a trajectory against a synchronous reference (ekf::metrics::Metrics), after
/// pyshoe's alignment (common start, heading matched 0.8 m from the start).
#[pyclass(module = "microimu", frozen, get_all)]
pub struct Metrics {
    /// pyshoe's ARMSE-2D (m): mean over samples of √((dx² + dy²)/2).
    armse_2d: f64,
    /// Mean horizontal Euclidean error (m).
    mean_error_2d: f64,
    /// Standard deviation (m) of the horizontal error magnitude sampled at 4 Hz.
    error_std_4hz: f64,
    /// Horizontal error at the last sample (m).
    final_error_2d: f64,
    /// 3-D error at the last sample (m).
    final_error_3d: f64,
    /// Final horizontal error as a percentage of the reference's horizontal path length.
    final_error_pct: f64,
    /// Reference horizontal path length (m).
    path_length_2d: f64,
    /// RMS horizontal velocity error (m/s) against the differentiated reference.
    vel_rms_2d: f64,
    /// Largest horizontal velocity error (m/s).
    vel_max_2d: f64,
}

#[pymethods]
impl Metrics {
    /// The metrics as a dict (name → value in m, m/s or %).
    fn as_dict(&self) -> std::collections::BTreeMap<&'static str, f64> {
        [
            ("armse_2d", self.armse_2d),
            ("mean_error_2d", self.mean_error_2d),
            ("error_std_4hz", self.error_std_4hz),
            ("final_error_2d", self.final_error_2d),
            ("final_error_3d", self.final_error_3d),
            ("final_error_pct", self.final_error_pct),
            ("path_length_2d", self.path_length_2d),
            ("vel_rms_2d", self.vel_rms_2d),
            ("vel_max_2d", self.vel_max_2d),
        ]
        .into_iter()
        .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Metrics(armse_2d={:.4} m, final_error_2d={:.4} m, path_length_2d={:.3} m)",
            self.armse_2d, self.final_error_2d, self.path_length_2d
        )
    }
}

fn metric_error(e: ekf::Error) -> PyErr {
    match e {
        ekf::Error::LengthMismatch {
            reference,
            estimate,
        } => error(format!(
            "the reference has {reference} rows but the estimate has {estimate}; give one \
             reference position per estimated sample"
        )),
        ekf::Error::Empty => error("the trajectories are empty; give at least one sample"),
        e => error(e.to_string()),
    }
}

pub(crate) fn evaluate_vectors(
    t: &[f64],
    est: &[Vector3<f64>],
    vel: &[Vector3<f64>],
    reference: &[Vector3<f64>],
) -> PyResult<Metrics> {
    let m = metrics::evaluate(t, est, vel, reference).map_err(metric_error)?;
    Ok(Metrics {
        armse_2d: m.armse_2d,
        mean_error_2d: m.mean_error_2d,
        error_std_4hz: m.error_std_4hz,
        final_error_2d: m.final_error_2d,
        final_error_3d: m.final_error_3d,
        final_error_pct: m.final_error_pct,
        path_length_2d: m.path_length_2d,
        vel_rms_2d: m.vel_rms_2d,
        vel_max_2d: m.vel_max_2d,
    })
}

/// pyshoe's ARMSE-2D (m) of estimated positions against reference positions, one per sample,
/// after pyshoe's alignment: the mean over samples of √((dx² + dy²)/2).
///
/// estimate_xy, reference_xy: positions in m, shape (N, 2) or (N, 3) (z is not used).
#[pyfunction]
pub fn armse_2d(estimate_xy: &Bound<'_, PyAny>, reference_xy: &Bound<'_, PyAny>) -> PyResult<f64> {
    let e = convert::positions(&input(estimate_xy, "estimate_xy")?, "estimate_xy")?;
    let r = convert::positions(&input(reference_xy, "reference_xy")?, "reference_xy")?;
    same_rows("estimate_xy", e.len(), "reference_xy", r.len())?;
    metrics::armse_2d(&e, &r).map_err(metric_error)
}

/// All metrics of an estimated trajectory against a synchronous reference.
///
/// t: time stamps in s, shape (N,); position: estimated positions in m, shape (N, 3);
/// velocity: estimated velocities in m/s (navigation frame), shape (N, 3); reference:
/// reference positions in m, shape (N, 3) or (N, 2).
#[pyfunction]
pub fn evaluate(
    t: &Bound<'_, PyAny>,
    position: &Bound<'_, PyAny>,
    velocity: &Bound<'_, PyAny>,
    reference: &Bound<'_, PyAny>,
) -> PyResult<Metrics> {
    let ta = input(t, "t")?;
    let tv = view1(&ta, "t", "time stamp in s")?;
    if let Some(i) = tv.iter().position(|x| !x.is_finite()) {
        return Err(error(format!(
            "t: row {i} is {}; every time stamp must be a finite number of seconds",
            tv[i]
        )));
    }
    let p = convert::positions(&input(position, "position")?, "position")?;
    let va = input(velocity, "velocity")?;
    let v = view2(&va, "velocity", 3, "velocity x, y, z in m/s", false)?;
    convert::finite2(&v, "velocity")?;
    let r = convert::positions(&input(reference, "reference")?, "reference")?;
    same_rows("position", p.len(), "t", tv.len())?;
    same_rows("velocity", v.nrows(), "t", tv.len())?;
    same_rows("reference", r.len(), "t", tv.len())?;
    evaluate_vectors(&tv.to_vec(), &p, &convert::vectors(&v), &r)
}

/// Aligned estimate and reference positions (m) and the rotation about z (rad).
type Aligned<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, f64);

/// pyshoe's alignment of an estimate to a reference: both shifted to start at the origin,
/// the estimate rotated about z so that its first point 0.8 m from the start points the same
/// way as the reference's. Returns (estimate (N, 3) m, reference (N, 3) m, rotation angle
/// about z in rad).
#[pyfunction]
pub fn align_pyshoe<'py>(
    py: Python<'py>,
    estimate: &Bound<'py, PyAny>,
    reference: &Bound<'py, PyAny>,
) -> PyResult<Aligned<'py>> {
    let e = convert::positions(&input(estimate, "estimate")?, "estimate")?;
    let r = convert::positions(&input(reference, "reference")?, "reference")?;
    same_rows("estimate", e.len(), "reference", r.len())?;
    let a = metrics::align_pyshoe(&e, &r).map_err(metric_error)?;
    let rows = |v: &[Vector3<f64>]| v.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
    Ok((
        array2(py, &rows(&a.est)),
        array2(py, &rows(&a.reference)),
        a.rotation.scaled_axis().z,
    ))
}

/// Horizontal path length (m) of positions in m, shape (N, 2) or (N, 3).
#[pyfunction]
pub fn path_length_2d(positions: &Bound<'_, PyAny>) -> PyResult<f64> {
    let p = convert::positions(&input(positions, "positions")?, "positions")?;
    Ok(metrics::path_length_2d(&p))
}

/// Closed-loop error |p_end − p_start| of positions in m (shape (N, 2) or (N, 3)):
/// (horizontal, 3-D) in m.
#[pyfunction]
pub fn closure(positions: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
    let p = convert::positions(&input(positions, "positions")?, "positions")?;
    Ok(metrics::closure(&p))
}
