//! The base-station daemon as a library: sources → bounded queue → per-stream pipelines →
//! recording, live calibration and tracking, and a live tap for any number of subscribers.
//!
//! Reader threads (one per source, one per accepted connection) only read and hand bytes over;
//! one processing thread decodes, calibrates, tracks and collects; one recording thread encodes
//! and writes the MCAP file. Live sources never block on a full queue (they drop and count),
//! replayed and simulated sources wait (no loss).
//!
//! Owns: the sources and their `--source KIND:ADDRESS` syntax ([`SourceSpec`]), the readers
//! (serial with reconnection, TCP connect/listen, UDP, file replay, the simulated device), the
//! input queue, the processing loop (engine), the station sink (counters, collection, live
//! processing, hand-over to the recorder), the live calibration ([`Corrector`]) and tracking,
//! the recording thread, the live [`Tap`], and the run's typed [`DaemonConfig`] and [`Summary`].
//! A face builds a config, calls [`run`] (or [`Daemon::start`] and subscribes to its tap), and
//! presents the summary.
//!
//! Must not know: the CLI (arguments, exit codes), printing (notices go to
//! [`DaemonConfig::on_notice`], progress to [`DaemonConfig::sim_progress`]; the library writes
//! nothing to stdout or stderr and installs no signal handler), plots, the offline tools.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

mod config;
pub mod correct;
mod engine;
mod feed;
mod handle;
mod live;
mod net;
mod replay;
mod serial;
pub mod simsource;
pub mod source;
mod station;
mod summary;
pub mod tap;
mod writer;

pub use config::{
    Calibration, DaemonConfig, INPUT_QUEUE_LEN, Notice, NoticeFn, NoticeKind, SimProgress,
    SimProgressFn,
};
pub use correct::Corrector;
pub use engine::{SLOW_INPUT_S, SlowInputs};
pub use feed::StreamId;
pub use handle::{Daemon, run};
pub use live::MAX_KEPT_POSES;
pub use serial::permission_hint;
pub use simsource::{SimResult, TruthPoint};
pub use source::SourceSpec;
pub use station::{LinkStats, MAX_COLLECTED_SAMPLES, STEADY_AFTER_S};
pub use summary::{
    CalibrationCounters, CollectedDevice, LatencySummary, LiveSummary, RecordingSummary,
    StreamSummary, Summary, TrackingSummary,
};
pub use tap::{
    DeviceState, RecvError, Subscription, Tap, TapOptions, TapPose, TapSample, TapStats, TapUpdate,
};
pub use writer::QUEUE_ROOM_OPS;
