//! `basestation`: the microimu base station (daemon, recording, offline tools).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

mod cli;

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
    /// Fit a sensor's calibration (accel, gyro, mag or temperature drift) into a calibration file.
    Calibrate(cli::calibrate::Args),
    /// Apply a calibration file to a recording.
    Apply(cli::apply::Args),
    /// The daemon: receive from serial/TCP/UDP/file/simulated sources, decode, record.
    Run(cli::run::Args),
    /// Simulate a scenario through the device model and write decoded samples + ground truth.
    Simulate(cli::simulate::Args),
    /// Foot-mounted pedestrian tracking (ZUPT-aided INS) with metrics against a reference.
    Track(cli::track::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: anyhow::Result<std::process::ExitCode> = match cli.command {
        None => cli::default_run::run(),
        Some(command) => match command {
            Command::Mcap(a) => cli::mcap::run(a),
            Command::Export(a) => cli::export::run(a),
            Command::Allan(a) => cli::allan::run(a),
            Command::Calibrate(a) => cli::calibrate::run(a),
            Command::Apply(a) => cli::apply::run(a),
            Command::Run(a) => cli::run::run(a),
            Command::Simulate(a) => cli::simulate::run(a),
            Command::Track(a) => cli::track::run(a),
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
