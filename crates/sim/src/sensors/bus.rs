//! The micro-IMU's I2C bus: the three sensors behind one `embedded_hal::i2c::I2c`, dispatched by
//! address, plus a delay that only counts the time the firmware asked for.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{ErrorType, I2c, Operation};

use super::hmc6343::{self, Hmc6343};
use super::itg3200::{self, Itg3200};
use super::mma8451q::{self, Mma8451q};
use super::{I2cError, NACK_ADDR, Stimulus};

/// The sensor bus.
#[derive(Clone, Debug)]
pub struct SensorBus {
    /// Accelerometer.
    pub accel: Mma8451q,
    /// Gyroscope.
    pub gyro: Itg3200,
    /// Magnetometer.
    pub mag: Hmc6343,
    /// I2C transactions so far.
    pub transactions: u64,
}

impl SensorBus {
    /// Bus with the three devices.
    pub fn new(accel: Mma8451q, gyro: Itg3200, mag: Hmc6343) -> Self {
        Self {
            accel,
            gyro,
            mag,
            transactions: 0,
        }
    }

    /// Set the true physical input of all sensors.
    pub fn set_stimulus(&mut self, s: &Stimulus) {
        self.accel.set_stimulus(s);
        self.gyro.set_stimulus(s);
        self.mag.set_stimulus(s);
    }
}

impl ErrorType for SensorBus {
    type Error = I2cError;
}

impl I2c for SensorBus {
    fn transaction(&mut self, address: u8, ops: &mut [Operation<'_>]) -> Result<(), I2cError> {
        self.transactions += 1;
        match address {
            mma8451q::ADDRESS => self.accel.transaction(address, ops),
            itg3200::ADDRESS => self.gyro.transaction(address, ops),
            hmc6343::ADDRESS => self.mag.transaction(address, ops),
            _ => Err(NACK_ADDR),
        }
    }
}

/// A delay that returns at once and accumulates the requested time, ns.
#[derive(Clone, Copy, Debug, Default)]
pub struct CountingDelay {
    /// Total requested delay, ns.
    pub total_ns: u64,
}

impl DelayNs for CountingDelay {
    fn delay_ns(&mut self, ns: u32) {
        self.total_ns += u64::from(ns);
    }
}
