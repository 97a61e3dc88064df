//! Piecewise scenarios: a timeline of holds (static poses), handling moves (rotation about a fixed
//! body axis plus a lift) and rotation-table spins, with a temperature profile.

use nalgebra::{Unit, UnitQuaternion, Vector3};

use crate::kin::Kin;
use crate::profile::{min_jerk, min_jerk_integral, pulse, step};
use crate::truth::{Label, Motion, TruthSample, clamp_time};

/// One segment of a piecewise scenario; times are local (0 at the segment start).
#[derive(Debug, Clone)]
pub(crate) enum Piece {
    /// At rest in pose `q` at `pos`.
    Hold {
        q: UnitQuaternion<f64>,
        pos: Vector3<f64>,
        pose: Option<u32>,
        duration: f64,
    },
    /// Handling: attitude `q0·exp(axis·angle·s(u))` with a minimum-jerk `s`, position moving from
    /// `pos0` to `pos1` (minimum jerk) plus a vertical bump of height `lift`.
    Move {
        q0: UnitQuaternion<f64>,
        axis: Unit<Vector3<f64>>,
        angle: f64,
        pos0: Vector3<f64>,
        pos1: Vector3<f64>,
        lift: f64,
        duration: f64,
    },
    /// Rotation table: the sensor mounted with `mount` (body `axis_b` on the vertical table axis),
    /// table angle `phi0 + ∫rate`, rate ramping from `r0` to `r1` (rad/s) over `ramp`, then constant.
    Spin {
        mount: UnitQuaternion<f64>,
        axis_b: Vector3<f64>,
        phi0: f64,
        r0: f64,
        r1: f64,
        ramp: f64,
        duration: f64,
    },
}

impl Piece {
    pub fn duration(&self) -> f64 {
        match self {
            Piece::Hold { duration, .. }
            | Piece::Move { duration, .. }
            | Piece::Spin { duration, .. } => *duration,
        }
    }

    /// Attitude at the end of the segment (to chain the next one).
    pub fn end_attitude(&self) -> UnitQuaternion<f64> {
        match self {
            Piece::Hold { q, .. } => *q,
            Piece::Move {
                q0, axis, angle, ..
            } => q0 * UnitQuaternion::from_axis_angle(axis, *angle),
            Piece::Spin { mount, .. } => {
                let phi = self.spin_angle(self.duration()).0;
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi) * mount
            }
        }
    }

    /// Table angle (rad) and rate (rad/s) of a spin at local time `tau`.
    fn spin_angle(&self, tau: f64) -> (f64, f64, f64) {
        let Piece::Spin {
            phi0, r0, r1, ramp, ..
        } = self
        else {
            return (0.0, 0.0, 0.0);
        };
        if tau < *ramp {
            let u = tau / ramp;
            let (s, ds, _) = min_jerk(u);
            let dr = r1 - r0;
            (
                phi0 + r0 * tau + dr * ramp * min_jerk_integral(u),
                r0 + dr * s,
                dr * ds / ramp,
            )
        } else {
            (
                phi0 + r0 * ramp + 0.5 * (r1 - r0) * ramp + r1 * (tau - ramp),
                *r1,
                0.0,
            )
        }
    }

    fn eval(&self, tau: f64) -> (Kin, Label) {
        match self {
            Piece::Hold { q, pos, pose, .. } => (
                Kin::at_rest(*pos, *q),
                Label {
                    pose: *pose,
                    w_ref: None,
                    stationary: true,
                },
            ),
            Piece::Move {
                q0,
                axis,
                angle,
                pos0,
                pos1,
                lift,
                duration,
            } => {
                let s = step(tau, 0.0, *duration, 0.0, 1.0);
                let z = pulse(tau, 0.0, *duration, *lift);
                let dp = pos1 - pos0;
                let e_z = Vector3::z();
                let kin = Kin {
                    pos: pos0 + dp * s.v + e_z * z.v,
                    vel: dp * s.d + e_z * z.d,
                    acc: dp * s.dd + e_z * z.dd,
                    q_nb: q0 * UnitQuaternion::from_axis_angle(axis, angle * s.v),
                    // Rotation about an axis fixed in the body: the body rate is along that axis.
                    omega_b: axis.into_inner() * (angle * s.d),
                };
                (
                    kin,
                    Label {
                        pose: None,
                        w_ref: None,
                        stationary: false,
                    },
                )
            }
            Piece::Spin {
                mount,
                axis_b,
                ramp,
                ..
            } => {
                let (phi, rate, _) = self.spin_angle(tau);
                let q_nb = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), phi) * mount;
                let kin = Kin {
                    pos: Vector3::zeros(),
                    vel: Vector3::zeros(),
                    acc: Vector3::zeros(),
                    q_nb,
                    omega_b: axis_b * rate,
                };
                let constant = tau >= *ramp;
                let label = Label {
                    pose: None,
                    w_ref: constant.then(|| axis_b * rate),
                    stationary: rate == 0.0,
                };
                (kin, label)
            }
        }
    }
}

