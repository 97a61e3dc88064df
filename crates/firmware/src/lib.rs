//! The CC430 firmware of the micro-IMU as portable `no_std` code over `embedded-hal` 1.0.
//!
//! Owns: the sensor register maps it uses ([`regs`]), the initialisation sequences ([`init`]),
//! the sample schedule that makes the sample rate from the 32768 Hz ACLK crystal ([`schedule`]),
//! the sampling loop and packet assembly with `firmware-proto` ([`Firmware`]), and the small
//! hardware traits it needs beyond embedded-hal ([`hw`]: radio, sample timer, temperature ADC).
//!
//! Must not know: the host, simulated physics, radio channel errors. No std, no alloc, no
//! panicking paths on sensor or radio input; it builds for `thumbv7em-none-eabihf`.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
#![no_std]
#![forbid(unsafe_code)]

pub mod hw;
pub mod init;
pub mod regs;
mod sampler;
pub mod schedule;

pub use hw::{Radio, SampleTimer, TempCalibration, TemperatureAdc};
pub use init::InitError;
pub use sampler::{Config, ConfigError, FIRMWARE_VERSION, Firmware, SampleError, SampleOutcome};
