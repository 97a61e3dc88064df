//! Host-side model of the micro-IMU hardware: register-level sensors with error models,
//! the firmware clock, the radio channel and the USB receiver, and scenarios with ground truth.
//!
//! Owns: simulated physics and error injection. Must not know: calibration or tracking algorithms.
