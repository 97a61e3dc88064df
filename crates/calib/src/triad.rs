//! The triad error model of eqs. (2), (7), (9) in the paper's convention: measured = S (true + B).

use nalgebra::{Matrix3, Vector3};

/// Linear error model of a three-axis sensor: `measured = S · (true + B)` (paper eqs. 2, 7, 9).
///
/// `S` combines scale factors and axis misalignment (dimensionless for accel/gyro, counts or µT per
/// unit field for the magnetometer), `B` is the offset in the units of the *true* quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triad {
    /// Scale/misalignment matrix S.
    pub s: Matrix3<f64>,
    /// Offset B (true-quantity units).
    pub b: Vector3<f64>,
}

impl Triad {
    /// The identity model (no correction).
    pub fn identity() -> Triad {
        Triad {
            s: Matrix3::identity(),
            b: Vector3::zeros(),
        }
    }

    /// Builds the model from the correction `true = C · measured − B`, i.e. S = C⁻¹.
    pub fn from_correction(c: &Matrix3<f64>, b: Vector3<f64>) -> Option<Triad> {
        c.try_inverse().map(|s| Triad { s, b })
    }

    /// The correction matrix C = S⁻¹ (`true = C · measured − B`).
    pub fn correction(&self) -> Option<Matrix3<f64>> {
        self.s.try_inverse()
    }

    /// Forward model: the measurement of a true vector.
    pub fn measure(&self, truth: &Vector3<f64>) -> Vector3<f64> {
        self.s * (truth + self.b)
    }

    /// Scale factor of each sensing axis: the norm of the rows of S (row i = sᵢ · unit axis i).
    pub fn axis_scales(&self) -> Vector3<f64> {
        Vector3::new(
            self.s.row(0).norm(),
            self.s.row(1).norm(),
            self.s.row(2).norm(),
        )
    }

    /// Non-orthogonality of the sensing axes: 90° minus the angle between axes (x,y), (x,z),
    /// (y,z), in rad. Zero for an orthogonal triad.
    pub fn nonorthogonality(&self) -> Vector3<f64> {
        let n = |i: usize| self.s.row(i).transpose().normalize();
        let (x, y, z) = (n(0), n(1), n(2));
        let f = |a: &Vector3<f64>, b: &Vector3<f64>| a.dot(b).clamp(-1.0, 1.0).asin();
        Vector3::new(f(&x, &y), f(&x, &z), f(&y, &z))
    }
}
