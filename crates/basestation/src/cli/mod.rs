//! One module per `basestation` subcommand; each exposes `Args` (clap) and `run`.
pub mod allan;
pub mod apply;
pub mod calib_report;
pub mod calibrate;
pub mod default_run;
pub mod export;
pub mod mcap;
pub mod run;
pub mod simulate;
pub mod track;
