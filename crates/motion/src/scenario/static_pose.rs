//! `static`: hours at a fixed pose at constant temperature (Allan variance, paper Section IV).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::scene::{Piece, Scene, TempProfile, Timeline};
use super::{attitude_deg, default_gravity};
use crate::error::{MotionError, check_positive, check_range};

/// Configuration of the `static` scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StaticConfig {
    /// Length (s); default 4 h as in the paper's Allan-variance recording.
    pub duration_s: f64,
    /// Roll of the fixed pose (°).
    pub roll_deg: f64,
    /// Pitch of the fixed pose (°).
    pub pitch_deg: f64,
    /// Yaw of the fixed pose (°).
    pub yaw_deg: f64,
    /// Ambient temperature (°C).
    pub temp_c: f64,
    /// Gravity magnitude (m/s²).
    pub gravity_m_s2: f64,
}

impl Default for StaticConfig {
    fn default() -> Self {
        Self {
            duration_s: 4.0 * 3600.0,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 0.0,
            temp_c: 25.0,
            gravity_m_s2: default_gravity(),
        }
    }
}

impl StaticConfig {
    /// Validates the configuration and builds the motion (deterministic; `seed` is unused because
    /// nothing varies).
    pub fn build(&self, _seed: u64) -> Result<Scene, MotionError> {
        let duration = check_positive("duration_s", self.duration_s, 1e7)?;
        let gravity = check_range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)?;
        let temp = check_range("temp_c", self.temp_c, -100.0, 200.0)?;
        for (name, v) in [
            ("roll_deg", self.roll_deg),
            ("pitch_deg", self.pitch_deg),
            ("yaw_deg", self.yaw_deg),
        ] {
            check_range(name, v, -360.0, 360.0)?;
        }
        let mut tl = Timeline::default();
        tl.push(Piece::Hold {
            q: attitude_deg(self.roll_deg, self.pitch_deg, self.yaw_deg),
            pos: Vector3::zeros(),
            pose: None,
            duration,
        });
        Ok(Scene::new(
            "static",
            tl,
            TempProfile::Constant(temp),
            gravity,
        ))
    }
}
