//! The libraries' notes and warnings as Python warnings (`warnings.warn`, `UserWarning`), so
//! that they show once by default and can be filtered or turned into errors.

use std::ffi::CString;

use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;

/// Issues every notice of `notices` as a `UserWarning` (its text as the console shows it).
pub(crate) fn warn(py: Python<'_>, notices: &[offline::Notice]) -> PyResult<()> {
    let category = py.get_type::<PyUserWarning>();
    for n in notices {
        let text = CString::new(n.to_string().replace('\0', " "))
            .map_err(|e| crate::error::error(e.to_string()))?;
        PyErr::warn(py, category.as_any(), &text, 1)?;
    }
    Ok(())
}
