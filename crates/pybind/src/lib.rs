//! The Python package `microimu` (module `microimu._core`): numpy arrays in SI units in, numpy
//! arrays out, computed by the workspace's libraries.
//!
//! Owns: turning Python arguments into the libraries' types (with errors that name the
//! argument, row and fix), running long computations without the GIL and interruptible by
//! Ctrl-C ([`detach`]), and turning results into float64 arrays and small result classes.
//! Must not know: any numerics, file format or protocol detail — each function calls the
//! library function the command-line tool calls (`offline`, `daemon`, `allan`, `ekf`,
//! `firmware-proto`).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

use pyo3::prelude::*;

mod calibration;
mod convert;
mod detach;
mod deviation;
// `create_exception!` expands to an `unsafe impl` of pyo3's type-object trait.
#[allow(unsafe_code)]
mod error;
mod live;
mod metrics;
mod notices;
mod proto;
mod rec;
mod simulation;
mod tracking;

pub use error::Error;

#[pymodule]
#[pyo3(name = "_core")]
fn microimu_core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("FileError", error::file_error_type(py)?)?;
    m.add_function(wrap_pyfunction!(rec::read, m)?)?;
    m.add_class::<rec::Recording>()?;
    m.add_function(wrap_pyfunction!(simulation::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulation::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(calibration::calibrate_accel, m)?)?;
    m.add_function(wrap_pyfunction!(calibration::calibrate_gyro, m)?)?;
    m.add_function(wrap_pyfunction!(calibration::calibrate_mag, m)?)?;
    m.add_function(wrap_pyfunction!(calibration::calibrate_temperature, m)?)?;
    m.add_class::<calibration::TriadSection>()?;
    m.add_class::<calibration::TemperatureSection>()?;
    m.add_class::<calibration::Calibration>()?;
    m.add_function(wrap_pyfunction!(tracking::track, m)?)?;
    m.add_class::<live::Daemon>()?;
    m.add_class::<live::DeviceBatch>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(deviation::allan, m)?)?;
    m.add_class::<deviation::AllanResult>()?;
    m.add_class::<deviation::NoiseParameters>()?;
    m.add_function(wrap_pyfunction!(tracking::orientation, m)?)?;
    m.add_class::<tracking::OnlineTracker>()?;
    m.add_class::<tracking::Trajectory>()?;
    m.add_class::<metrics::Metrics>()?;
    m.add_function(wrap_pyfunction!(metrics::armse_2d, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::align_pyshoe, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::path_length_2d, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::closure, m)?)?;
    m.add_class::<proto::ImuPayload>()?;
    m.add_class::<proto::AuxPayload>()?;
    m.add_class::<proto::InfoPayload>()?;
    m.add_class::<proto::RadioPacket>()?;
    m.add_class::<proto::Reception>()?;
    m.add_class::<proto::ReceiverStatus>()?;
    m.add_class::<proto::FrameError>()?;
    m.add_class::<proto::StreamDecoder>()?;
    Ok(())
}
