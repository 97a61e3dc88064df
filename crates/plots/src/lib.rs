//! The figures of microimu, PNG or SVG by extension: Allan deviation ([`allan`]), trajectory
//! ([`trajectory`]), calibration reports ([`calib_report`]), and the plotters plumbing with an
//! embedded font ([`figure`]) so that text renders the same on any machine, without fontconfig.
//!
//! Owns: drawing. Figures take the typed results of the `offline` crate. Must not know: files
//! other than the image written, command lines, how the results were computed.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod allan;
pub mod calib_report;
pub mod figure;
pub mod trajectory;

pub use allan::save_allan;
pub use calib_report::save_report;
pub use figure::{Figure, save};
pub use trajectory::{TrackFigure, save_trajectory};
