//! `climate-chamber`: static while the temperature ramps (paper Section IV-A-1, Figs. 11–12).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::scene::{Piece, Scene, TempProfile, Timeline};
use super::{attitude_deg, default_gravity};
use crate::error::{MotionError, check_positive, check_range};

/// Configuration of the `climate-chamber` scenario: hold, linear ramp, hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClimateConfig {
    /// Temperature of the first hold (°C).
    pub temp_start_c: f64,
    /// Temperature of the final hold (°C).
    pub temp_end_c: f64,
    /// First hold (s).
    pub hold_start_s: f64,
    /// Linear ramp (s).
    pub ramp_s: f64,
    /// Final hold (s).
    pub hold_end_s: f64,
    /// Roll of the fixed pose (°).
    pub roll_deg: f64,
    /// Pitch of the fixed pose (°).
    pub pitch_deg: f64,
    /// Yaw of the fixed pose (°).
    pub yaw_deg: f64,
    /// Gravity magnitude (m/s²).
    pub gravity_m_s2: f64,
}

impl Default for ClimateConfig {
    fn default() -> Self {
        Self {
            temp_start_c: 5.0,
            temp_end_c: 55.0,
            hold_start_s: 600.0,
            ramp_s: 3600.0,
            hold_end_s: 600.0,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 0.0,
            gravity_m_s2: default_gravity(),
        }
    }
}

impl ClimateConfig {
    /// Validates the configuration and builds the motion (deterministic; `seed` is unused).
    pub fn build(&self, _seed: u64) -> Result<Scene, MotionError> {
        let c0 = check_range("temp_start_c", self.temp_start_c, -100.0, 200.0)?;
        let c1 = check_range("temp_end_c", self.temp_end_c, -100.0, 200.0)?;
        let hold0 = check_range("hold_start_s", self.hold_start_s, 0.0, 1e7)?;
        let ramp = check_positive("ramp_s", self.ramp_s, 1e7)?;
        let hold1 = check_range("hold_end_s", self.hold_end_s, 0.0, 1e7)?;
        let gravity = check_range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)?;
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
            duration: hold0 + ramp + hold1,
        });
        Ok(Scene::new(
            "climate-chamber",
            tl,
            TempProfile::Ramp {
                c0,
                c1,
                hold0,
                ramp,
            },
            gravity,
        ))
    }
}
