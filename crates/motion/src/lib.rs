//! Kinematic ground truth for the simulated experiments of the micro-IMU paper.
//!
//! Owns: the true motion of the sensor in each experiment (pose, velocity, angular rate, specific
//! force, ambient temperature and labels) as smooth, analytically differentiated functions of time:
//! [`static`](StaticConfig), [`cube`](CubeConfig), [`turntable`](TurntableConfig),
//! [`mag-rotation`](MagRotationConfig), [`climate-chamber`](ClimateConfig) and the foot-mounted
//! [`walk`](WalkConfig). Every scenario is a [`Motion`]; [`sample_grid`] samples one at a fixed
//! rate.
//!
//! Must not know: sensors and their errors, the magnetic field, radio, files, CLI. The sensor
//! simulators sample [`TruthSample`]s and turn them into readings; this crate only says what truly
//! happened.
//!
//! Frames and conventions: the navigation frame is right-handed with z up (ENU-like), origin at the
//! start position. Body frame of the sensor: x forward, y left, z up when the sensor lies flat.
//! `q_nb` rotates body vectors into the navigation frame. Specific force is `f_b = R_nbᵀ (a + g e_z)`
//! (at rest it points up, `+g` along the body's up direction). Euler angles in configurations are
//! `R = Rz(yaw)·Ry(pitch)·Rx(roll)` (nalgebra's `from_euler_angles(roll, pitch, yaw)`).
//!
//! `sample(t)` does not allocate; scenarios pre-compute their segments once at construction.
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

mod config;
mod error;
mod kin;
pub mod profile;
pub mod scenario;
mod truth;

pub use config::ScenarioConfig;
pub use error::MotionError;
pub use scenario::climate::ClimateConfig;
pub use scenario::cube::{CubeConfig, EdgeSet, cube_pose_up_vectors};
pub use scenario::mag_rotation::MagRotationConfig;
pub use scenario::scene::Scene;
pub use scenario::static_pose::StaticConfig;
pub use scenario::turntable::TurntableConfig;
pub use scenario::walk::{Footprint, Walk, WalkConfig};
pub use truth::{Label, Motion, STANDARD_GRAVITY, TruthSample, sample_grid};
