//! Reading recordings for the offline operations: CSV, MCAP and the receiver's raw USB byte
//! stream (`.bin`) alike, the reader chosen by extension.
//!
//! An MCAP recording and a raw stream are decoded from the receiver's bytes by the same receive
//! path as the live daemon (`pipeline`), so offline tools see exactly what the live pipeline saw:
//! nominal SI scales, lost samples kept as jumps in `t`.

use std::collections::BTreeSet;
use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use pipeline::{Pipeline, PipelineConfig, RecordingBuilder};
use recording::mcap::{self as rmcap, Severity};
use recording::{CsvStream, ReadOptions, Recording, Units};

use crate::notice::{Notice, Notify};

/// How to read an input.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct InputOptions {
    /// Foreign units of a CSV file (`g,deg/s,mG`, docs/FORMATS.md), converted to SI on import;
    /// `None` = SI. An error for MCAP and raw streams, which are in SI already.
    pub units: Option<String>,
    /// Receiver of an MCAP recording (0 = the first or only one).
    pub receiver: u32,
    /// Radio address of the device to read when the recording holds several.
    pub device: Option<u8>,
}

/// The file formats an input can have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// The CSV recording format (docs/FORMATS.md); any extension that is not one of the others.
    Csv,
    /// An MCAP recording of `basestation run --record` (`.mcap`).
    Mcap,
    /// The receiver's raw USB byte stream (`.bin`).
    Bin,
}

impl Format {
    /// The format of `path`, by its extension (case-insensitive).
    pub fn of(path: &Path) -> Format {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        match ext.as_str() {
            "mcap" => Format::Mcap,
            "bin" => Format::Bin,
            _ => Format::Csv,
        }
    }
}

/// Reads a recording in SI units, choosing the reader by extension. `notify` gets the problems
/// of a damaged MCAP file (the readable part is used).
pub fn read(path: &Path, opts: &InputOptions, notify: Notify) -> Result<Recording> {
    let format = Format::of(path);
    if format != Format::Csv && opts.units.is_some() {
        let what = match format {
            Format::Mcap => "MCAP recordings",
            _ => "raw USB streams",
        };
        bail!(
            "{}: --units applies to CSV files; {what} are in SI already",
            path.display()
        );
    }
    match format {
        Format::Mcap => read_mcap(path, opts.receiver, opts.device, notify),
        Format::Bin => read_bin(path, opts.device),
        Format::Csv => {
            let rec = read_csv(path, opts.units.as_deref())?;
            if opts.units.is_none() {
                for n in unit_hints(&rec) {
                    notify(Notice::warning(format!("{}: {n}", path.display())));
                }
            }
            Ok(rec)
        }
    }
}

/// Largest rate any MEMS gyroscope measures, rad/s (2000 °/s full scale is 34.9 rad/s):
/// larger values are degrees per second read as radians.
pub const GYRO_PLAUSIBLE_MAX: f64 = 40.0;

/// What the data of a recording read as SI say about their units, as sentences naming the fix:
/// accelerometer norms near 1 (g, not m/s²), gyroscope rates beyond any sensor's range (°/s,
/// not rad/s), time steps a thousand times the stated rate's (ms, not s). Empty when nothing
/// looks wrong.
pub fn unit_hints(rec: &Recording) -> Vec<String> {
    let mut out = Vec::new();
    let median = |mut v: Vec<f64>| -> Option<f64> {
        v.retain(|x| x.is_finite());
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(v[v.len() / 2])
    };
    if let Ok([x, y, z]) = rec.require3(recording::columns::ACCEL) {
        let norms = (0..x.len()).map(|i| (x[i] * x[i] + y[i] * y[i] + z[i] * z[i]).sqrt());
        if let Some(m) = median(norms.collect())
            && (0.5..2.0).contains(&m)
        {
            out.push(format!(
                "the accelerometer's median norm is {m:.3}, about 1: the values look like g, not m/s² (give --units g)"
            ));
        }
    }
    if let Ok([x, y, z]) = rec.require3(recording::columns::GYRO) {
        let max = x
            .iter()
            .chain(y)
            .chain(z)
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        if max > GYRO_PLAUSIBLE_MAX {
            out.push(format!(
                "the gyroscope reaches {max:.1}, beyond any MEMS gyroscope's range in rad/s ({GYRO_PLAUSIBLE_MAX}): the values look like °/s (give --units deg/s)"
            ));
        }
    }
    if let (Ok(t), Some(rate)) = (
        rec.require(recording::columns::T),
        rec.meta("rate_hz").and_then(|r| r.parse::<f64>().ok()),
    ) && rate > 0.0
        && let Some(dt) = median(t.windows(2).map(|w| w[1] - w[0]).collect())
        && dt > 100.0 / rate
    {
        out.push(format!(
            "time steps of {dt:.4} against a stated rate of {rate} Hz ({:.4} s): the time stamps look like milliseconds (give them in s, or --units t=ms when the file is in ms)",
            1.0 / rate
        ));
    }
    out
}

