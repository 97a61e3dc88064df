//! `walk`: a foot-mounted sensor on a closed round trip walked several times (paper Section V:
//! three round trips of about 60 m).
//!
//! # Path
//! The walking line is a rectangle `loop_length_m × loop_width_m` walked counter-clockwise from the
//! origin along +x (width 0 gives an out-and-back line with 180° turns), `laps` times. The tracked
//! foot is the right one, `foot_offset_m` to the right of the line, so turns are taken on the outside.
//! Straight legs are split into strides of about `stride_length_m` (seeded variation, rescaled so
//! each leg ends exactly at its corner); a turn is taken in place in strides of at most
//! `max_turn_per_stride_deg`, the foot's stance points lying on a circle of radius `foot_offset_m`
//! about the corner. The last corner of the last lap is not turned: the walk ends at the start.
//!
//! # One stride
//! A cycle of `stride_period_s` is a stance (`stance_fraction` of it: foot flat, exactly at rest)
//! followed by a movement phase. With `τ` the fraction of the movement phase:
//! * pitch (toe up positive): 0 → `toe_off_pitch_deg` at τ = 0.30 (heel-off, rolling over the toe)
//!   → `heel_strike_pitch_deg` at τ = 0.78 (swing, heel strike) → 0 at τ = 1 (foot flat);
//! * forward motion, yaw change and a clearance bump of `clearance_m` during τ ∈ [0.05, 0.95];
//! * a roll bump of `swing_roll_deg` during τ ∈ [0.25, 0.85].
//!
//! Each piece is a septic smoothstep (or a `u⁴(1−u)⁴` bump) with zero rate, acceleration and jerk at
//! its ends, so the trajectory is C3 and all derivatives are analytic. (C2 minimum-jerk pieces were
//! tried first: the jumps of jerk at their joints cost a 640 Hz strapdown ~1e-6 rad of tilt per
//! stride, i.e. centimetres of drift over the walk.) The sensor does not rotate about itself: the foot rotates about a pivot that blends
//! from the toe (heel-off) to the heel (heel strike) during τ ∈ [0.35, 0.65]. With `ℓ(t)` the body
//! vector from the sensor to the pivot and `a(t)` the planned flat-foot sensor position, the sensor
//! is at `p = a + R_z(ψ)·ℓ − R·ℓ`: the pivot stays where the flat foot would put it while the foot
//! pitches, so the toe stays (nearly) on the ground at heel-off and the heel at heel strike.
//!
//! Seeded variation (uniform, relative standard deviation `variation`): stride period, stride
//! length, pitch extremes, clearance and roll per stride; lateral foot placement ± `lateral_jitter_m`.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

use super::default_gravity;
use crate::error::{MotionError, check_positive, check_range};
use crate::kin::Kin;
use crate::profile::{Jet, pulse_c3, step_c3};
use crate::truth::{Label, Motion, TruthSample, clamp_time};

/// Configuration of the `walk` scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WalkConfig {
    /// Length of the walking loop along x (m).
    pub loop_length_m: f64,
    /// Width of the loop along y (m); 0 gives an out-and-back line.
    pub loop_width_m: f64,
    /// Number of round trips.
    pub laps: u32,
    /// Nominal stride length (one cycle of the tracked foot) (m).
    pub stride_length_m: f64,
    /// Nominal gait cycle (s).
    pub stride_period_s: f64,
    /// Fraction of the cycle with the foot flat and at rest.
    pub stance_fraction: f64,
    /// Height of the swing's clearance bump of the flat-foot sensor position (m).
    pub clearance_m: f64,
    /// Foot pitch at toe-off, toe up positive (°), negative.
    pub toe_off_pitch_deg: f64,
    /// Foot pitch at heel strike, toe up positive (°), positive.
    pub heel_strike_pitch_deg: f64,
    /// Peak foot roll during swing (°).
    pub swing_roll_deg: f64,
    /// Largest heading change per stride in a turn (°).
    pub max_turn_per_stride_deg: f64,
    /// Lateral offset of the tracked (right) foot from the walking line (m).
    pub foot_offset_m: f64,
    /// Sensor to toe (forward) (m).
    pub imu_to_toe_m: f64,
    /// Sensor to heel (backward) (m).
    pub imu_to_heel_m: f64,
    /// Sensor height above the sole (m).
    pub imu_height_m: f64,
    /// Relative stride-to-stride variation (standard deviation of a uniform draw).
    pub variation: f64,
    /// Lateral foot placement jitter, ± (m).
    pub lateral_jitter_m: f64,
    /// Standing still before the first step (s).
    pub start_rest_s: f64,
    /// Standing still after the last step (s).
    pub end_rest_s: f64,
    /// Ambient temperature (°C).
    pub temp_c: f64,
    /// Gravity magnitude (m/s²).
    pub gravity_m_s2: f64,
}

