//! What a daemon run is told: its sources, its recording, its live processing, and where its
//! notices go.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result};
use calib::file::CalibrationFile;
use ekf::track::TrackConfig;
use recording::mcap::RecorderOptions;

use crate::source::SourceSpec;
use crate::tap::Tap;

/// Inputs (byte chunks) the queue between the readers and the processing thread holds.
pub const INPUT_QUEUE_LEN: usize = 4096;

/// A calibration file as the daemon applies it: parsed, with its text (recorded verbatim as the
/// recording's `calibration` metadata) and where it came from.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The parsed file.
    pub file: CalibrationFile,
    /// Its text, as read.
    pub text: String,
    /// Where it came from (a path), recorded beside the text; without it the recording gets no
    /// calibration metadata.
    pub source: Option<String>,
}

impl Calibration {
    /// Parses `text` (the caller adds the context that names its origin).
    pub fn from_text(text: String, source: Option<String>) -> Result<Self> {
        let file = CalibrationFile::parse(&text)?;
        Ok(Self { file, text, source })
    }

    /// Reads and parses the calibration file at `path`; errors name the file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading calibration {}", path.display()))?;
        let source = path.to_str().map(str::to_string);
        Self::from_text(text, source).with_context(|| format!("calibration {}", path.display()))
    }
}

/// What a notice is about, so that a face can decide which to show as they come.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoticeKind {
    /// A source or stream event (a port retried, a connection closed, a sink that failed).
    Source,
    /// The recording stopped early (full disk, I/O error); the live pipeline goes on.
    RecordingStopped,
}

/// Something the user should know while the daemon runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Notice {
    /// What it is about.
    pub kind: NoticeKind,
    /// The message, one line, without a program-name prefix.
    pub text: String,
}

/// Receives notices on the processing thread as they happen; it must not block for long.
pub type NoticeFn = Arc<dyn Fn(&Notice) + Send + Sync>;

/// Where a simulated source is, for a progress display.
#[derive(Debug, Clone, Copy)]
pub struct SimProgress<'a> {
    /// The source's label (`sim:walk,…`).
    pub label: &'a str,
    /// Simulated time reached, s.
    pub simulated_s: f64,
    /// The scenario's length, s.
    pub duration_s: f64,
    /// The simulation has ended (the last call).
    pub finished: bool,
}

/// Receives a simulated source's progress once per simulated second and once at its end, on
/// its reader thread.
pub type SimProgressFn = Arc<dyn Fn(&SimProgress<'_>) + Send + Sync>;

/// Everything a daemon run needs. `DaemonConfig::new(sources)` gives the defaults of
/// `basestation run`; the fields say what each changes.
pub struct DaemonConfig {
    /// Byte sources (at least one).
    pub sources: Vec<SourceSpec>,
    /// Record raw bytes, decoded samples and poses to this MCAP file.
    pub record: Option<PathBuf>,
    /// The recorder's settings (compression level, chunk size, …).
    pub recorder: RecorderOptions,
    /// Keep every device's decoded samples and (when tracking) its kept poses for the
    /// [`Summary`](crate::Summary) (up to 4 h per device); off, only counters are kept.
    pub collect_samples: bool,
    /// Stop after this many seconds of host time.
    pub duration_s: Option<f64>,
    /// Pace simulated sources to real time (default: as fast as possible). A real-time
    /// simulation counts as a live source: a recording that falls behind drops and counts.
    pub realtime: bool,
    /// Calibration applied to every sample before tracking.
    pub calibration: Option<Calibration>,
    /// Run the ZUPT tracker on every device with this configuration.
    pub track: Option<TrackConfig>,
    /// Keep (record, collect, tap) every k-th pose; 1 = every sample's.
    pub pose_every: u32,
    /// Software name and version written into the recording's session metadata.
    pub software: String,
    /// The recording's `source` metadata; default: the sources, space-separated.
    pub session_label: Option<String>,
    /// Notices as they happen (they are also in the summary).
    pub on_notice: Option<NoticeFn>,
    /// Keep each simulated source's ground truth (positions per sample) for the summary.
    pub sim_truth: bool,
    /// Progress of simulated sources.
    pub sim_progress: Option<SimProgressFn>,
    /// The live tap; subscribe to it before or after the start.
    pub tap: Tap,
    /// Wait for sources that cannot be opened at the start (a receiver not plugged in yet, a
    /// server not up yet) and retry them with backoff, instead of failing the start. Errors
    /// that no retry can cure (a directory, not a serial port, an address that cannot be
    /// bound, a file that is not a recording) fail the start either way.
    pub wait_for_sources: bool,
}

impl DaemonConfig {
    /// `sources` with the defaults of `basestation run`: no recording, no calibration, no
    /// tracking, every 10th pose kept, nothing collected.
    pub fn new(sources: Vec<SourceSpec>) -> Self {
        Self {
            sources,
            record: None,
            recorder: RecorderOptions::default(),
            collect_samples: false,
            duration_s: None,
            realtime: false,
            calibration: None,
            track: None,
            pose_every: 10,
            software: concat!("microimu-basestation ", env!("CARGO_PKG_VERSION")).to_string(),
            session_label: None,
            on_notice: None,
            sim_truth: false,
            sim_progress: None,
            tap: Tap::default(),
            wait_for_sources: false,
        }
    }

    /// Records to `path`.
    pub fn recording(mut self, path: impl Into<PathBuf>) -> Self {
        self.record = Some(path.into());
        self
    }

    /// Applies `calibration` live.
    pub fn calibrated(mut self, calibration: Calibration) -> Self {
        self.calibration = Some(calibration);
        self
    }

    /// Tracks every device with `track`.
    pub fn tracking(mut self, track: TrackConfig) -> Self {
        self.track = Some(track);
        self
    }

    /// Keeps every device's samples and poses for the summary.
    pub fn collecting(mut self) -> Self {
        self.collect_samples = true;
        self
    }

    /// Publishes on `tap` (one made before, to subscribe before the start).
    pub fn with_tap(mut self, tap: Tap) -> Self {
        self.tap = tap;
        self
    }

    /// Whether any source cannot be paused: a device on the air keeps sending, so a recording
    /// that falls behind drops and counts instead of stalling decoding and tracking.
    pub(crate) fn has_live_source(&self) -> bool {
        self.sources.iter().any(|s| match s {
            SourceSpec::File(_) => false,
            SourceSpec::Sim { .. } => self.realtime,
            _ => true,
        })
    }

    /// The label of the recording's session.
    pub(crate) fn label(&self) -> String {
        self.session_label.clone().unwrap_or_else(|| {
            self.sources
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(" ")
        })
    }
}
