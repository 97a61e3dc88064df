//! The receive path of the base station: the receiver's USB byte stream in, timed samples in SI
//! units out, with every loss counted.
//!
//! Owns: stream decoding (via `firmware-proto`), per-device state told apart by radio address,
//! sample-counter and receiver-clock unwrapping, the device time line and its drift against the
//! receiver clock, gap detection (gaps are reported, never filled), conversion from register
//! counts to SI with the datasheet scales, and assembling samples into a
//! [`recording::Recording`].
//! Must not know: where the bytes come from (serial, TCP, file, simulator), calibration,
//! tracking, MCAP.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

mod builder;
mod device;
mod drift;
mod event;
mod unwrap;

pub use builder::RecordingBuilder;
pub use device::DeviceStats;
pub use drift::DriftEstimator;
pub use event::{AuxSample, Event, ImuSample};
pub use unwrap::{CounterUnwrapper, Wrap32};

use firmware_proto::{DecodeError, DecoderStats, ReceiverStatus, StreamDecoder, UsbFrame};

use device::DeviceState;

/// Settings of the receive path.
#[derive(Debug, Clone)]
pub struct PipelineConfig {
    /// Sample period assumed until a device's INFO packet states it, s (1/640).
    pub default_sample_period_s: f64,
    /// Accelerometer XYZ_DATA_CFG assumed until INFO arrives (0x01 = ±4 g, the firmware's).
    pub default_accel_cfg: u8,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            default_sample_period_s: 1.0 / 640.0,
            default_accel_cfg: 0x01,
        }
    }
}

/// Counters of the whole receive path.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PipelineStats {
    /// What the stream decoder saw and dropped.
    pub decoder: DecoderStats,
    /// The receiver's latest status frame (its own counts of CRC-rejected radio packets).
    pub receiver: Option<ReceiverStatus>,
    /// Status frames received.
    pub status_frames: u64,
    /// Frames forwarded although the radio's CRC_OK bit was clear (a faulty receiver); dropped.
    pub crc_not_ok_frames: u64,
}

/// USB bytes in, [`Event`]s out. One pipeline per receiver stream; devices are told apart by
/// their radio address and each keeps its own state.
pub struct Pipeline {
    cfg: PipelineConfig,
    decoder: StreamDecoder,
    devices: Vec<Option<Box<DeviceState>>>,
    rx_clock: Wrap32,
    stats: PipelineStats,
}

impl Pipeline {
    /// A pipeline with no devices seen yet.
    pub fn new(cfg: PipelineConfig) -> Self {
        Self {
            cfg,
            decoder: StreamDecoder::new(),
            devices: (0..256).map(|_| None).collect(),
            rx_clock: Wrap32::default(),
            stats: PipelineStats::default(),
        }
    }

    /// Feeds bytes as they arrive (any chunking); `host_time_s` is the host's receive time of
    /// this chunk. Calls `on_event` for every sample, gap, status and decode error.
    pub fn push(&mut self, bytes: &[u8], host_time_s: f64, on_event: &mut impl FnMut(Event)) {
        let mut input = bytes;
        while let Some(result) = self.decoder.feed(&mut input) {
            match result {
                Ok(UsbFrame::Radio(rx)) => {
                    if !rx.crc_ok() {
                        self.stats.crc_not_ok_frames += 1;
                        continue;
                    }
                    let rx_time_s = self.rx_clock.unwrap(rx.timestamp_us) as f64 * 1e-6;
                    let address = rx.frame.address();
                    let packet = rx.frame.to_packet();
                    let (rssi_dbm, lqi) = (rx.rssi_dbm(), rx.lqi());
                    let cfg = &self.cfg;
                    let dev = self.devices[usize::from(address)]
                        .get_or_insert_with(|| Box::new(DeviceState::new(address, cfg)));
                    dev.on_packet(&packet, rx_time_s, host_time_s, rssi_dbm, lqi, on_event);
                }
                Ok(UsbFrame::Status(status)) => {
                    self.rx_clock.unwrap(status.timestamp_us);
                    self.stats.status_frames += 1;
                    self.stats.receiver = Some(status);
                    on_event(Event::ReceiverStatus(status));
                }
                Err(e) => on_event(Event::DecodeError(e)),
            }
        }
        self.stats.decoder = *self.decoder.stats();
    }

    /// Counters of the receive path.
    pub fn stats(&self) -> &PipelineStats {
        &self.stats
    }

    /// Per-device counters, in address order.
    pub fn devices(&self) -> impl Iterator<Item = &DeviceStats> {
        self.devices.iter().flatten().map(|d| &d.stats)
    }

    /// Counters of the device with radio `address`, if it has been heard.
    pub fn device(&self, address: u8) -> Option<&DeviceStats> {
        self.devices[usize::from(address)]
            .as_ref()
            .map(|d| &d.stats)
    }

    /// Drops a partial frame, e.g. after the serial port was reopened.
    pub fn reset_stream(&mut self) {
        self.decoder.reset();
    }
}

/// Decodes a whole byte stream (e.g. a `.bin` capture) into a recording for device `address`
/// (or the first device heard when `None`), returning the pipeline for its counters.
pub fn decode_to_recording(bytes: &[u8], address: Option<u8>) -> (recording::Recording, Pipeline) {
    let mut pipeline = Pipeline::new(PipelineConfig::default());
    let mut builder = RecordingBuilder::new(address);
    for chunk in bytes.chunks(4096) {
        pipeline.push(chunk, 0.0, &mut |ev| builder.push(&ev));
    }
    (builder.finish(&pipeline), pipeline)
}

/// Error type re-exported for callers that match on decode errors in events.
pub type StreamError = DecodeError;
