//! Register-level I2C models of the micro-IMU's sensors and the CC430 temperature ADC.
//!
//! Each model holds its register file, takes the true physical input through [`Stimulus`], and
//! computes a measurement only when the firmware reads the output registers (lazy: a register
//! that is never read costs nothing).

pub mod bus;
pub mod cc430_temp;
pub mod hmc6343;
pub mod itg3200;
pub mod mma8451q;

use embedded_hal::i2c::{ErrorKind, NoAcknowledgeSource};
use nalgebra::Vector3;

/// Standard gravity, m/s² (the MMA8451Q's "g").
pub const G0: f64 = 9.80665;

/// True physical input to the sensors at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stimulus {
    /// True time, s.
    pub t: f64,
    /// Specific force in the body (sensor) frame, m/s².
    pub f_b: Vector3<f64>,
    /// Angular rate of the body, body frame, rad/s.
    pub omega_b: Vector3<f64>,
    /// Magnetic flux density in the body frame, µT.
    pub m_b: Vector3<f64>,
    /// Temperature of the board (all dies), °C.
    pub temp_c: f64,
}

impl Default for Stimulus {
    fn default() -> Self {
        Self {
            t: 0.0,
            f_b: Vector3::new(0.0, 0.0, G0),
            omega_b: Vector3::zeros(),
            m_b: Vector3::zeros(),
            temp_c: 25.0,
        }
    }
}

/// I2C error of the simulated bus.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct I2cError(pub ErrorKind);

impl embedded_hal::i2c::Error for I2cError {
    fn kind(&self) -> ErrorKind {
        self.0
    }
}

impl core::fmt::Display for I2cError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "simulated I2C error: {:?}", self.0)
    }
}

impl std::error::Error for I2cError {}

pub(crate) const NACK_ADDR: I2cError =
    I2cError(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Address));
pub(crate) const NACK_DATA: I2cError =
    I2cError(ErrorKind::NoAcknowledge(NoAcknowledgeSource::Data));

/// Round to the nearest integer code and clamp to `[lo, hi]` (saturation at full scale).
#[inline]
pub fn quantise(x: f64, lo: i32, hi: i32) -> i32 {
    let r = x.round();
    if r.is_nan() {
        0
    } else if r < lo as f64 {
        lo
    } else if r > hi as f64 {
        hi
    } else {
        r as i32
    }
}
