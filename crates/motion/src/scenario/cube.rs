//! `cube`: the twelve static positions of paper Fig. 13 for accelerometer calibration, joined by
//! handling motion.
//!
//! Poses 1–6 put each face up: `+z, −z, +x, −x, +y, −y` (the body axis pointing up). Poses 7–12
//! rest the cube on an edge in a 45° V-block, so that the up direction is a face diagonal, e.g.
//! `(x + y)/√2`.
//!
//! # Which edge poses make the 9-parameter model observable
//!
//! The calibration fits `‖T·K·(a − b)‖ = g` per pose (imu_tk style: upper-triangular
//! misalignment `T` with 3 terms, scales `K`, biases `b`). Linearised at the nominal sensor, the
//! residual of a pose whose up direction is `u` (unit, body frame) has the Jacobian row
//! `[−uₓ, −u_y, −u_z, g·uₓ², g·u_y², g·u_z², g·uₓu_y, g·uₓu_z, g·u_yu_z]`. The misalignment terms
//! are therefore seen only through the products `uₓu_y`, `uₓu_z`, `u_yu_z`:
//!
//! * the six faces alone give zero in all three product columns: no misalignment is observable;
//! * the paper's 45° positions, if they are tilts about x and y only (up directions in the y–z and
//!   x–z planes), never excite `uₓu_y`: the x–y coupling stays unobservable (rank 8);
//! * [`EdgeSet::Observable`] (the default) takes two face diagonals in each coordinate plane, with
//!   opposite signs of the product (e.g. `(x+y)/√2` and `(x−y)/√2`, reached by a 45° turn about z
//!   and then a tilt), so all nine columns are independent. The test `cube_jacobian_rank` asserts
//!   rank 9 and bounds the condition number.
//!
//! A pure rotation misalignment (the paper's eqs. 3–5) is in any case invisible to a norm-based
//! fit to first order, because rotations preserve the norm; only the symmetric (upper-triangular)
//! part can be estimated from static poses.

use nalgebra::{Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2, PI};

use super::default_gravity;
use super::scene::{Piece, Scene, TempProfile, Timeline};
use crate::error::{MotionError, check_positive, check_range};

/// Which six edge (45°) poses the cube experiment uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EdgeSet {
    /// Two face diagonals in each coordinate plane: every term of the 9-parameter model observable.
    #[default]
    Observable,
    /// Tilts about x and y only (three per plane): the x–y misalignment is unobservable. For
    /// demonstrating the failure, not for calibration.
    PaperXy,
}

/// Configuration of the `cube` scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CubeConfig {
    /// Static dwell per pose (s).
    pub dwell_s: f64,
    /// Handling motion between poses (s).
    pub move_s: f64,
    /// Peak lift of the cube while it is turned over (m).
    pub lift_m: f64,
    /// Uniform random yaw of each placement, ± this (°); does not change the gravity direction.
    pub yaw_jitter_deg: f64,
    /// Choice of the six edge poses.
    pub edges: EdgeSet,
    /// Ambient temperature (°C).
    pub temp_c: f64,
    /// Gravity magnitude (m/s²).
    pub gravity_m_s2: f64,
}

impl Default for CubeConfig {
    fn default() -> Self {
        Self {
            dwell_s: 10.0,
            move_s: 3.0,
            lift_m: 0.05,
            yaw_jitter_deg: 5.0,
            edges: EdgeSet::Observable,
            temp_c: 25.0,
            gravity_m_s2: default_gravity(),
        }
    }
}

/// The body-frame up direction (unit) of poses 1–12 (index 0 is pose 1). At rest in pose `i` the
/// specific force is `g·u[i]`.
pub fn cube_pose_up_vectors(edges: EdgeSet) -> [Vector3<f64>; 12] {
    let d = FRAC_1_SQRT_2;
    let faces = [
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, -1.0, 0.0),
    ];
    let edge_dirs = match edges {
        EdgeSet::Observable => [
            Vector3::new(d, d, 0.0),
            Vector3::new(d, -d, 0.0),
            Vector3::new(d, 0.0, d),
            Vector3::new(-d, 0.0, d),
            Vector3::new(0.0, d, d),
            Vector3::new(0.0, -d, d),
        ],
        EdgeSet::PaperXy => [
            Vector3::new(0.0, d, d),
            Vector3::new(0.0, -d, d),
            Vector3::new(0.0, d, -d),
            Vector3::new(d, 0.0, d),
            Vector3::new(-d, 0.0, d),
            Vector3::new(d, 0.0, -d),
        ],
    };
    let mut out = [Vector3::zeros(); 12];
    out[..6].copy_from_slice(&faces);
    out[6..].copy_from_slice(&edge_dirs);
    out
}

/// An attitude that turns body direction `u` (unit) to the navigation z axis.
fn up_to_z(u: &Vector3<f64>) -> UnitQuaternion<f64> {
    if u.z < -0.999 {
        // Upside down: the minimal rotation is ambiguous; turn over about x.
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI)
    } else if u.x.abs() > 0.999 {
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -FRAC_PI_2 * u.x.signum())
    } else {
        UnitQuaternion::rotation_between(u, &Vector3::z()).unwrap_or_else(UnitQuaternion::identity)
    }
}

impl CubeConfig {
    /// Validates the configuration and builds the motion; `seed` draws the placement yaws.
    pub fn build(&self, seed: u64) -> Result<Scene, MotionError> {
        let dwell = check_positive("dwell_s", self.dwell_s, 1e6)?;
        let move_s = check_positive("move_s", self.move_s, 1e6)?;
        let lift = check_range("lift_m", self.lift_m, 0.0, 10.0)?;
        let jitter = check_range("yaw_jitter_deg", self.yaw_jitter_deg, 0.0, 180.0)?.to_radians();
        let temp = check_range("temp_c", self.temp_c, -100.0, 200.0)?;
        let gravity = check_range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut tl = Timeline::default();
        for (i, u) in cube_pose_up_vectors(self.edges).iter().enumerate() {
            let yaw = if jitter > 0.0 {
                rng.random_range(-jitter..=jitter)
            } else {
                0.0
            };
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * up_to_z(u);
            if i > 0 {
                let q0 = tl.last_attitude();
                let (axis, angle) = (q0.inverse() * q)
                    .axis_angle()
                    .unwrap_or((Unit::new_unchecked(Vector3::x()), 0.0));
                tl.push(Piece::Move {
                    q0,
                    axis,
                    angle,
                    pos0: Vector3::zeros(),
                    pos1: Vector3::zeros(),
                    lift,
                    duration: move_s,
                });
            }
            tl.push(Piece::Hold {
                q,
                pos: Vector3::zeros(),
                pose: Some(i as u32 + 1),
                duration: dwell,
            });
        }
        Ok(Scene::new("cube", tl, TempProfile::Constant(temp), gravity))
    }
}
