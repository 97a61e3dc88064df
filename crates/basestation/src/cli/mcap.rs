//! `basestation mcap info|doctor|recover`: the upstream `mcap` CLI's inspection verbs (that CLI
//! is not published on the package registries), with its output style and exit codes.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Subcommand;
use recording::mcap::{self as rmcap, DoctorOptions, Severity};

/// Inspect and repair MCAP recordings.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    verb: Verb,
}

#[derive(Subcommand, Debug)]
enum Verb {
    /// Report statistics about an MCAP file: messages, duration, channels and rates,
    /// compression, metadata.
    Info {
        /// The MCAP file.
        file: PathBuf,
    },
    /// Check an MCAP file's structure; exits 1 when it finds errors (warnings alone exit 0).
    Doctor {
        /// The MCAP file.
        file: PathBuf,
        /// Treat decreasing log times as errors.
        #[arg(long)]
        strict_message_order: bool,
    },
    /// Rebuild a valid, indexed MCAP file from whatever is readable. Exits 0 when everything
    /// was recovered, 3 when data had to be dropped, 1 when nothing could be recovered.
    Recover {
        /// The damaged or unfinished MCAP file.
        file: PathBuf,
        /// Where to write the repaired file (must differ from the input).
        #[arg(short, long)]
        out: PathBuf,
    },
}

/// Runs the verb.
pub fn run(a: Args) -> Result<ExitCode> {
    match a.verb {
        Verb::Info { file } => {
            let info = rmcap::info(&file)?;
            print!("{info}");
            Ok(ExitCode::SUCCESS)
        }
        Verb::Doctor {
            file,
            strict_message_order,
        } => {
            println!("Examining {}", file.display());
            let rep = rmcap::doctor(
                &file,
                &DoctorOptions {
                    strict_message_order,
                },
            )?;
            for i in &rep.issues {
                match i.severity {
                    Severity::Error => eprintln!("{i}"),
                    Severity::Warning => println!("{i}"),
                }
            }
            if rep.scan.issues_dropped > 0 {
                eprintln!("… and {} more problems", rep.scan.issues_dropped);
            }
            let errors = rep
                .issues
                .iter()
                .filter(|i| i.severity == Severity::Error)
                .count();
            let warnings = rep.issues.len() - errors;
            println!(
                "{} messages, {} chunks ({} bad): {errors} errors, {warnings} warnings",
                rep.messages,
                rep.scan.chunks_ok + rep.scan.chunks_bad,
                rep.scan.chunks_bad
            );
            Ok(if rep.has_errors() {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            })
        }
        Verb::Recover { file, out } => {
            let rep = offline::mcap::recover(&file, &out)?;
            for i in &rep.scan.issues {
                if i.severity == Severity::Error {
                    eprintln!("{i}");
                }
            }
            eprintln!(
                "recovered {} messages, {} metadata records, {} attachments into {}; {} chunks lost, {} messages on unreadable channels dropped",
                rep.messages,
                rep.metadata,
                rep.attachments,
                out.display(),
                rep.chunks_lost,
                rep.messages_dropped
            );
            Ok(if rep.nothing() {
                eprintln!("nothing could be recovered");
                ExitCode::FAILURE
            } else if rep.lossy() {
                ExitCode::from(3)
            } else {
                ExitCode::SUCCESS
            })
        }
    }
}
