//! Magnetic reference, disturbance detection and the heading residual shared by both filters.

use nalgebra::{UnitQuaternion, Vector3};

/// Tolerances of the magnetic disturbance test (paper section V: field norm and dip angle
/// against their references).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagConfig {
    /// Largest accepted relative deviation of the field norm from the reference (fraction).
    pub norm_tol: f64,
    /// Largest accepted deviation of the dip angle from the reference (rad).
    pub dip_tol: f64,
    /// Standard deviation of a heading measurement (rad).
    pub heading_std: f64,
}

impl Default for MagConfig {
    fn default() -> Self {
        Self {
            norm_tol: 0.05,
            dip_tol: 5f64.to_radians(),
            heading_std: 5f64.to_radians(),
        }
    }
}

/// The undisturbed field, captured at the initial alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagReference {
    /// Field in the navigation frame (µT).
    pub field_n: Vector3<f64>,
    /// Its norm (µT).
    pub norm: f64,
    /// Its dip angle below the horizontal (rad; positive = field points down).
    pub dip: f64,
}

impl MagReference {
    /// Reference from a body-frame field `m_b` (µT) measured at attitude `q_nb`.
    pub fn new(m_b: &Vector3<f64>, q_nb: &UnitQuaternion<f64>) -> Option<Self> {
        let field_n = q_nb * m_b;
        let norm = field_n.norm();
        let horizontal = field_n.xy().norm();
        if !(norm.is_finite() && norm > 0.0 && horizontal > 1e-3 * norm) {
            return None;
        }
        Some(Self {
            field_n,
            norm,
            dip: dip_of(&field_n),
        })
    }

    /// Whether `m_b` (µT) seen at attitude `q_nb` matches the reference in norm and dip.
    pub fn undisturbed(
        &self,
        m_b: &Vector3<f64>,
        q_nb: &UnitQuaternion<f64>,
        cfg: &MagConfig,
    ) -> bool {
        let m_n = q_nb * m_b;
        let norm_ok = ((m_n.norm() - self.norm) / self.norm).abs() <= cfg.norm_tol;
        norm_ok && (dip_of(&m_n) - self.dip).abs() <= cfg.dip_tol
    }

    /// The field to use at attitude `q_nb`: the measurement when undisturbed, otherwise the
    /// substitute vector (the reference field seen from the current attitude), which carries no
    /// heading information and so leaves the heading to the gyro.
    pub fn field_or_substitute(
        &self,
        m_b: &Vector3<f64>,
        q_nb: &UnitQuaternion<f64>,
        cfg: &MagConfig,
    ) -> (Vector3<f64>, bool) {
        if self.undisturbed(m_b, q_nb, cfg) {
            (*m_b, true)
        } else {
            (q_nb.inverse() * self.field_n, false)
        }
    }

    /// Heading residual (rad, about nav z): the rotation that takes the horizontal part of the
    /// field predicted from `q_nb` onto the reference's.
    pub fn heading_residual(&self, m_b: &Vector3<f64>, q_nb: &UnitQuaternion<f64>) -> f64 {
        let m_n = q_nb * m_b;
        let (a, b) = (m_n.xy(), self.field_n.xy());
        (a.x * b.y - a.y * b.x).atan2(a.dot(&b))
    }
}

fn dip_of(m_n: &Vector3<f64>) -> f64 {
    (-m_n.z).atan2(m_n.xy().norm())
}
