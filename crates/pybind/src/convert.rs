//! Array arguments in, float64 arrays out.
//!
//! Inputs are whatever numpy can turn into float64 (lists, float32, ints, non-contiguous views):
//! a float64 array is read in place, anything else is converted once by `numpy.asarray`. Every
//! check names the argument, so a message says which one is wrong and what shape it needs.

use numpy::ndarray::{Array1, Array2, ArrayView1, ArrayView2, Ix1, Ix2};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::error::error;

/// An array argument as float64, with any number of dimensions.
pub(crate) type Input<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// Converts argument `name` to float64.
pub(crate) fn input<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Input<'py>> {
    obj.extract::<Input<'py>>().map_err(|e| {
        error(format!(
            "{name}: expected an array of numbers, got {} ({e})",
            type_name(obj)
        ))
    })
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "an object".to_string(), |n| n.to_string())
}

fn shape_text(a: &Input<'_>) -> String {
    let s: Vec<String> = a.shape().iter().map(|d| d.to_string()).collect();
    match s.len() {
        1 => format!("({},)", s[0]),
        _ => format!("({})", s.join(", ")),
    }
}

/// A 1-D view of `a` (argument `name`, whose elements are `what`).
pub(crate) fn view1<'a>(a: &'a Input<'_>, name: &str, what: &str) -> PyResult<ArrayView1<'a, f64>> {
    let v = a.as_array();
    v.into_dimensionality::<Ix1>().map_err(|_| {
        error(format!(
            "{name}: expected shape (N,), one {what} per sample, got shape {}",
            shape_text(a)
        ))
    })
}

/// An (N, `cols`) view of `a`; a 1-D array of length `cols` is one row when `one_row` is set.
pub(crate) fn view2<'a>(
    a: &'a Input<'_>,
    name: &str,
    cols: usize,
    what: &str,
    one_row: bool,
) -> PyResult<ArrayView2<'a, f64>> {
    let v = a.as_array();
    let bad = || {
        error(format!(
            "{name}: expected shape (N, {cols}), one row of {what} per sample, got shape {}",
            shape_text(a)
        ))
    };
    if one_row && v.ndim() == 1 && v.len() == cols {
        return v.into_shape_with_order((1, cols)).map_err(|_| bad());
    }
    let v = v.into_dimensionality::<Ix2>().map_err(|_| bad())?;
    if v.ncols() != cols {
        return Err(bad());
    }
    Ok(v)
}

/// Checks that `rows` of argument `name` match `n` rows of the argument `other`.
pub(crate) fn same_rows(name: &str, rows: usize, other: &str, n: usize) -> PyResult<()> {
    if rows == n {
        Ok(())
    } else {
        Err(error(format!(
            "{name} has {rows} rows but {other} has {n}; give one row per sample in both"
        )))
    }
}

/// Checks that every value of the (N, k) view is finite, naming the first row that is not.
pub(crate) fn finite2(v: &ArrayView2<'_, f64>, name: &str) -> PyResult<()> {
    for (i, row) in v.outer_iter().enumerate() {
        if let Some(j) = row.iter().position(|x| !x.is_finite()) {
            return Err(error(format!(
                "{name}: row {i} column {j} is {}; every value must be a finite number (drop or \
                 fill the missing rows first)",
                row[j]
            )));
        }
    }
    Ok(())
}

/// The rows of an (N, 3) view as vectors.
pub(crate) fn vectors(v: &ArrayView2<'_, f64>) -> Vec<nalgebra::Vector3<f64>> {
    v.outer_iter()
        .map(|r| nalgebra::Vector3::new(r[0], r[1], r[2]))
        .collect()
}

/// The rows of an (N, 2) or (N, 3) positions argument as 3-vectors (z = 0 for (N, 2)).
pub(crate) fn positions(a: &Input<'_>, name: &str) -> PyResult<Vec<nalgebra::Vector3<f64>>> {
    let cols = a.shape().get(1).copied().unwrap_or(0);
    let v = view2(
        a,
        name,
        if cols == 2 { 2 } else { 3 },
        "x, y[, z] in m",
        false,
    )?;
    finite2(&v, name)?;
    Ok(v.outer_iter()
        .map(|r| nalgebra::Vector3::new(r[0], r[1], r.get(2).copied().unwrap_or(0.0)))
        .collect())
}

/// A new float64 array of shape (N,).
pub(crate) fn array1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from(v).into_pyarray(py)
}

/// A new float64 array of shape (N, K) from rows of K values.
pub(crate) fn array2<'py, const K: usize>(
    py: Python<'py>,
    rows: &[[f64; K]],
) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    match Array2::from_shape_vec((rows.len(), K), flat) {
        Ok(a) => a.into_pyarray(py),
        // The length is rows × K by construction.
        Err(_) => Array2::zeros((0, K)).into_pyarray(py),
    }
}
