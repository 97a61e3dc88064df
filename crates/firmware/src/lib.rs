//! The CC430 firmware of the micro-IMU as portable `no_std` code over `embedded-hal` 1.0.
//!
//! Owns: sensor initialisation sequences, the 640 Hz sampling loop, packet assembly.
//! Must not know: the host, simulated physics, radio channel errors.
#![no_std]
