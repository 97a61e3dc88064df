//! `basestation export REC.mcap --out REC.csv`: re-decodes the recording's raw USB channel through
//! the same receive path as the live daemon and writes the CSV recording format.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Result, bail};
use pipeline::{Pipeline, PipelineConfig, RecordingBuilder};
use recording::Recording;
use recording::mcap::{self as rmcap, Severity};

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
}

/// Runs the export.
pub fn run(a: Args) -> Result<ExitCode> {
    let rec = load(&a.input, a.device)?;
    rec.write_csv(&a.out)?;
    eprintln!(
        "wrote {} samples of device {} to {}",
        rec.len(),
        rec.meta("device").unwrap_or("?"),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Decodes the `/usb/raw` channel of an MCAP recording into a [`Recording`] of one device
/// (`device`, or the only one heard). Problems in a damaged file are printed as warnings; the
/// readable part is used.
pub fn load(path: &Path, device: Option<u8>) -> Result<Recording> {
    let mut pipeline = Pipeline::new(PipelineConfig::default());
    let mut builder = RecordingBuilder::new(device);
    let mut frames = 0u64;
    let mut session = None;
    let scan = rmcap::for_each_raw(
        path,
        |log_ns, bytes| {
            frames += 1;
            pipeline.push(bytes, log_ns as f64 * 1e-9, &mut |ev| builder.push(&ev));
        },
        |name, meta| {
            if name == rmcap::META_SESSION {
                session = Some(meta.clone());
            }
        },
    )?;
    for i in scan.issues.iter().filter(|i| i.severity == Severity::Error) {
        eprintln!("warning: {}: {i}", path.display());
    }
    if frames == 0 {
        bail!(
            "{}: no {} messages: nothing to decode",
            path.display(),
            rmcap::TOPIC_RAW
        );
    }
    let heard: Vec<u8> = pipeline.devices().map(|d| d.address).collect();
    match device {
        None if heard.len() > 1 => bail!(
            "{}: several devices were recorded ({}): choose one with --device ADDR",
            path.display(),
            list(&heard)
        ),
        Some(d) if !heard.contains(&d) => bail!(
            "{}: device {d} is not in this recording (devices heard: {})",
            path.display(),
            list(&heard)
        ),
        _ => {}
    }
    let mut rec = builder.finish(&pipeline);
    if rec.is_empty() {
        bail!("{}: the raw channel holds no IMU samples", path.display());
    }
    rec.set_meta("source", path.display().to_string());
    if let Some(s) = session {
        for key in ["start_time", "host", "software", "source"] {
            if let Some(v) = s.get(key) {
                rec.set_meta(&format!("session_{key}"), v.replace(['\n', '\r'], " "));
            }
        }
    }
    Ok(rec)
}

fn list(a: &[u8]) -> String {
    if a.is_empty() {
        return "none".into();
    }
    a.iter().map(u8::to_string).collect::<Vec<_>>().join(", ")
}
