//! The offline operations of microimu as library functions, shared by the `basestation` CLI,
//! the Python bindings and the dashboard: reading any recording ([`input`]), evenly spaced series
//! and the gap policy ([`series`]), Allan analysis ([`allan`]), calibration fits
//! ([`calibrate`]) and the calibration file on disk ([`calfile`]), applying a calibration
//! ([`apply`]), tracking ([`track`]), simulation ([`simulate`]), MCAP export and repair
//! ([`export`], [`mcap`]).
//!
//! Owns: the orchestration of the domain crates (`recording`, `pipeline`, `calib`, `allan`,
//! `ekf`, `sim`) over files and recordings, with typed options and typed results; the messages
//! that name the file, row and column. Must not know: command lines, consoles, progress bars,
//! plots, the daemon. Functions never print and never exit: notes and warnings go to a
//! [`notice::Notify`] callback as they arise, progress to [`allan::Progress`].
//!
//! Units are SI everywhere (m/s², rad/s, µT, °C, s, Hz); samples in and out are plain
//! `[f64; 3]` triples and `f64` columns.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
// `!(x > 0.0)` is meant: it is also true for NaN, which must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Axis loops `for a in 0..3` index several arrays at once; iterators would hide that.
#![allow(clippy::needless_range_loop)]

pub mod allan;
pub mod apply;
pub mod calfile;
pub mod calibrate;
pub mod checks;
pub mod export;
pub mod input;
pub mod mcap;
pub mod notice;
pub mod series;
pub mod simulate;
pub mod track;

pub use notice::{Notice, Notify};
