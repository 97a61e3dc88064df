//! The scenarios: one module per experiment, each a configuration struct (serde, with defaults)
//! whose `build(seed)` validates it and returns a [`Motion`](crate::Motion).

pub mod climate;
pub mod cube;
pub mod mag_rotation;
pub mod scene;
pub mod static_pose;
pub mod turntable;
pub mod walk;

use nalgebra::UnitQuaternion;

/// Attitude from Euler angles in degrees, `R = Rz(yaw)·Ry(pitch)·Rx(roll)`.
pub(crate) fn attitude_deg(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(
        roll_deg.to_radians(),
        pitch_deg.to_radians(),
        yaw_deg.to_radians(),
    )
}

/// Maximum number of timeline segments a configuration may ask for (bounds allocation).
pub(crate) const MAX_SEGMENTS: u64 = 2_000_000;

/// Default for the `gravity_m_s2` key of every scenario.
pub(crate) fn default_gravity() -> f64 {
    crate::STANDARD_GRAVITY
}
