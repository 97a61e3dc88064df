//! The calibration applied live, sample by sample: the same model `basestation apply` inverts
//! (temperature-dependent offset first, then A' = S⁻¹A − B of eqs. 2, 7 and 9).

use anyhow::{Context, Result};
use calib::file::{CalibrationFile, TempSection, TriadSection};
use nalgebra::{Matrix3, Vector3};

/// S⁻¹ and B of one sensor, precomputed so a sample costs one 3 × 3 product.
#[derive(Debug, Clone, Copy)]
struct Inverse {
    s_inv: Matrix3<f64>,
    b: Vector3<f64>,
}

impl Inverse {
    fn new(sec: &TriadSection, what: &str) -> Result<Self> {
        let t = sec.triad();
        let s_inv = t
            .correction()
            .with_context(|| format!("calibration [{what}]: S is singular"))?;
        Ok(Self { s_inv, b: t.b })
    }

    fn apply(&self, v: [f64; 3]) -> [f64; 3] {
        (self.s_inv * Vector3::from(v) - self.b).into()
    }
}

/// A temperature section and the offset it gives at the last temperature heard.
#[derive(Debug, Clone)]
struct Drift {
    section: TempSection,
    offset: [f64; 3],
}

/// The per-device live corrector.
#[derive(Debug, Clone)]
pub struct Corrector {
    accel: Option<Inverse>,
    gyro: Option<Inverse>,
    mag: Option<Inverse>,
    accel_drift: Option<Drift>,
    gyro_drift: Option<Drift>,
    /// Temperature readings outside the calibrated range (drift clamped to the end value).
    pub clamped_temperatures: u64,
    /// IMU samples corrected before the first temperature arrived (no drift removed for them).
    pub samples_without_temperature: u64,
    have_temperature: bool,
}

impl Corrector {
    /// A corrector for `cal`'s sections; sensors without a section pass through unchanged.
    pub fn new(cal: &CalibrationFile) -> Result<Self> {
        let inv =
            |s: &Option<TriadSection>, what| s.as_ref().map(|s| Inverse::new(s, what)).transpose();
        let drift = |s: Option<&TempSection>| {
            s.map(|section| Drift {
                section: section.clone(),
                offset: [0.0; 3],
            })
        };
        let temp = cal.temp.as_ref();
        Ok(Self {
            accel: inv(&cal.accel, "accel")?,
            gyro: inv(&cal.gyro, "gyro")?,
            mag: inv(&cal.mag, "mag")?,
            accel_drift: drift(temp.and_then(|t| t.accel.as_ref())),
            gyro_drift: drift(temp.and_then(|t| t.gyro.as_ref())),
            clamped_temperatures: 0,
            samples_without_temperature: 0,
            have_temperature: false,
        })
    }

    /// Whether the calibration has a temperature section (so temperatures matter).
    pub fn uses_temperature(&self) -> bool {
        self.accel_drift.is_some() || self.gyro_drift.is_some()
    }

    /// A new CC430 diode temperature, °C. The drift offsets are evaluated here (10 Hz), not per
    /// sample, because the spline evaluation costs more than the rest of the correction.
    pub fn set_temperature(&mut self, t_c: f64) {
        if !t_c.is_finite() {
            return;
        }
        self.have_temperature = true;
        for d in [&mut self.accel_drift, &mut self.gyro_drift]
            .into_iter()
            .flatten()
        {
            let (b, clamped) = d.section.bias(t_c);
            d.offset = b;
            self.clamped_temperatures += u64::from(clamped);
        }
    }

    fn drift(v: [f64; 3], d: &Option<Drift>) -> [f64; 3] {
        match d {
            Some(d) => [v[0] - d.offset[0], v[1] - d.offset[1], v[2] - d.offset[2]],
            None => v,
        }
    }

    /// Corrected specific force (m/s²) and angular rate (rad/s) of one sample.
    pub fn imu(&mut self, accel_mps2: [f64; 3], gyro_radps: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        if self.uses_temperature() && !self.have_temperature {
            self.samples_without_temperature += 1;
        }
        let a = Self::drift(accel_mps2, &self.accel_drift);
        let g = Self::drift(gyro_radps, &self.gyro_drift);
        (
            self.accel.map_or(a, |c| c.apply(a)),
            self.gyro.map_or(g, |c| c.apply(g)),
        )
    }

    /// Corrected magnetic field (µT, or normalised when the calibration normalises).
    pub fn mag(&self, mag: [f64; 3]) -> [f64; 3] {
        self.mag.map_or(mag, |c| c.apply(mag))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(t: &calib::triad::Triad) -> TriadSection {
        TriadSection::from_triad(t)
    }

    #[test]
    fn inverts_the_forward_model_like_apply() {
        let t = calib::triad::Triad {
            s: Matrix3::new(1.02, 0.01, -0.003, 0.0, 0.98, 0.004, 0.0, 0.0, 1.01),
            b: Vector3::new(0.1, -0.2, 0.05),
        };
        let cal = CalibrationFile {
            accel: Some(section(&t)),
            gyro: Some(section(&t)),
            ..Default::default()
        };
        let mut c = Corrector::new(&cal).unwrap();
        let truth = Vector3::new(0.3, -9.7, 1.2);
        let raw: [f64; 3] = t.measure(&truth).into();
        let (a, g) = c.imu(raw, raw);
        // `apply`'s arithmetic, A' = S⁻¹A − B (the CLI's tests check it bit for bit against
        // `apply` itself, which this crate must not know).
        let offline: [f64; 3] = (t.correction().unwrap() * Vector3::from(raw) - t.b).into();
        for k in 0..3 {
            assert!((a[k] - truth[k]).abs() < 1e-12);
            assert!((g[k] - truth[k]).abs() < 1e-12);
            assert_eq!(a[k], offline[k], "same arithmetic as `apply`");
        }
        assert_eq!(c.mag(raw), raw, "no mag section: unchanged");
    }

    #[test]
    fn singular_matrix_is_an_error_naming_the_sensor() {
        let t = calib::triad::Triad {
            s: Matrix3::zeros(),
            b: Vector3::zeros(),
        };
        let cal = CalibrationFile {
            gyro: Some(section(&t)),
            ..Default::default()
        };
        let e = Corrector::new(&cal).unwrap_err();
        assert!(format!("{e:#}").contains("[gyro]"), "{e:#}");
    }
}
