//! Host-side model of the micro-IMU hardware: register-level sensors with error models,
//! the firmware clock, the radio channel and the USB receiver, and scenarios with ground truth.
//!
//! Owns: simulated physics and error injection ([`errors`], [`noise`], [`sensors`]), the
//! device assembly around the real `firmware` crate ([`device`]), the crystal clocks
//! ([`clock`]), the radio channel ([`channel`]), the USB receiver ([`receiver`]) and the
//! end-to-end run loop ([`run`]) and the scenario files with their experiments ([`scenario`]). Must not know: calibration or tracking algorithms, time
//! reconstruction, the base station's decoding beyond what tests use to check bytes.
//!
//! Determinism: every random draw comes from a ChaCha8 stream derived from one seed (see
//! [`device::rng_for`]), so a scenario and seed reproduce the same bytes on every platform.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod channel;
pub mod clock;
pub mod device;
pub mod errors;
pub mod noise;
pub mod receiver;
pub mod run;
pub mod scenario;
pub mod sensors;

pub use channel::{Channel, ChannelConfig, ChannelStats};
pub use device::{Device, DeviceConfig, UnitParams};
pub use receiver::Receiver;
pub use sensors::Stimulus;
