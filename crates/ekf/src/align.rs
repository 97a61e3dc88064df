//! Initial attitude from gravity (and optionally the magnetic field), for any sensor mounting.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// Attitude whose navigation frame is z-up with the x axis along the horizontal projection of
/// the sensor's x axis (heading 0), from the mean specific force `acc_mean` (m/s²) measured at
/// rest. Works for any mounting, including a sensor z axis pointing down.
///
/// Returns `None` if `acc_mean` is zero or not finite.
pub fn from_gravity(acc_mean: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    let n = acc_mean.norm();
    if !n.is_finite() || n <= 0.0 {
        return None;
    }
    // At rest the specific force points up, so in body coordinates `up` is the nav z axis.
    let up = acc_mean / n;
    // Heading reference: the body axis least aligned with `up`, projected onto the horizontal.
    // Prefer body x so that "heading 0" means "sensor x forward" whenever x is not vertical.
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    let mut fwd = axes[0] - up * up.dot(&axes[0]);
    if fwd.norm() < 0.3 {
        fwd = axes[1] - up * up.dot(&axes[1]);
    }
    let fwd = fwd.normalize();
    let left = up.cross(&fwd);
    // Rows of R_nb are the nav axes expressed in body coordinates.
    let r_bn = Rotation3::from_basis_unchecked(&[fwd, left, up]);
    Some(UnitQuaternion::from_rotation_matrix(&r_bn.inverse()))
}

/// Mean of the first `n` samples of `v` (or all of them if fewer).
pub fn mean_of<'a>(v: impl Iterator<Item = &'a Vector3<f64>>, n: usize) -> Vector3<f64> {
    let mut s = Vector3::zeros();
    let mut k = 0usize;
    for x in v.take(n) {
        s += x;
        k += 1;
    }
    if k == 0 { s } else { s / k as f64 }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn gravity_maps_to_up_for_any_mounting() {
        for acc in [
            Vector3::new(0.0, 0.0, 9.81),
            Vector3::new(0.0, 0.0, -9.81),
            Vector3::new(-2.84, 0.27, -9.38),
            Vector3::new(9.81, 0.0, 0.0),
            Vector3::new(1.0, -3.0, 2.0),
        ] {
            let q = from_gravity(&acc).unwrap();
            let up = q * acc.normalize();
            assert_relative_eq!(up, Vector3::z(), epsilon = 1e-12);
        }
    }

    #[test]
    fn heading_zero_means_body_x_forward() {
        let q = from_gravity(&Vector3::new(0.0, 0.0, -9.81)).unwrap();
        let fwd = q * Vector3::x();
        assert_relative_eq!(fwd, Vector3::x(), epsilon = 1e-12);
    }

    #[test]
    fn rejects_zero() {
        assert!(from_gravity(&Vector3::zeros()).is_none());
    }
}