impl Default for WalkConfig {
    fn default() -> Self {
        Self {
            loop_length_m: 10.0,
            loop_width_m: 0.0,
            laps: 3,
            stride_length_m: 1.4,
            stride_period_s: 1.1,
            stance_fraction: 0.40,
            clearance_m: 0.08,
            toe_off_pitch_deg: -40.0,
            heel_strike_pitch_deg: 20.0,
            swing_roll_deg: 4.0,
            max_turn_per_stride_deg: 60.0,
            foot_offset_m: 0.1,
            imu_to_toe_m: 0.12,
            imu_to_heel_m: 0.10,
            imu_height_m: 0.05,
            variation: 0.03,
            lateral_jitter_m: 0.01,
            start_rest_s: 2.0,
            end_rest_s: 2.0,
            temp_c: 25.0,
            gravity_m_s2: default_gravity(),
        }
    }
}

impl WalkConfig {
    /// Length of the walking line (m): `laps × perimeter` (`2·length` for an out-and-back line).
    pub fn nominal_distance_m(&self) -> f64 {
        f64::from(self.laps) * 2.0 * (self.loop_length_m + self.loop_width_m)
    }

    /// Validates the configuration and builds the walk; `seed` draws the stride variation.
    pub fn build(&self, seed: u64) -> Result<Walk, MotionError> {
        Walk::new(self, seed)
    }
}

/// Where and how the foot rests in one stance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Sensor position during the stance (m), navigation frame (z = 0: flat floor).
    pub pos: Vector3<f64>,
    /// Heading of the foot (rad), unwrapped (turns accumulate).
    pub yaw: f64,
}

// Phase fractions of the movement phase (see the module docs).
const MOVE_START: f64 = 0.05;
const MOVE_END: f64 = 0.95;
const TOE_OFF: f64 = 0.30;
const HEEL_STRIKE: f64 = 0.78;
const ROLL_START: f64 = 0.25;
const ROLL_END: f64 = 0.85;
const PIVOT_START: f64 = 0.35;
const PIVOT_END: f64 = 0.65;

#[derive(Debug, Clone, Copy)]
struct Stride {
    t_move: f64,
    dur: f64,
    from: Footprint,
    to: Footprint,
    /// rad, toe up positive.
    toe_pitch: f64,
    heel_pitch: f64,
    roll: f64,
    clearance: f64,
}

/// The walk: footprints and per-stride profiles, evaluated analytically.
#[derive(Debug, Clone)]
pub struct Walk {
    footprints: Vec<Footprint>,
    strides: Vec<Stride>,
    move_starts: Vec<f64>,
    duration: f64,
    gravity: f64,
    temp_c: f64,
    /// Sensor → toe and sensor → heel, body frame (m).
    toe: Vector3<f64>,
    heel: Vector3<f64>,
}

/// Uniform draw with zero mean and unit standard deviation.
fn unit_uniform(rng: &mut ChaCha8Rng) -> f64 {
    rng.random_range(-1.0..=1.0) * 3f64.sqrt()
}

fn right_of(yaw: f64) -> Vector3<f64> {
    Vector3::new(yaw.sin(), -yaw.cos(), 0.0)
}

fn ahead(yaw: f64) -> Vector3<f64> {
    Vector3::new(yaw.cos(), yaw.sin(), 0.0)
}

