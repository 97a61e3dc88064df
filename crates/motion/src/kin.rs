//! Rigid-body kinematics of one instant, and its conversion to a [`TruthSample`].

use nalgebra::{UnitQuaternion, Vector3};

use crate::truth::{Label, TruthSample};

/// Position, its first two derivatives, attitude and body rate at one instant.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kin {
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
    /// Kinematic acceleration (m/s²), navigation frame.
    pub acc: Vector3<f64>,
    pub q_nb: UnitQuaternion<f64>,
    pub omega_b: Vector3<f64>,
}

impl Kin {
    /// At rest in pose `q_nb` at `pos`.
    pub fn at_rest(pos: Vector3<f64>, q_nb: UnitQuaternion<f64>) -> Self {
        Self {
            pos,
            vel: Vector3::zeros(),
            acc: Vector3::zeros(),
            q_nb,
            omega_b: Vector3::zeros(),
        }
    }

    /// Adds gravity (`f = a − g`, with `g = (0, 0, −gravity)`) and rotates into the body frame.
    pub fn into_sample(self, t: f64, gravity: f64, temp_c: f64, label: Label) -> TruthSample {
        let f_n = self.acc + Vector3::new(0.0, 0.0, gravity);
        TruthSample {
            t,
            pos: self.pos,
            vel: self.vel,
            q_nb: self.q_nb,
            omega_b: self.omega_b,
            f_b: self.q_nb.inverse_transform_vector(&f_n),
            temp_c,
            label,
        }
    }
}
