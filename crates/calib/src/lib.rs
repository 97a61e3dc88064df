//! Calibration of the micro-IMU sensors (paper section IV-A, eqs. 1–11).
//!
//! Owns: the error models and their fits. Must not know: file formats on disk beyond the calibration
//! TOML, radio packets, the CLI.