/// Reads a CSV recording, converting foreign units (`g,deg/s,mG`) on import.
pub fn read_csv(path: &Path, units: Option<&str>) -> Result<Recording> {
    let opts = csv_options(units)?;
    // recording::Error already names the file, line and column.
    Ok(Recording::read_csv(path, &opts)?)
}

fn csv_options(units: Option<&str>) -> Result<ReadOptions> {
    Ok(ReadOptions {
        units: match units {
            Some(spec) => Units::parse(spec)?,
            None => Units::default(),
        },
    })
}

/// Decodes the `/usb/raw` channel of receiver `receiver` (0 = the first) of an MCAP recording
/// into a [`Recording`] of one device (`device`, or the only one heard). Problems in a damaged
/// file go to `notify` as warnings; the readable part is used.
pub fn read_mcap(
    path: &Path,
    receiver: u32,
    device: Option<u8>,
    notify: Notify,
) -> Result<Recording> {
    let mut pipeline = Pipeline::new(PipelineConfig::default());
    let mut builder = RecordingBuilder::new(device);
    let mut frames = 0u64;
    let mut receivers = BTreeSet::new();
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
        notify(Notice::warning(format!("{}: {i}", path.display())));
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
    check_device(path, device, &pipeline)?;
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

/// Decodes a raw USB byte stream file (`basestation simulate --raw`, a serial capture) into a
/// [`Recording`] of one device (`device`, or the only one heard).
pub fn read_bin(path: &Path, device: Option<u8>) -> Result<Recording> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut pipeline = Pipeline::new(PipelineConfig::default());
    let mut builder = RecordingBuilder::new(device);
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = file
            .read(&mut buf)
            .with_context(|| format!("reading {}", path.display()))?;
        if n == 0 {
            break;
        }
        pipeline.push(&buf[..n], 0.0, &mut |ev| builder.push(&ev));
    }
    check_device(path, device, &pipeline)?;
    let mut rec = builder.finish(&pipeline);
    if rec.is_empty() {
        bail!(
            "{}: the byte stream holds no IMU samples (is it a raw USB stream?)",
            path.display()
        );
    }
    rec.set_meta("source", path.display().to_string());
    Ok(rec)
}

/// Refuses an ambiguous or absent device choice.
fn check_device(path: &Path, device: Option<u8>, pipeline: &Pipeline) -> Result<()> {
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
        _ => Ok(()),
    }
}

fn list(a: &[u8]) -> String {
    if a.is_empty() {
        return "none".into();
    }
    a.iter().map(u8::to_string).collect::<Vec<_>>().join(", ")
}

/// An input opened for row-by-row reading of selected columns: a CSV file is streamed (one row
/// in memory, for recordings of hours); MCAP and raw streams are decoded into memory first.
pub struct Source {
    inner: SourceKind,
}

enum SourceKind {
    Csv {
        path: PathBuf,
        opts: ReadOptions,
        probe: Box<CsvStream>,
    },
    Memory(Recording),
}

impl Source {
    /// Opens `path` (reader by extension, as [`read`]).
    pub fn open(path: &Path, opts: &InputOptions, notify: Notify) -> Result<Source> {
        let inner = match Format::of(path) {
            Format::Csv => {
                let opts = csv_options(opts.units.as_deref())?;
                let probe = Box::new(CsvStream::open(path, &opts, &[])?);
                SourceKind::Csv {
                    path: path.to_path_buf(),
                    opts,
                    probe,
                }
            }
            _ => SourceKind::Memory(read(path, opts, notify)?),
        };
        Ok(Source { inner })
    }

    /// A recording already in memory.
    pub fn from_recording(rec: Recording) -> Source {
        Source {
            inner: SourceKind::Memory(rec),
        }
    }

