//! Orientation Kalman filter and zero-velocity-aided pedestrian navigation (paper section V).
//!
//! Owns: strapdown mechanisation, initial alignment from gravity, the paper's orientation filter
//! with ZUPT velocity reset ([`paper`]), a 15-state zero-velocity-aided error-state EKF ([`eskf`]) with an
//! offline RTS smoother ([`smooth`]), stance (zero-velocity) detectors ([`detect`]), the offline
//! driver that checks time stamps and runs a whole recording ([`track`]), the per-sample online
//! tracker that gives the same states after a fixed delay ([`online`]), and trajectory metrics
//! against a reference ([`metrics`]).
//!
//! Must not know: radio packets, files and their formats, calibration fitting. Inputs are SI
//! samples ([`ImuSample`]: s, m/s², rad/s, µT); outputs are states in a right-handed, z-up
//! navigation frame whose origin is the start position and whose x axis is the initial heading of
//! the sensor's x axis.
//!
//! Per-sample filter steps use fixed-size `nalgebra` matrices and do not allocate; the offline
//! driver allocates once per recording (detector statistics, the output trajectory and, when
//! smoothing, the per-sample records of [`smooth`]); the online tracker allocates once, at
//! construction.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod align;
pub mod detect;
mod error;
pub mod eskf;
pub mod mag;
pub mod metrics;
pub mod online;
pub mod paper;
mod prefetch;
pub mod smooth;
pub mod track;
mod types;

pub use error::Error;
pub use types::{ImuSample, NavState};

/// Standard gravity (m/s²), used when the configuration does not estimate it from the data.
pub const STANDARD_GRAVITY: f64 = 9.80665;
