//! `microimu.Error`, the one exception the package raises for bad input, and `microimu.FileError`,
//! its subclass for files that cannot be read or written (also an `OSError`).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use pyo3::{PyErr, PyTypeInfo};

pyo3::create_exception!(
    microimu,
    Error,
    PyValueError,
    "Bad input to a microimu function: a wrong shape, a NaN, an unknown option, a value out of \
     range, a file that cannot be read. The message names the argument (and row, or file) and \
     says how to fix it. A subclass of ValueError, so `except ValueError` catches it too."
);

const FILE_ERROR_DOC: &str = "A file that cannot be read or written (missing, unreadable, not \
    a recording, the input itself as an output). A subclass of both microimu.Error and OSError; \
    the message names the file.";

/// `microimu.FileError(Error, OSError)`: made at run time because a type with two bases cannot
/// be declared from Rust.
static FILE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// The `FileError` type (created on first use).
pub(crate) fn file_error_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    FILE_ERROR
        .get_or_try_init(py, || {
            let builtins = py.import("builtins")?;
            let bases = PyTuple::new(
                py,
                [
                    Error::type_object(py).into_any(),
                    builtins.getattr("OSError")?,
                ],
            )?;
            let body = PyDict::new(py);
            body.set_item("__doc__", FILE_ERROR_DOC)?;
            body.set_item("__module__", "microimu")?;
            let t = builtins
                .getattr("type")?
                .call1(("FileError", bases, body))?;
            Ok::<_, PyErr>(t.cast_into::<PyType>()?.unbind())
        })
        .map(|t| t.bind(py))
}

/// A `microimu.Error` with `message`.
pub(crate) fn error(message: impl Into<String>) -> PyErr {
    Error::new_err(message.into())
}

/// A `microimu.FileError` with `message` (a plain `microimu.Error` if the type cannot be made).
pub(crate) fn file_error(message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match file_error_type(py) {
        Ok(t) => PyErr::from_type(t.clone(), message),
        Err(_) => Error::new_err(message),
    })
}

/// A library error as a Python exception: its whole chain of context in one message (the
/// libraries name the file, row and column), a `FileError` when the cause is the file system.
pub(crate) fn library(e: &anyhow::Error) -> PyErr {
    let message = format!("{e:#}");
    let io = e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>().is_some()
            || c.downcast_ref::<recording::Error>()
                .is_some_and(|r| matches!(r.kind, recording::ErrorKind::Io(_)))
    });
    if io {
        file_error(message)
    } else {
        error(message)
    }
}

/// [`library`] for a `recording` error.
pub(crate) fn recording(e: recording::Error) -> PyErr {
    library(&anyhow::Error::new(e))
}
