//! What a finished run reports: data, no text (the faces format it).

use std::collections::BTreeMap;
use std::path::PathBuf;

use ekf::NavState;
use firmware_proto::{DecoderStats, ReceiverStatus};
use pipeline::DeviceStats;
use recording::Recording;

use crate::engine::{SlowInputs, StreamState};
use crate::feed::StreamId;
use crate::live::{DeviceLive, Latency};
use crate::simsource::SimResult;
use crate::station::{LinkStats, Station};
use crate::tap::TapStats;
use crate::writer::QUEUE_ROOM_OPS;

/// One byte stream (a serial port, a connection, a UDP sender, a file, a simulated receiver).
#[derive(Debug, Clone, PartialEq)]
pub struct StreamSummary {
    /// The daemon's id of the stream (order of opening).
    pub stream: StreamId,
    /// Its receiver number in the recording and output files (order of first frame).
    pub receiver: u32,
    /// Where its bytes came from (`serial:/dev/ttyACM0`, `tcp 127.0.0.1:50312`, …).
    pub label: String,
    /// What the stream decoder saw and dropped.
    pub decoder: DecoderStats,
    /// The receiver's last status frame (its own packet counters).
    pub receiver_status: Option<ReceiverStatus>,
    /// Every device heard on it, in address order.
    pub devices: Vec<DeviceStats>,
    /// Why it failed, if it did (a normal end of stream is `None`).
    pub failure: Option<String>,
}

/// The live calibration's counters of one device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CalibrationCounters {
    /// Samples corrected before the device's first temperature (no drift removed).
    pub samples_without_temperature: u64,
    /// Temperatures outside the calibrated range (drift clamped to its end value).
    pub clamped_temperatures: u64,
}

/// What one device's live tracker did.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingSummary {
    /// Poses produced.
    pub poses: u64,
    /// Delay of a pose behind its sample from the stance detector's look-ahead, s.
    pub pose_delay_s: f64,
    /// Horizontal path length over the kept poses, m.
    pub path_xy_m: f64,
    /// The last kept pose (its position is where the device ended, m).
    pub last_pose: Option<NavState>,
    /// Samples the tracker refused (non-finite, time going back).
    pub rejected: u64,
    /// Why it refused the last one.
    pub last_rejection: Option<String>,
    /// Sample rate the tracker ran at, Hz.
    pub rate_hz: f64,
    /// The kept poses (every `pose_every`-th, up to 4 h), when samples were collected.
    pub trajectory: Vec<NavState>,
}

/// Live processing of one device.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveSummary {
    /// Its stream.
    pub stream: StreamId,
    /// Its receiver number.
    pub receiver: u32,
    /// Its radio address.
    pub address: u8,
    /// When calibrated: the corrector's counters.
    pub calibration: Option<CalibrationCounters>,
    /// When tracked: what the tracker did.
    pub tracking: Option<TrackingSummary>,
}

/// Quantiles of the frame-arrival → pose latency.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LatencySummary {
    /// Poses timed.
    pub count: u64,
    /// Median, s.
    pub p50_s: Option<f64>,
    /// 99th percentile, s.
    pub p99_s: Option<f64>,
    /// Largest, s.
    pub max_s: Option<f64>,
}

impl LatencySummary {
    fn of(l: &Latency) -> Self {
        Self {
            count: l.count(),
            p50_s: l.quantile_s(0.5),
            p99_s: l.quantile_s(0.99),
            max_s: l.max_s(),
        }
    }
}

/// How the recording went.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages written (0 when it stopped early).
    pub messages: u64,
    /// Why it stopped early, if it did.
    pub failure: Option<String>,
    /// Chunks written without message indexes (the summary's chunk index reached its limit).
    pub unindexed_chunks: u64,
    /// The recording thread's largest backlog, messages.
    pub peak_backlog: u64,
    /// Room of the queue to the recording thread, messages (approximate).
    pub queue_room: u64,
    /// Messages not recorded because the recording thread fell behind a live source.
    pub dropped: u64,
}

/// One device's collected samples.
#[derive(Debug, Clone)]
pub struct CollectedDevice {
    /// Its stream.
    pub stream: StreamId,
    /// Its receiver number.
    pub receiver: u32,
    /// Its radio address.
    pub address: u8,
    /// Its decoded samples (columns of docs/FORMATS.md, nominal SI).
    pub recording: Recording,
    /// Samples collected.
    pub samples: u64,
    /// Whether the cap (4 h) was reached and later samples were not collected.
    pub truncated: bool,
}

