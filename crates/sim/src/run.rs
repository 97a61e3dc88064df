//! The end-to-end loop: device → channel → receiver, sample by sample, no allocation per sample.

use std::io::{self, Write};

use firmware_proto::radio::MAX_RADIO_FRAME_LEN;

use crate::channel::{Channel, ChannelStats, Fate};
use crate::device::{AIR_OVERHEAD_BYTES, BYTE_TIME_S, Device, DeviceError, TX_TURNAROUND_S};
use crate::receiver::{Receiver, ReceiverCounts};
use crate::sensors::Stimulus;

/// Time from the sample tick to the start of the first transmission (I2C reads at 400 kHz,
/// ≈ 0.47 ms for the 12 data bytes and their addressing, plus packet assembly), s.
pub const SAMPLE_TO_TX_S: f64 = 0.5e-3;

/// Totals of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunStats {
    /// Samples the firmware took.
    pub samples: u64,
    /// Packets the firmware sent.
    pub packets: u64,
    /// What the channel injected.
    pub channel: ChannelStats,
    /// What the receiver counted.
    pub receiver: ReceiverCounts,
}

/// Error of a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The device failed.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// Writing the USB stream failed.
    #[error("writing the USB stream failed: {0}")]
    Io(#[from] io::Error),
}

/// Run until true time `duration_s`: `stimulus(k, t)` gives the true input of sample `k` at true
/// time `t` (s). Frames of one step go out back to back, each after the IDLE→TX turnaround.
pub fn run<W: Write, F: FnMut(u64, f64) -> Stimulus>(
    device: &mut Device,
    channel: &mut Channel,
    receiver: &mut Receiver<W>,
    duration_s: f64,
    stimulus: F,
) -> Result<RunStats, RunError> {
    run_with_tap(device, channel, receiver, duration_s, stimulus, |_, _| {})
}

/// [`run`] with a tap that sees every over-air frame as sent (before the channel) and its fate.
pub fn run_with_tap<W: Write, F: FnMut(u64, f64) -> Stimulus, T: FnMut(&[u8], Fate)>(
    device: &mut Device,
    channel: &mut Channel,
    receiver: &mut Receiver<W>,
    duration_s: f64,
    mut stimulus: F,
    mut tap: T,
) -> Result<RunStats, RunError> {
    let mut packets = 0u64;
    loop {
        let t = device.next_sample_time();
        if t >= duration_s {
            break;
        }
        let k = device.samples();
        let stim = stimulus(k, t);
        let tx = device.step(&stim)?;
        let mut t_air = t + SAMPLE_TO_TX_S;
        for i in 0..tx.len() {
            let frame = tx.frame_mut(i);
            t_air += TX_TURNAROUND_S + (AIR_OVERHEAD_BYTES + frame.len()) as f64 * BYTE_TIME_S;
            packets += 1;
            let mut sent = [0u8; MAX_RADIO_FRAME_LEN];
            let n = frame.len();
            sent[..n].copy_from_slice(frame);
            let fate = channel.transmit(frame);
            tap(&sent[..n], fate);
            if let Fate::Delivered { .. } = fate {
                receiver.receive(t_air, frame)?;
            }
        }
    }
    receiver.advance_to(duration_s)?;
    receiver.get_mut().flush()?;
    Ok(RunStats {
        samples: device.samples(),
        packets,
        channel: *channel.stats(),
        receiver: *receiver.counts(),
    })
}
