//! The microimu live dashboard (egui): every device the daemon hears, its link, its sensors,
//! its attitude and its track, live, for one unit or a thousand.
//!
//! The dashboard embeds the daemon library ([`daemon::Daemon`]) and watches it through its own
//! tap subscription, drained once per frame (bounded and lossy: a window that stalls loses its
//! own updates, counted and shown, and slows nothing else). It is a face: decoding,
//! calibration and tracking are the daemon's; what it computes is presentation only (min/max
//! decimation per pixel column, rates between two updates, a device's path length over the
//! poses it received, the projection of the attitude box).
//!
//! Owns: the dashboard's state apart from drawing ([`state`]: devices as last seen, staleness,
//! selection, table order and filter, bounded histories in [`ring`]s), the decimation
//! ([`decimate`]), the command line ([`cli`]), and the views ([`ui`]).
//!
//! Must not know: how bytes become samples or poses, file formats, how the daemon schedules its
//! threads.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod app;
pub mod cli;
pub mod decimate;
pub mod history;
pub mod replay;
pub mod ring;
pub mod state;
pub mod synthetic;
pub mod ui;
pub mod wizard;

pub use app::{DashboardApp, Live, Settings};
pub use state::DashboardState;