impl Walk {
    fn new(c: &WalkConfig, seed: u64) -> Result<Self, MotionError> {
        let length = check_positive("loop_length_m", c.loop_length_m, 1e5)?;
        let width = check_range("loop_width_m", c.loop_width_m, 0.0, 1e5)?;
        let laps = check_positive("laps", f64::from(c.laps), 1e4)?;
        let stride_len = check_positive("stride_length_m", c.stride_length_m, 5.0)?;
        let period = check_positive("stride_period_s", c.stride_period_s, 10.0)?;
        let stance = check_range("stance_fraction", c.stance_fraction, 0.1, 0.9)?;
        let clearance = check_range("clearance_m", c.clearance_m, 0.0, 1.0)?;
        let toe_pitch =
            check_range("toe_off_pitch_deg", c.toe_off_pitch_deg, -89.0, 0.0)?.to_radians();
        let heel_pitch =
            check_range("heel_strike_pitch_deg", c.heel_strike_pitch_deg, 0.0, 89.0)?.to_radians();
        let roll = check_range("swing_roll_deg", c.swing_roll_deg, -45.0, 45.0)?.to_radians();
        let max_turn = check_range(
            "max_turn_per_stride_deg",
            c.max_turn_per_stride_deg,
            1.0,
            180.0,
        )?
        .to_radians();
        let offset = check_range("foot_offset_m", c.foot_offset_m, 0.0, 1.0)?;
        let to_toe = check_range("imu_to_toe_m", c.imu_to_toe_m, 0.0, 1.0)?;
        let to_heel = check_range("imu_to_heel_m", c.imu_to_heel_m, 0.0, 1.0)?;
        let height = check_range("imu_height_m", c.imu_height_m, 0.0, 1.0)?;
        let var = check_range("variation", c.variation, 0.0, 0.2)?;
        let jitter = check_range("lateral_jitter_m", c.lateral_jitter_m, 0.0, 0.1)?;
        let rest0 = check_range("start_rest_s", c.start_rest_s, 0.0, 1e5)?;
        let rest1 = check_range("end_rest_s", c.end_rest_s, 0.0, 1e5)?;
        let temp_c = check_range("temp_c", c.temp_c, -100.0, 200.0)?;
        let gravity = check_range("gravity_m_s2", c.gravity_m_s2, 0.0, 100.0)?;

        let legs: &[f64] = if width == 0.0 {
            &[length, length]
        } else {
            &[length, width, length, width]
        };
        let turn = TAU / legs.len() as f64;
        let turn_strides = (turn / max_turn - 1e-9).ceil().max(1.0);
        let per_lap: f64 = legs
            .iter()
            .map(|l| (l / stride_len).round().max(1.0) + turn_strides)
            .sum();
        let estimate = laps * per_lap + 1.0;
        if estimate > super::MAX_SEGMENTS as f64 {
            return Err(MotionError::TooLarge {
                what: "walk strides",
                count: estimate as u64,
                limit: super::MAX_SEGMENTS,
            });
        }

        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut fps = Vec::with_capacity(estimate as usize);
        let mut yaw = 0.0;
        let mut corner = Vector3::zeros();
        fps.push(Footprint {
            pos: right_of(0.0) * offset,
            yaw,
        });
        let mut weights = Vec::new();
        for lap in 0..c.laps {
            for (j, &len) in legs.iter().enumerate() {
                if lap > 0 || j > 0 {
                    for i in 1..=turn_strides as u32 {
                        let y = yaw + turn * f64::from(i) / turn_strides;
                        fps.push(Footprint {
                            pos: corner + right_of(y) * offset,
                            yaw: y,
                        });
                    }
                    yaw += turn;
                }
                let n = (len / stride_len).round().max(1.0) as usize;
                weights.clear();
                weights.extend((0..n).map(|_| (1.0 + var * unit_uniform(&mut rng)).max(0.5)));
                let total: f64 = weights.iter().sum();
                let mut along = 0.0;
                for (i, w) in weights.iter().enumerate() {
                    along += w;
                    let lateral = if i + 1 < n {
                        jitter * rng.random_range(-1.0..=1.0)
                    } else {
                        0.0
                    };
                    let pos = corner
                        + ahead(yaw) * (len * along / total)
                        + right_of(yaw) * (offset + lateral);
                    fps.push(Footprint { pos, yaw });
                }
                corner += ahead(yaw) * len;
            }
        }
        let origin = fps[0].pos;
        for f in &mut fps {
            f.pos -= origin;
        }

        let mut strides = Vec::with_capacity(fps.len() - 1);
        let mut t = rest0;
        for w in fps.windows(2) {
            let cycle = period * (1.0 + var * unit_uniform(&mut rng)).max(0.5);
            t += cycle * stance;
            let dur = cycle * (1.0 - stance);
            // Short (turning) steps pitch the foot less.
            let shortness = ((w[1].pos - w[0].pos).norm() / stride_len).clamp(0.3, 1.0);
            let mut vary = || 1.0 + var * unit_uniform(&mut rng);
            strides.push(Stride {
                t_move: t,
                dur,
                from: w[0],
                to: w[1],
                toe_pitch: toe_pitch * shortness * vary(),
                heel_pitch: heel_pitch * shortness * vary(),
                roll: roll * vary(),
                clearance: clearance * vary(),
            });
            t += dur;
        }
        let duration = t + period * stance + rest1;
        let move_starts = strides.iter().map(|s| s.t_move).collect();
        Ok(Self {
            footprints: fps,
            strides,
            move_starts,
            duration,
            gravity,
            temp_c,
            toe: Vector3::new(to_toe, 0.0, -height),
            heel: Vector3::new(-to_heel, 0.0, -height),
        })
    }

