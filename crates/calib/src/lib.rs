//! Calibration of the micro-IMU sensors (paper section IV-A, eqs. 1–11).
//!
//! Owns: the error models (`measured = S (true + B)`, eqs. 2, 7, 9; offset drift O(T), eq. 1),
//! their fits — accelerometer multi-position ([`accel`]), gyroscope rotation table and imu_tk-style
//! pose-to-pose integration ([`gyro`]), magnetometer ellipsoid ([`mag`]), temperature spline
//! ([`temperature`]) — with standard errors, observability and the Table III figures, and the
//! calibration TOML ([`file`]). Must not know: file formats on disk beyond the calibration TOML,
//! radio packets, the CLI. Inputs are plain arrays in SI units.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
// `!(x > 0.0)` is meant: it is also true for NaN, which must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Axis loops `for a in 0..3` index several arrays at once; iterators would hide that.
#![allow(clippy::needless_range_loop)]

pub mod accel;
pub mod detect;
pub mod error;
pub mod file;
pub mod gyro;
pub mod lsq;
pub mod mag;
pub mod normfit;
pub mod observability;
pub mod spline;
pub mod stats;
pub mod temperature;
pub mod triad;

pub use error::{Error, Result};
pub use lsq::Loss;
pub use triad::Triad;
