//! `mag-rotation`: slow full turns about many body axes, so that a fixed field (the simulator's
//! job; it needs only `q_nb`) sweeps the sphere of body directions (magnetometer calibration, paper
//! Table II "rotation about all axes").
//!
//! Each turn is one (or `turns`) full revolution(s) about a body axis from the start attitude,
//! with a minimum-jerk angle profile, separated by pauses at rest. The default axes are x, y, z and
//! four body diagonals; with any field direction the body-frame field then traces circles about
//! seven well-spread axes.

use nalgebra::{Unit, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use super::scene::{Piece, Scene, TempProfile, Timeline};
use super::{attitude_deg, default_gravity};
use crate::error::{MotionError, check_positive, check_range};

/// Configuration of the `mag-rotation` scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MagRotationConfig {
    /// Rotation axes in the body frame (normalised on use; must be non-zero).
    pub axes: Vec<[f64; 3]>,
    /// Duration of each rotation (s).
    pub turn_s: f64,
    /// Full revolutions per axis.
    pub turns: u32,
    /// Rest before, between and after the rotations (s).
    pub pause_s: f64,
    /// Roll of the start attitude (°).
    pub roll_deg: f64,
    /// Pitch of the start attitude (°).
    pub pitch_deg: f64,
    /// Yaw of the start attitude (°).
    pub yaw_deg: f64,
    /// Ambient temperature (°C).
    pub temp_c: f64,
    /// Gravity magnitude (m/s²).
    pub gravity_m_s2: f64,
}

impl Default for MagRotationConfig {
    fn default() -> Self {
        Self {
            axes: vec![
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
                [1.0, -1.0, 1.0],
                [-1.0, 1.0, 1.0],
                [1.0, 1.0, -1.0],
            ],
            turn_s: 15.0,
            turns: 1,
            pause_s: 2.0,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 0.0,
            temp_c: 25.0,
            gravity_m_s2: default_gravity(),
        }
    }
}

impl MagRotationConfig {
    /// Validates the configuration and builds the motion (deterministic; `seed` is unused).
    pub fn build(&self, _seed: u64) -> Result<Scene, MotionError> {
        let turn_s = check_positive("turn_s", self.turn_s, 1e6)?;
        let pause = check_range("pause_s", self.pause_s, 0.0, 1e6)?;
        let temp = check_range("temp_c", self.temp_c, -100.0, 200.0)?;
        let gravity = check_range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)?;
        let turns = check_positive("turns", f64::from(self.turns), 1e4)?;
        if self.axes.is_empty() || 2 * self.axes.len() as u64 + 1 > super::MAX_SEGMENTS {
            return Err(MotionError::TooLarge {
                what: "mag-rotation axes (non-empty)",
                count: self.axes.len() as u64,
                limit: super::MAX_SEGMENTS / 2,
            });
        }
        for (name, v) in [
            ("roll_deg", self.roll_deg),
            ("pitch_deg", self.pitch_deg),
            ("yaw_deg", self.yaw_deg),
        ] {
            check_range(name, v, -360.0, 360.0)?;
        }
        let q0 = attitude_deg(self.roll_deg, self.pitch_deg, self.yaw_deg);
        let hold = |tl: &mut Timeline| {
            if pause > 0.0 {
                tl.push(Piece::Hold {
                    q: q0,
                    pos: Vector3::zeros(),
                    pose: None,
                    duration: pause,
                });
            }
        };
        let mut tl = Timeline::default();
        hold(&mut tl);
        for a in &self.axes {
            let v = Vector3::from(*a);
            let axis = Unit::try_new(v, 1e-9)
                .filter(|_| v.iter().all(|c| c.is_finite()))
                .ok_or(MotionError::InvalidParameter {
                    name: "axes",
                    value: v.norm(),
                    reason: "each axis must be finite and non-zero",
                })?;
            tl.push(Piece::Move {
                q0,
                axis,
                angle: TAU * turns,
                pos0: Vector3::zeros(),
                pos1: Vector3::zeros(),
                lift: 0.0,
                duration: turn_s,
            });
            hold(&mut tl);
        }
        Ok(Scene::new(
            "mag-rotation",
            tl,
            TempProfile::Constant(temp),
            gravity,
        ))
    }
}
