//! `microimu.Error`, the one exception the package raises for bad input.

use pyo3::PyErr;
use pyo3::exceptions::PyValueError;

pyo3::create_exception!(
    microimu,
    Error,
    PyValueError,
    "Bad input to a microimu function: a wrong shape, a NaN, an unknown option, a value out of \
     range. The message names the argument (and row) and says how to fix it. A subclass of \
     ValueError, so `except ValueError` catches it too."
);

/// A `microimu.Error` with `message`.
pub(crate) fn error(message: impl Into<String>) -> PyErr {
    Error::new_err(message.into())
}
