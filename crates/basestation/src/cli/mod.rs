//! One module per `basestation` subcommand; each exposes `Args` (clap) and `run`.
pub mod export;
pub mod mcap;
pub mod allan;
