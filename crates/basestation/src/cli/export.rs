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
    /// Receiver the device was heard on (0 = the first; see `mcap info` for `/rx<k>/…` topics).
    #[arg(long, value_name = "K", default_value_t = 0)]
    receiver: u32,
}

/// Runs the export.
pub fn run(a: Args) -> Result<ExitCode> {
    let rec = load_from(&a.input, a.receiver, a.device)?;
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
    load_from(path, 0, device)
}

/// [`load`] for a device of receiver `receiver` (0 = the first or only one).
pub fn load_from(path: &Path, receiver: u32, device: Option<u8>) -> Result<Recording> {
    let mut pipeline = Pipeline::new(PipelineConfig::default());
    let mut builder = RecordingBuilder::new(device);
    let mut frames = 0u64;
    let mut receivers = std::collections::BTreeSet::new();
    let mut session = None;
    let scan = rmcap::for_each_raw_by_receiver(
        path,
        |rx, log_ns, bytes| {
            receivers.insert(rx);
            if rx == receiver {
                frames += 1;
                pipeline.push(bytes, log_ns as f64 * 1e-9, &mut |ev| builder.push(&ev));
            }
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
    if frames == 0 && receiver != 0 {
        bail!(
            "{}: no receiver {receiver} in this recording (receivers: {})",
            path.display(),
            receivers
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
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

#[cfg(test)]
mod tests {
    use super::*;
    use firmware_proto::payload::{ImuPayload, ImuSample, Payload};
    use firmware_proto::{RadioFrame, RadioPacket, RadioReception, UsbFrame};
    use recording::mcap::{Recorder, RecorderOptions, SessionInfo};

    /// A USB byte stream of two interleaved devices, 400 IMU packets each.
    fn two_device_stream() -> Vec<u8> {
        let mut out = Vec::new();
        for k in 0..400u64 {
            for address in [3u8, 9] {
                let mut imu = ImuPayload {
                    first_counter: (4 * k) as u16,
                    ..ImuPayload::default()
                };
                for (j, s) in imu.samples.iter_mut().enumerate() {
                    let i = (4 * k + j as u64) as i16;
                    let a = [i % 1000, -(i % 500), 2048 + i16::from(address)];
                    *s = ImuSample::from_raw(a, [i % 3000, 7, -7]);
                }
                let packet = RadioPacket {
                    address,
                    sequence: (k % 256) as u8,
                    payload: Payload::Imu(imu),
                };
                let mut frame = [0u8; 64];
                let n = packet.encode_without_crc(&mut frame).unwrap();
                let rx = RadioReception {
                    timestamp_us: (1_000_000 + k * 6250) as u32,
                    rssi_raw: -40,
                    lqi_status: 0x80 | 20,
                    frame: RadioFrame::parse(&frame[..n]).unwrap(),
                };
                let mut wire = [0u8; 96];
                let m = UsbFrame::Radio(rx).encode(&mut wire).unwrap();
                out.extend_from_slice(&wire[..m]);
            }
        }
        out
    }

    fn record(path: &Path, bytes: &[u8]) {
        let session = SessionInfo::now("test", "test");
        let mut rec = Recorder::create(path, &session, RecorderOptions::default()).unwrap();
        // Odd read sizes: frames split across USB reads, as from a serial port.
        for (k, piece) in bytes.chunks(37).enumerate() {
            rec.write_raw(1_700_000_000_000_000_000 + k as u64 * 1_000_000, piece)
                .unwrap();
        }
        rec.finish().unwrap();
    }

    #[test]
    fn export_decodes_the_raw_channel_like_the_live_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("two.mcap");
        let bytes = two_device_stream();
        record(&path, &bytes);
        for addr in [3u8, 9] {
            let got = load(&path, Some(addr)).unwrap();
            let (want, _) = pipeline::decode_to_recording(&bytes, Some(addr));
            assert_eq!(got.len(), 1600);
            assert_eq!(got.len(), want.len());
            for name in ["t", "ax", "ay", "az", "gx", "gy", "gz"] {
                assert_eq!(
                    got.column(name),
                    want.column(name),
                    "{name} of device {addr}"
                );
            }
            assert_eq!(got.meta("device"), Some(addr.to_string().as_str()));
        }
        let e = load(&path, None).unwrap_err().to_string();
        assert!(e.contains("several devices") && e.contains("3, 9"), "{e}");
        let e = load(&path, Some(5)).unwrap_err().to_string();
        assert!(e.contains("device 5 is not in this recording"), "{e}");
    }

    #[test]
    fn export_of_a_cut_recording_keeps_the_readable_prefix() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("two.mcap");
        let bytes = two_device_stream();
        record(&path, &bytes);
        let full = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &full[..full.len() * 2 / 3]).unwrap();
        let got = load(&cut, Some(3)).unwrap();
        assert!(got.len() > 100 && got.len() < 1600, "{}", got.len());
        let (want, _) = pipeline::decode_to_recording(&bytes, Some(3));
        let n = got.len();
        assert_eq!(got.column("gx").unwrap(), &want.column("gx").unwrap()[..n]);
    }
}
