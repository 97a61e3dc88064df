//! What the receive path reports.

use firmware_proto::{DecodeError, InfoPayload, ReceiverStatus};

/// One accelerometer + gyroscope sample, in SI units, with its place on the time line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Radio address of the device.
    pub device: u8,
    /// Unwrapped sample index (the device's 16-bit counter extended to 64 bits).
    pub index: u64,
    /// Device time, s: (index − first index) × sample period, on the device's own clock.
    pub t_s: f64,
    /// Receive time of the packet on the receiver's clock, s (unwrapped).
    pub rx_time_s: f64,
    /// Host time at which the bytes of the packet were handed to the pipeline, s.
    pub host_time_s: f64,
    /// Specific force, m/s², sensor frame, nominal datasheet scale (uncalibrated).
    pub accel_mps2: [f64; 3],
    /// Angular rate, rad/s, sensor frame, nominal datasheet scale (uncalibrated).
    pub gyro_radps: [f64; 3],
    /// Accelerometer counts as sent (14-bit, sign-extended).
    pub accel_lsb: [i16; 3],
    /// Gyroscope counts as sent.
    pub gyro_lsb: [i16; 3],
    /// A count sits at the end of its range: the physical value may be larger.
    pub saturated: bool,
}

/// One auxiliary reading (10 Hz): magnetometer and temperatures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AuxSample {
    /// Radio address of the device.
    pub device: u8,
    /// Sample index at which the magnetometer was read.
    pub index: u64,
    /// Device time of that index, s.
    pub t_s: f64,
    /// Magnetic field, µT, sensor frame, nominal scale; `None` when the reading was invalid.
    pub mag_ut: Option<[f64; 3]>,
    /// CC430 temperature diode, °C; `None` until the device's INFO packet supplied its
    /// calibration constants, or when the reading was invalid.
    pub temp_mcu_c: Option<f64>,
    /// ITG3200 die temperature, °C; `None` when invalid.
    pub temp_gyro_c: Option<f64>,
}

/// An event of the receive path.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Event {
    /// An IMU sample.
    Imu(ImuSample),
    /// A magnetometer/temperature reading.
    Aux(AuxSample),
    /// A device's configuration packet (1 Hz).
    Info {
        /// Radio address.
        device: u8,
        /// Its content.
        info: InfoPayload,
    },
    /// Samples that never arrived (lost packets); the time line keeps the hole.
    Gap {
        /// Radio address.
        device: u8,
        /// Index of the first missing sample.
        first_missing: u64,
        /// Number of missing samples.
        missing: u64,
    },
    /// Packets missing from a device's sequence numbers (any packet type).
    PacketsLost {
        /// Radio address.
        device: u8,
        /// Number of packets.
        count: u64,
    },
    /// A packet whose samples were already delivered (dropped).
    Duplicate {
        /// Radio address.
        device: u8,
    },
    /// The receiver's once-per-second status.
    ReceiverStatus(ReceiverStatus),
    /// Bytes the stream decoder rejected (already counted in its stats).
    DecodeError(DecodeError),
}
