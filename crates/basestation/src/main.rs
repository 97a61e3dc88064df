//! `basestation`: the microimu base station (daemon, recording, offline tools).

mod cli;
mod input;
mod plot;

use clap::{Parser, Subcommand};

/// microimu base station: receive, decode, calibrate, track and record a wireless micro-IMU.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    // Subcommands: one variant per module in `cli/`, e.g. `Allan(cli::allan::Args)`.
    /// Inspect and repair MCAP recordings (info, doctor, recover).
    Mcap(cli::mcap::Args),
    /// Export an MCAP recording to the CSV recording format.
    Export(cli::export::Args),
    /// Allan deviation and IEEE 952 noise parameters (N, B, K) of a static recording.
    Allan(cli::allan::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: anyhow::Result<std::process::ExitCode> = match cli.command {
        None => {
            println!("microimu basestation {}", env!("CARGO_PKG_VERSION"));
            Ok(std::process::ExitCode::SUCCESS)
        }
        Some(command) => match command {
            Command::Mcap(a) => cli::mcap::run(a),
            Command::Export(a) => cli::export::run(a),
            Command::Allan(a) => cli::allan::run(a),
        },
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
