//! microimu recording formats (see `docs/FORMATS.md`): the CSV recording reader and writer.
//!
//! Owns: parsing and writing named columns in SI units, unit conversion on import, and the errors
//! that say where a file is wrong; MCAP recordings (durable writer, tolerant reader,
//! info/doctor/recover) in module `mcap`. Must not know: sensors, calibration, filters, the wire
//! protocol's meaning.
//!
//! A recording is a set of equally long `f64` columns addressed by name. An empty cell is
//! "no sample" and is `NaN` in memory; a non-finite number written in the file is an error, so
//! `NaN` always means "no sample".
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

mod error;
pub mod mcap;
pub mod output;
mod read;
mod recording;
mod stream;
mod units;
mod write;

pub use error::{Error, ErrorKind};
pub use read::{HEADERLESS_SINGLE, ReadOptions};
pub use recording::Recording;
pub use stream::CsvStream;
pub use units::{AccelUnit, GyroUnit, MagUnit, TimeUnit, Units};

/// Column names with a defined meaning and unit (docs/FORMATS.md).
pub mod columns {
    /// Time, s, non-decreasing.
    pub const T: &str = "t";
    /// Specific force, m/s², body frame.
    pub const ACCEL: [&str; 3] = ["ax", "ay", "az"];
    /// Angular rate, rad/s, body frame.
    pub const GYRO: [&str; 3] = ["gx", "gy", "gz"];
    /// Magnetic field, µT (or any consistent unit), body frame.
    pub const MAG: [&str; 3] = ["mx", "my", "mz"];
    /// Temperature, °C (the CC430 diode on the micro-IMU).
    pub const TEMP: &str = "temp";
    /// Gyroscope die temperature, °C (ITG3200 TEMP_OUT).
    pub const TEMP_GYRO: &str = "temp_gyro";
    /// Reference angular rate, rad/s (e.g. a rotation table).
    pub const W_REF: [&str; 3] = ["wx_ref", "wy_ref", "wz_ref"];
    /// Integer pose label.
    pub const POSE: &str = "pose";
    /// Reference position, m, navigation frame.
    pub const POS: [&str; 3] = ["x", "y", "z"];
    /// Reference attitude quaternion (w, x, y, z), body to navigation frame.
    pub const QUAT: [&str; 4] = ["qw", "qx", "qy", "qz"];
}