/// Ambient temperature as a function of time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum TempProfile {
    Constant(f64),
    /// Hold `c0` for `hold0`, ramp linearly to `c1` over `ramp`, then hold `c1`.
    Ramp {
        c0: f64,
        c1: f64,
        hold0: f64,
        ramp: f64,
    },
}

impl TempProfile {
    fn at(&self, t: f64) -> f64 {
        match *self {
            TempProfile::Constant(c) => c,
            TempProfile::Ramp {
                c0,
                c1,
                hold0,
                ramp,
            } => {
                let u = ((t - hold0) / ramp).clamp(0.0, 1.0);
                c0 + (c1 - c0) * u
            }
        }
    }
}

/// Builds a timeline segment by segment.
#[derive(Debug, Default)]
pub(crate) struct Timeline {
    starts: Vec<f64>,
    pieces: Vec<Piece>,
    end: f64,
}

impl Timeline {
    pub fn push(&mut self, piece: Piece) {
        self.starts.push(self.end);
        self.end += piece.duration();
        self.pieces.push(piece);
    }

    pub fn last_attitude(&self) -> UnitQuaternion<f64> {
        self.pieces
            .last()
            .map_or_else(UnitQuaternion::identity, Piece::end_attitude)
    }
}

/// A piecewise scenario (static, cube, turntable, mag-rotation, climate-chamber).
#[derive(Debug)]
pub struct Scene {
    name: &'static str,
    timeline: Timeline,
    temp: TempProfile,
    gravity: f64,
}

impl Scene {
    pub(crate) fn new(
        name: &'static str,
        timeline: Timeline,
        temp: TempProfile,
        gravity: f64,
    ) -> Self {
        Self {
            name,
            timeline,
            temp,
            gravity,
        }
    }

    /// Scenario name (`static`, `cube`, …).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Number of timeline segments.
    pub fn segment_count(&self) -> usize {
        self.timeline.pieces.len()
    }
}

impl Motion for Scene {
    fn duration_s(&self) -> f64 {
        self.timeline.end
    }

    fn sample(&self, t: f64) -> TruthSample {
        let t = clamp_time(t, self.timeline.end);
        let tl = &self.timeline;
        let i = tl.starts.partition_point(|&s| s <= t).saturating_sub(1);
        let temp_c = self.temp.at(t);
        match tl.pieces.get(i) {
            Some(p) => {
                let (kin, label) = p.eval(t - tl.starts[i]);
                kin.into_sample(t, self.gravity, temp_c, label)
            }
            None => Kin::at_rest(Vector3::zeros(), UnitQuaternion::identity()).into_sample(
                t,
                self.gravity,
                temp_c,
                Label {
                    stationary: true,
                    ..Label::default()
                },
            ),
        }
    }
}
