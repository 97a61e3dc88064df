//! One module per `basestation` subcommand; each exposes `Args` (clap) and `run`.
