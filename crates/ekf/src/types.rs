//! Sample and state types shared by the filters.

use nalgebra::{UnitQuaternion, Vector3};

/// One inertial sample in SI units, in the sensor (body) frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Time stamp (s). Must strictly increase along a recording.
    pub t: f64,
    /// Specific force (m/s²); at rest it points up (away from the Earth).
    pub acc: Vector3<f64>,
    /// Angular rate (rad/s).
    pub gyro: Vector3<f64>,
    /// Magnetic field (µT; only its direction and norm relative to the reference matter), if
    /// the recording has a magnetometer sample at this time.
    pub mag: Option<Vector3<f64>>,
}

impl ImuSample {
    /// A sample without magnetometer data.
    pub fn new(t: f64, acc: Vector3<f64>, gyro: Vector3<f64>) -> Self {
        Self {
            t,
            acc,
            gyro,
            mag: None,
        }
    }
}

/// Navigation state at one sample, in the right-handed z-up navigation frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavState {
    /// Time (s).
    pub t: f64,
    /// Position (m) relative to the start.
    pub pos: Vector3<f64>,
    /// Velocity (m/s).
    pub vel: Vector3<f64>,
    /// Attitude: rotates body-frame vectors into the navigation frame.
    pub q_nb: UnitQuaternion<f64>,
    /// Whether the stance detector flagged this sample as zero velocity.
    pub stance: bool,
}