/// Everything a finished run reports.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Streams in order of opening.
    pub streams: Vec<StreamSummary>,
    /// Live processing per device, in (stream, address) order (empty without calibration and
    /// tracking).
    pub live: Vec<LiveSummary>,
    /// Frame arrival → pose latency over the run (live and simulated sources, with tracking).
    pub latency: LatencySummary,
    /// The same for frames that arrived [`steady_after_s`](Self::steady_after_s) or more after
    /// the first pose's.
    pub latency_steady: LatencySummary,
    /// Start of the steady state, s after the first pose's frame (and after the first bytes
    /// for [`slow_inputs`](Self::slow_inputs)).
    pub steady_after_s: f64,
    /// Inputs the processing thread took over [`SLOW_INPUT_S`](crate::SLOW_INPUT_S) to handle
    /// in the steady state.
    pub slow_inputs: SlowInputs,
    /// The recording, if one was asked for.
    pub recording: Option<RecordingSummary>,
    /// Bytes live sources dropped at the input queue because processing fell behind.
    pub dropped_bytes: u64,
    /// Source notices of the run, in order (also told to `on_notice` as they came).
    pub notices: Vec<String>,
    /// Notes of the live processing (a tracker restarted, the recording stopped early).
    pub live_notes: Vec<String>,
    /// The run's link counters (as last written to `/link/stats`).
    pub link: LinkStats,
    /// Each device's samples, when collecting, in (stream, address) order.
    pub collected: Vec<CollectedDevice>,
    /// What each simulated source did, in the order of the sources.
    pub sims: Vec<SimResult>,
    /// What the tap published.
    pub tap: TapStats,
    /// The `pose_every` of the run.
    pub pose_every: u32,
}

impl Summary {
    /// Collects the summary of a finished engine's streams and station.
    pub(crate) fn build(
        streams: BTreeMap<StreamId, StreamState>,
        mut station: Station,
        notices: Vec<String>,
        dropped_bytes: u64,
        slow_inputs: SlowInputs,
        sims: Vec<SimResult>,
        pose_every: u32,
    ) -> Self {
        let collected = std::mem::take(&mut station.collected)
            .into_iter()
            .filter_map(|((stream, address), c)| {
                let p = &streams.get(&stream)?.pipeline;
                Some(CollectedDevice {
                    stream,
                    receiver: station.receiver_of(stream),
                    address,
                    samples: c.samples,
                    truncated: c.truncated,
                    recording: c.builder.finish(p),
                })
            })
            .collect();
        let keys: Vec<_> = station.live.keys().collect();
        let live = keys
            .into_iter()
            .filter_map(|(stream, address)| {
                let receiver = station.receiver_of(stream);
                let d = station.live.get_mut(&(stream, address))?;
                Some(live_summary(stream, receiver, address, d))
            })
            .collect();
        let recording = station.record_path.clone().map(|path| RecordingSummary {
            path,
            messages: station.recorded_messages,
            failure: station.recording_failed().map(str::to_string),
            unindexed_chunks: station.unindexed_chunks,
            peak_backlog: station.recording_peak_backlog(),
            queue_room: QUEUE_ROOM_OPS,
            dropped: station.recording_dropped(),
        });
        let streams = streams
            .into_iter()
            .map(|(stream, st)| StreamSummary {
                stream,
                receiver: station.receiver_of(stream),
                decoder: st.pipeline.stats().decoder,
                receiver_status: st.pipeline.stats().receiver,
                devices: st.pipeline.devices().cloned().collect(),
                failure: st.closed.flatten(),
                label: st.label,
            })
            .collect();
        Self {
            streams,
            live,
            latency: LatencySummary::of(&station.latency),
            latency_steady: LatencySummary::of(&station.latency_steady),
            steady_after_s: crate::station::STEADY_AFTER_S,
            slow_inputs,
            recording,
            dropped_bytes,
            notices,
            live_notes: std::mem::take(&mut station.notices),
            link: station.link.clone(),
            collected,
            sims,
            tap: station.tap_stats(),
            pose_every,
        }
    }

    /// The stream with id `stream`.
    pub fn stream(&self, stream: StreamId) -> Option<&StreamSummary> {
        self.streams.iter().find(|s| s.stream == stream)
    }

    /// Samples delivered over all devices.
    pub fn samples(&self) -> u64 {
        self.streams
            .iter()
            .flat_map(|s| &s.devices)
            .map(|d| d.samples)
            .sum()
    }
}

/// One device's live summary; its trajectory moves into it.
fn live_summary(stream: StreamId, receiver: u32, address: u8, d: &mut DeviceLive) -> LiveSummary {
    LiveSummary {
        stream,
        receiver,
        address,
        calibration: d.corrector.as_ref().map(|c| CalibrationCounters {
            samples_without_temperature: c.samples_without_temperature,
            clamped_temperatures: c.clamped_temperatures,
        }),
        tracking: d.tracker.as_ref().map(|t| TrackingSummary {
            poses: d.poses,
            pose_delay_s: t.latency_s(),
            path_xy_m: d.path_xy_m,
            last_pose: d.last_pose,
            rejected: d.tracker_rejected,
            last_rejection: d.last_rejection.clone(),
            rate_hz: d.rate_hz,
            trajectory: std::mem::take(&mut d.trajectory),
        }),
    }
}