    /// All column names, in file order.
    pub fn names(&self) -> &[String] {
        match &self.inner {
            SourceKind::Csv { probe, .. } => probe.file_columns(),
            SourceKind::Memory(r) => r.names(),
        }
    }

    /// Metadata value for `key`.
    pub fn meta(&self, key: &str) -> Option<&str> {
        match &self.inner {
            SourceKind::Csv { probe, .. } => probe.meta(key),
            SourceKind::Memory(r) => r.meta(key),
        }
    }

    /// Rows of `columns` (in that order; a name may repeat); a missing column is an error.
    pub fn select(self, columns: &[&str]) -> Result<Rows> {
        match self.inner {
            SourceKind::Csv { path, opts, probe } => {
                drop(probe);
                let stream = CsvStream::open(&path, &opts, columns)?;
                Ok(Rows {
                    inner: RowsKind::Csv(Box::new(stream)),
                })
            }
            SourceKind::Memory(mut rec) => {
                let mut cols: Vec<Vec<f64>> = Vec::with_capacity(columns.len());
                for (i, name) in columns.iter().enumerate() {
                    // Moved out of the recording without a copy; a repeated name is copied.
                    let v = match columns[..i].iter().position(|c| c == name) {
                        Some(j) => cols[j].clone(),
                        None => {
                            rec.require(name)?;
                            rec.remove_column(name).unwrap_or_default()
                        }
                    };
                    cols.push(v);
                }
                let len = rec.len();
                Ok(Rows {
                    inner: RowsKind::Memory { cols, next: 0, len },
                })
            }
        }
    }
}

/// Selected columns of a [`Source`], row by row.
pub struct Rows {
    inner: RowsKind,
}

enum RowsKind {
    Csv(Box<CsvStream>),
    Memory {
        cols: Vec<Vec<f64>>,
        next: usize,
        len: usize,
    },
}

impl Rows {
    /// Reads the next row's cells into `out` (SI, NaN for empty cells); `Ok(false)` at the end.
    /// `out.len()` must equal the number of selected columns.
    pub fn next_row(&mut self, out: &mut [f64]) -> Result<bool> {
        match &mut self.inner {
            RowsKind::Csv(s) => Ok(s.next_row(out)?),
            RowsKind::Memory { cols, next, len } => {
                if *next >= *len {
                    return Ok(false);
                }
                for (o, c) in out.iter_mut().zip(cols.iter()) {
                    *o = c[*next];
                }
                *next += 1;
                Ok(true)
            }
        }
    }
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

    fn mcap(path: &Path, device: Option<u8>) -> Result<Recording> {
        read_mcap(path, 0, device, &mut crate::notice::ignore)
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
            let got = mcap(&path, Some(addr)).unwrap();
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
        let e = mcap(&path, None).unwrap_err().to_string();
        assert!(e.contains("several devices") && e.contains("3, 9"), "{e}");
        let e = mcap(&path, Some(5)).unwrap_err().to_string();
        assert!(e.contains("device 5 is not in this recording"), "{e}");
    }

    #[test]
    fn a_raw_stream_reads_like_its_mcap_and_needs_a_device_choice() {
        let dir = tempfile::tempdir().unwrap();
        let bytes = two_device_stream();
        let bin = dir.path().join("two.bin");
        std::fs::write(&bin, &bytes).unwrap();
        let opts = InputOptions {
            device: Some(9),
            ..Default::default()
        };
        let got = read(&bin, &opts, &mut crate::notice::ignore).unwrap();
        let (want, _) = pipeline::decode_to_recording(&bytes, Some(9));
        assert_eq!(got.column("gx"), want.column("gx"));
        assert_eq!(got.len(), 1600);
        let e = read(&bin, &InputOptions::default(), &mut crate::notice::ignore).unwrap_err();
        assert!(e.to_string().contains("several devices"), "{e}");
        let opts = InputOptions {
            units: Some("g".into()),
            ..opts
        };
        let e = read(&bin, &opts, &mut crate::notice::ignore).unwrap_err();
        assert!(e.to_string().contains("--units applies to CSV"), "{e}");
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
        let got = mcap(&cut, Some(3)).unwrap();
        assert!(got.len() > 100 && got.len() < 1600, "{}", got.len());
        let (want, _) = pipeline::decode_to_recording(&bytes, Some(3));
        let n = got.len();
        assert_eq!(got.column("gx").unwrap(), &want.column("gx").unwrap()[..n]);
    }
}
