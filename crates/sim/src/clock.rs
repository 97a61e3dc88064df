//! The device's 32768 Hz ACLK crystal with a frequency error, and the receiver's µs clock.
//!
//! The firmware counts crystal ticks; sample k fires at tick `floor(k·32768/rate)` (see
//! `firmware::schedule`). With a crystal error of `ppm`, a tick lasts `1/(32768·(1 + ppm·1e-6))`
//! true seconds, so the sample rate the base station sees is `rate·(1 + ppm·1e-6)` and must be
//! reconstructed from the sample counters and receive timestamps rather than assumed.

use serde::{Deserialize, Serialize};

/// Crystal model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrystalClock {
    /// Nominal frequency, Hz.
    pub nominal_hz: f64,
    /// Frequency error, parts per million (positive = fast).
    pub ppm: f64,
    /// True time of tick 0, s.
    pub t0_s: f64,
}

impl CrystalClock {
    /// The ACLK crystal with `ppm` error starting at `t0_s`.
    pub fn aclk(ppm: f64, t0_s: f64) -> Self {
        Self {
            nominal_hz: f64::from(firmware::schedule::ACLK_HZ),
            ppm,
            t0_s,
        }
    }

    /// Actual frequency, Hz.
    pub fn actual_hz(&self) -> f64 {
        self.nominal_hz * (1.0 + self.ppm * 1e-6)
    }

    /// True time of an (unwrapped) tick, s.
    pub fn time_of_tick(&self, tick: u64) -> f64 {
        self.t0_s + tick as f64 / self.actual_hz()
    }
}

/// The receiver's microsecond timestamp clock (its own crystal error and start offset).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReceiverClock {
    /// Frequency error, ppm.
    pub ppm: f64,
    /// Receiver time at true time 0, µs.
    pub offset_us: f64,
}

impl ReceiverClock {
    /// Receiver timestamp (wrapping u32 µs) at true time `t`, s.
    pub fn timestamp_us(&self, t: f64) -> u32 {
        let us = (self.offset_us + t * 1e6 * (1.0 + self.ppm * 1e-6)).floor();
        (us.rem_euclid(4_294_967_296.0)) as u32
    }
}
