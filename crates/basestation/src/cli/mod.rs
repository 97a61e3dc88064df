//! One module per `basestation` subcommand; each exposes `Args` (clap) and `run`, which parses,
//! calls the `offline` library (and `plots` for figures) and prints.
pub mod allan;
pub mod apply;
pub mod calibrate;
pub mod default_run;
pub mod export;
pub mod mcap;
pub mod run;
pub mod simulate;
pub mod track;
