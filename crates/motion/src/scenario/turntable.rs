//! `turntable`: constant rates about each body axis on a rotation table (paper Section IV-A-3).
//!
//! For each axis in `axes` the sensor is mounted with that body axis on the vertical table axis
//! (the sensor at the centre, so there is no centripetal acceleration) and the table runs the
//! commanded rates in order, each for `segment_s`, of which the first `ramp_s` is a minimum-jerk
//! rate change from the previous rate (`label.w_ref = None` there). After the last rate of an axis
//! the table ramps down to rest, and the sensor is remounted by hand (`remount_s`, a minimum-jerk
//! turn) onto the next axis. The scenario ends with one second at rest.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, TAU};

use super::default_gravity;
use super::scene::{Piece, Scene, TempProfile, Timeline};
use crate::error::{MotionError, check_positive, check_range};

/// Configuration of the `turntable` scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TurntableConfig {
    /// Commanded rates (°/s), run in this order about each axis; default −400…400 in 100 °/s steps.
    pub rates_deg_s: Vec<f64>,
    /// Body axes mounted on the table, in order: any of `x`, `y`, `z` (default `xyz`).
    pub axes: String,
    /// Length of each rate segment including its ramp (s).
    pub segment_s: f64,
    /// Rate ramp at the start of each segment (s).
    pub ramp_s: f64,
    /// Hand remount between axes (s).
    pub remount_s: f64,
    /// Ambient temperature (°C).
    pub temp_c: f64,
    /// Gravity magnitude (m/s²).
    pub gravity_m_s2: f64,
}

impl Default for TurntableConfig {
    fn default() -> Self {
        Self {
            rates_deg_s: (-4..=4).map(|k| f64::from(k) * 100.0).collect(),
            axes: "xyz".to_owned(),
            segment_s: 10.0,
            ramp_s: 1.0,
            remount_s: 3.0,
            temp_c: 25.0,
            gravity_m_s2: default_gravity(),
        }
    }
}

/// Mount attitude putting body axis `axis` on the navigation z axis, and that body axis.
fn mount(axis: char) -> Option<(UnitQuaternion<f64>, Vector3<f64>)> {
    match axis {
        'x' => Some((
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -FRAC_PI_2),
            Vector3::x(),
        )),
        'y' => Some((
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2),
            Vector3::y(),
        )),
        'z' => Some((UnitQuaternion::identity(), Vector3::z())),
        _ => None,
    }
}

impl TurntableConfig {
    /// Validates the configuration and builds the motion (deterministic; `seed` is unused).
    pub fn build(&self, _seed: u64) -> Result<Scene, MotionError> {
        let segment = check_positive("segment_s", self.segment_s, 1e6)?;
        let ramp = check_positive("ramp_s", self.ramp_s, segment)?;
        let remount = check_positive("remount_s", self.remount_s, 1e6)?;
        let temp = check_range("temp_c", self.temp_c, -100.0, 200.0)?;
        let gravity = check_range("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)?;
        let n = (self.rates_deg_s.len() as u64 + 2) * self.axes.len() as u64;
        if n > super::MAX_SEGMENTS || self.rates_deg_s.is_empty() || self.axes.is_empty() {
            return Err(MotionError::TooLarge {
                what: "turntable rates × axes (both non-empty)",
                count: n,
                limit: super::MAX_SEGMENTS,
            });
        }
        let mut mounts = Vec::with_capacity(self.axes.len());
        for c in self.axes.chars() {
            let m = mount(c.to_ascii_lowercase()).ok_or(MotionError::InvalidParameter {
                name: "axes",
                value: f64::NAN,
                reason: "must be a string of the letters x, y, z",
            })?;
            mounts.push(m);
        }
        let mut rates = Vec::with_capacity(self.rates_deg_s.len());
        for &r in &self.rates_deg_s {
            rates.push(check_range("rates_deg_s", r, -5000.0, 5000.0)?.to_radians());
        }
        let mut tl = Timeline::default();
        for (k, &(m, axis_b)) in mounts.iter().enumerate() {
            if k > 0 {
                let q0 = tl.last_attitude();
                let (axis, angle) = (q0.inverse() * m)
                    .axis_angle()
                    .unwrap_or((Vector3::x_axis(), 0.0));
                tl.push(Piece::Move {
                    q0,
                    axis,
                    angle,
                    pos0: Vector3::zeros(),
                    pos1: Vector3::zeros(),
                    lift: 0.0,
                    duration: remount,
                });
            }
            let mut phi = 0.0;
            let mut r0 = 0.0;
            // The commanded segments, then a stop ramp with no constant part.
            let plan = rates
                .iter()
                .map(|&r| (r, segment))
                .chain(std::iter::once((0.0, ramp)));
            for (r1, duration) in plan {
                tl.push(Piece::Spin {
                    mount: m,
                    axis_b,
                    phi0: phi,
                    r0,
                    r1,
                    ramp,
                    duration,
                });
                phi = spin_end_angle(phi, r0, r1, ramp, duration).rem_euclid(TAU);
                r0 = r1;
            }
        }
        tl.push(Piece::Hold {
            q: tl.last_attitude(),
            pos: Vector3::zeros(),
            pose: None,
            duration: 1.0,
        });
        Ok(Scene::new(
            "turntable",
            tl,
            TempProfile::Constant(temp),
            gravity,
        ))
    }
}

fn spin_end_angle(phi0: f64, r0: f64, r1: f64, ramp: f64, duration: f64) -> f64 {
    phi0 + r0 * ramp + 0.5 * (r1 - r0) * ramp + r1 * (duration - ramp)
}
