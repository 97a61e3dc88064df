//! `basestation export REC.mcap --out REC.csv`: re-decodes the recording's raw USB channel through
//! the same receive path as the live daemon and writes the CSV recording format
//! (`offline::export`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

/// Export an MCAP recording to the CSV recording format (docs/FORMATS.md).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MCAP recording (damaged or unfinished files are read as far as possible).
    input: PathBuf,
    /// The CSV file to write.
    #[arg(short, long)]
    out: PathBuf,
    /// Radio address of the device to export, when the recording holds several.
    #[arg(long, value_name = "ADDR")]
    device: Option<u8>,
    /// Receiver the device was heard on (0 = the first; see `mcap info` for `/rx<k>/…` topics).
    #[arg(long, value_name = "K", default_value_t = 0)]
    receiver: u32,
}

/// Runs the export.
pub fn run(a: Args) -> Result<ExitCode> {
    let rec = offline::export::export(&a.input, &a.out, a.receiver, a.device, &mut |n| {
        eprintln!("{n}")
    })?;
    eprintln!(
        "wrote {} samples of device {} to {}",
        rec.len(),
        rec.meta("device").unwrap_or("?"),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