    /// The stances in order (the first is the start, the last the end of the walk).
    pub fn footprints(&self) -> &[Footprint] {
        &self.footprints
    }

    /// Number of strides (movement phases).
    pub fn stride_count(&self) -> usize {
        self.strides.len()
    }

    /// Time intervals (s) of the movement phases, `(start, end)`; the foot is at rest outside them.
    pub fn movement_intervals(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.strides.iter().map(|s| (s.t_move, s.t_move + s.dur))
    }

    /// Distance between successive stances, summed (m): the distance the foot travels over ground.
    pub fn path_length_m(&self) -> f64 {
        self.footprints
            .windows(2)
            .map(|w| (w[1].pos - w[0].pos).norm())
            .sum()
    }

    fn at_rest(&self, t: f64, f: &Footprint) -> TruthSample {
        let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f.yaw);
        Kin::at_rest(f.pos, q).into_sample(
            t,
            self.gravity,
            self.temp_c,
            Label {
                stationary: true,
                ..Label::default()
            },
        )
    }

    fn moving(&self, t: f64, s: &Stride) -> TruthSample {
        let at = |f: f64| s.t_move + f * s.dur;
        let e_z = Vector3::z();
        // Planned flat-foot position and heading.
        let sh = step_c3(t, at(MOVE_START), at(MOVE_END), 0.0, 1.0);
        let lift = pulse_c3(t, at(MOVE_START), at(MOVE_END), s.clearance);
        let dp = s.to.pos - s.from.pos;
        let a = s.from.pos + dp * sh.v + e_z * lift.v;
        let da = dp * sh.d + e_z * lift.d;
        let dda = dp * sh.dd + e_z * lift.dd;
        let dyaw = s.to.yaw - s.from.yaw;
        let psi = Jet {
            v: s.from.yaw + dyaw * sh.v,
            d: dyaw * sh.d,
            dd: dyaw * sh.dd,
        };
        // Pitch about body y is nose-down positive, so it is minus the toe-up pitch.
        let up = if t < at(TOE_OFF) {
            step_c3(t, s.t_move, at(TOE_OFF), 0.0, s.toe_pitch)
        } else if t < at(HEEL_STRIKE) {
            step_c3(t, at(TOE_OFF), at(HEEL_STRIKE), s.toe_pitch, s.heel_pitch)
        } else {
            step_c3(t, at(HEEL_STRIKE), s.t_move + s.dur, s.heel_pitch, 0.0)
        };
        let th = Jet {
            v: -up.v,
            d: -up.d,
            dd: -up.dd,
        };
        let ph = pulse_c3(t, at(ROLL_START), at(ROLL_END), s.roll);
        let blend = step_c3(t, at(PIVOT_START), at(PIVOT_END), 0.0, 1.0);
        let dl = self.heel - self.toe;
        let (l, dl1, dl2) = (self.toe + dl * blend.v, dl * blend.d, dl * blend.dd);

        // Half-angle sines and cosines give both the quaternion and (by the double-angle formulas)
        // the full-angle terms of the body rate: three `sin_cos` per sample instead of seven.
        let (sp2, cp2) = (0.5 * ph.v).sin_cos();
        let (st2, ct2) = (0.5 * th.v).sin_cos();
        let (sy2, cy2) = (0.5 * psi.v).sin_cos();
        let (sph, cph) = (2.0 * sp2 * cp2, 1.0 - 2.0 * sp2 * sp2);
        let (sth, cth) = (2.0 * st2 * ct2, 1.0 - 2.0 * st2 * st2);
        let (sps, cps) = (2.0 * sy2 * cy2, 1.0 - 2.0 * sy2 * sy2);
        // R = Rz(ψ)·Ry(θ)·Rx(φ), the same as `UnitQuaternion::from_euler_angles(φ, θ, ψ)`.
        let q = UnitQuaternion::new_unchecked(Quaternion::new(
            cy2 * ct2 * cp2 + sy2 * st2 * sp2,
            cy2 * ct2 * sp2 - sy2 * st2 * cp2,
            cy2 * st2 * cp2 + sy2 * ct2 * sp2,
            sy2 * ct2 * cp2 - cy2 * st2 * sp2,
        ));
        let r = q.to_rotation_matrix();
        let r_flat =
            |v: Vector3<f64>| Vector3::new(cps * v.x - sps * v.y, sps * v.x + cps * v.y, v.z);
        // Body rate and its derivative for R = Rz(ψ)·Ry(θ)·Rx(φ).
        let w = Vector3::new(
            ph.d - psi.d * sth,
            th.d * cph + psi.d * cth * sph,
            -th.d * sph + psi.d * cth * cph,
        );
        let dw = Vector3::new(
            ph.dd - psi.dd * sth - psi.d * th.d * cth,
            th.dd * cph - th.d * ph.d * sph + psi.dd * cth * sph - psi.d * th.d * sth * sph
                + psi.d * ph.d * cth * cph,
            -th.dd * sph - th.d * ph.d * cph + psi.dd * cth * cph
                - psi.d * th.d * sth * cph
                - psi.d * ph.d * cth * sph,
        );
        let w_flat = Vector3::new(0.0, 0.0, psi.d);
        let dw_flat = Vector3::new(0.0, 0.0, psi.dd);
        // Lever `l` carried by a rotating frame: first and second derivatives in body axes.
        let lever = |w: &Vector3<f64>, dw: &Vector3<f64>| {
            let v = dl1 + w.cross(&l);
            let acc = dl2 + w.cross(&dl1) * 2.0 + dw.cross(&l) + w.cross(&w.cross(&l));
            (v, acc)
        };
        let (vf, af) = lever(&w_flat, &dw_flat);
        let (vb, ab) = lever(&w, &dw);
        let kin = Kin {
            pos: a + r_flat(l) - r * l,
            vel: da + r_flat(vf) - r * vb,
            acc: dda + r_flat(af) - r * ab,
            q_nb: q,
            omega_b: w,
        };
        kin.into_sample(t, self.gravity, self.temp_c, Label::default())
    }
}

impl Motion for Walk {
    fn duration_s(&self) -> f64 {
        self.duration
    }

    fn sample(&self, t: f64) -> TruthSample {
        let t = clamp_time(t, self.duration);
        let k = self.move_starts.partition_point(|&s| s <= t);
        let Some(s) = k.checked_sub(1).and_then(|m| self.strides.get(m)) else {
            return self.at_rest(t, &self.footprints[0]);
        };
        if t < s.t_move + s.dur {
            self.moving(t, s)
        } else {
            self.at_rest(t, &s.to)
        }
    }
}
