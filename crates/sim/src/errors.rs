//! Deterministic per-unit error parameters of the inertial sensors and their draw from a seed.
//!
//! Convention (paper eqs. 2–5 and 7): measured `A = S (A' + O(T)) + n`, with
//! `S = diag(s_xx, s_yy, s_zz) · R(α, β, γ)`, `O(T) = B + C(T)` the offset (static bias plus
//! temperature drift), and `n` the stochastic noise of [`crate::noise`] added after `S` so that the
//! configured densities are exactly those of the output. The gyro may add a g-sensitivity
//! `G f` inside the bracket (off by default: the paper does not model it).

use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::noise::AxisNoise;

/// How the misalignment angles build `R` (eq. 4 exact rotation, or eq. 5 small-angle form).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MisalignmentForm {
    /// Eq. 5: `[[1, −γ, β], [γ, 1, −α], [−β, α, 1]]`, what the paper's calibration fits.
    #[default]
    SmallAngle,
    /// Eq. 4: the exact rotation Rx(α)Ry(β)Rz(γ) (see [`misalignment_matrix`]).
    Rotation,
}

/// The rotation/misalignment matrix of eq. 4 or eq. 5 from angles (α, β, γ) in rad.
pub fn misalignment_matrix(form: MisalignmentForm, a: [f64; 3]) -> Matrix3<f64> {
    let [al, be, ga] = a;
    match form {
        MisalignmentForm::SmallAngle => Matrix3::new(1.0, -ga, be, ga, 1.0, -al, -be, al, 1.0),
        MisalignmentForm::Rotation => {
            let (sa, ca) = al.sin_cos();
            let (sb, cb) = be.sin_cos();
            let (sg, cg) = ga.sin_cos();
            // Rx(α)·Ry(β)·Rz(γ). The paper's eq. 4 as printed swaps the first two entries of
            // rows 2 and 3, which is not orthonormal and does not linearise to its eq. 5; this
            // is the rotation both are meant to be.
            Matrix3::new(
                cb * cg,
                -cb * sg,
                sb,
                ca * sg + sa * sb * cg,
                ca * cg - sa * sb * sg,
                -sa * cb,
                sa * sg - ca * sb * cg,
                sa * cg + ca * sb * sg,
                ca * cb,
            )
        }
    }
}

/// True error parameters of one three-axis inertial sensor (one unit), SI units of the sensor
/// (`u` = m/s² for the accelerometer, rad/s for the gyroscope).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertialErrors {
    /// Static bias B per axis, u (added before the scale matrix, eq. 2).
    pub bias: [f64; 3],
    /// Scale factors s_xx, s_yy, s_zz (1 = nominal).
    pub scale: [f64; 3],
    /// Misalignment angles α, β, γ, rad (eqs. 4/5).
    pub misalignment_rad: [f64; 3],
    /// Which matrix form the angles build.
    pub misalignment_form: MisalignmentForm,
    /// Reference temperature of the drift polynomial, °C.
    pub temp_ref_c: f64,
    /// Temperature drift C(T) per axis: `c1·dT + c2·dT² + c3·dT³`, dT = T − temp_ref_c,
    /// coefficients in u/°C, u/°C², u/°C³.
    pub temp_coeffs: [[f64; 3]; 3],
    /// g-sensitivity G (row = output axis), u per m/s² of specific force (gyro only; zeros = off).
    pub g_sensitivity: [[f64; 3]; 3],
    /// Noise per axis.
    pub noise: [AxisNoise; 3],
}

impl InertialErrors {
    /// A perfect sensor: no bias, unit scale, no misalignment, drift or noise.
    pub fn ideal() -> Self {
        let quiet = AxisNoise {
            white_density: 0.0,
            bias_instability: 0.0,
            corr_time_s: [1.0, 1.0],
            poles: 1,
            random_walk: 0.0,
        };
        Self {
            bias: [0.0; 3],
            scale: [1.0; 3],
            misalignment_rad: [0.0; 3],
            misalignment_form: MisalignmentForm::SmallAngle,
            temp_ref_c: 25.0,
            temp_coeffs: [[0.0; 3]; 3],
            g_sensitivity: [[0.0; 3]; 3],
            noise: [quiet.clone(), quiet.clone(), quiet],
        }
    }

    /// The full matrix S = diag(scale)·R.
    pub fn s_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.scale))
            * misalignment_matrix(self.misalignment_form, self.misalignment_rad)
    }

    /// Offset O(T) = B + C(T) at temperature `t_c`, u.
    pub fn offset(&self, t_c: f64) -> Vector3<f64> {
        let d = t_c - self.temp_ref_c;
        Vector3::from_fn(|i, _| {
            let c = self.temp_coeffs[i];
            self.bias[i] + d * (c[0] + d * (c[1] + d * c[2]))
        })
    }

    /// Deterministic part of the output for true input `x` (u), specific force `f` (m/s²) and
    /// temperature `t_c` (°C): `S (x + O(T) + G f)`.
    pub fn deterministic(&self, x: &Vector3<f64>, f: &Vector3<f64>, t_c: f64) -> Vector3<f64> {
        let g = Matrix3::from_fn(|r, c| self.g_sensitivity[r][c]);
        self.s_matrix() * (x + self.offset(t_c) + g * f)
    }
}

/// [`InertialErrors`] with its matrices precomputed for the per-sample path.
#[derive(Clone, Debug)]
pub struct CompiledErrors {
    s: Matrix3<f64>,
    sg: Matrix3<f64>,
    g_used: bool,
    bias: Vector3<f64>,
    temp_ref_c: f64,
    c: [[f64; 3]; 3],
}

impl CompiledErrors {
    /// Precompute `S` and `S·G`.
    pub fn new(e: &InertialErrors) -> Self {
        let s = e.s_matrix();
        let g = Matrix3::from_fn(|r, c| e.g_sensitivity[r][c]);
        Self {
            s,
            sg: s * g,
            g_used: g.iter().any(|&v| v != 0.0),
            bias: Vector3::from(e.bias),
            temp_ref_c: e.temp_ref_c,
            c: e.temp_coeffs,
        }
    }

    /// Same as [`InertialErrors::deterministic`].
    #[inline]
    pub fn apply(&self, x: &Vector3<f64>, f: &Vector3<f64>, t_c: f64) -> Vector3<f64> {
        let d = t_c - self.temp_ref_c;
        let o = Vector3::from_fn(|i, _| {
            let c = self.c[i];
            self.bias[i] + d * (c[0] + d * (c[1] + d * c[2]))
        });
        let mut y = self.s * (x + o);
        if self.g_used {
            y += self.sg * f;
        }
        y
    }
}

/// Per-unit spread (1σ of a zero-mean normal) of the deterministic errors and the fixed noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorSpread {
    /// 1σ of the static bias, u.
    pub bias_sigma: f64,
    /// 1σ of the scale-factor error (fraction: 0.01 = 1 %).
    pub scale_sigma: f64,
    /// 1σ of each misalignment angle, degrees.
    pub misalignment_sigma_deg: f64,
    /// Matrix form of the misalignment.
    pub misalignment_form: MisalignmentForm,
    /// Reference temperature of the drift polynomial, °C.
    pub temp_ref_c: f64,
    /// 1σ of the drift coefficients c1, c2, c3 (u/°C, u/°C², u/°C³).
    pub temp_coeff_sigma: [f64; 3],
    /// 1σ of each g-sensitivity element, u per m/s² (0 = not modelled).
    pub g_sensitivity_sigma: f64,
    /// Noise of x, y, z (not drawn: every unit gets these values).
    pub noise: [AxisNoise; 3],
}

impl ErrorSpread {
    /// Draw one unit's parameters.
    pub fn draw<R: Rng>(&self, rng: &mut R) -> InertialErrors {
        let mut n = || rng.sample::<f64, _>(StandardNormal);
        let bias = [0; 3].map(|_| self.bias_sigma * n());
        let scale = [0; 3].map(|_| 1.0 + self.scale_sigma * n());
        let misalignment_rad = [0; 3].map(|_| self.misalignment_sigma_deg.to_radians() * n());
        let temp_coeffs = [0; 3].map(|_| {
            [
                self.temp_coeff_sigma[0] * n(),
                self.temp_coeff_sigma[1] * n(),
                self.temp_coeff_sigma[2] * n(),
            ]
        });
        let g_sensitivity = [0; 3].map(|_| [0; 3].map(|_| self.g_sensitivity_sigma * n()));
        InertialErrors {
            bias,
            scale,
            misalignment_rad,
            misalignment_form: self.misalignment_form,
            temp_ref_c: self.temp_ref_c,
            temp_coeffs,
            g_sensitivity,
            noise: self.noise.clone(),
        }
    }
}

fn noise3(white: [f64; 3], drift: [f64; 3], tc: [f64; 2]) -> [AxisNoise; 3] {
    [0, 1, 2].map(|i| AxisNoise {
        white_density: white[i],
        bias_instability: drift[i],
        corr_time_s: tc,
        poles: 4,
        random_walk: 0.0,
    })
}

/// Default accelerometer spread (sources in `crates/sim/README.md`): Table IV noise and drift,
/// MMA8451Q datasheet offset ±20 mg, sensitivity ±2.64 %, tempco ±0.15 mg/°C, taken as 3σ.
pub fn default_accel_spread() -> ErrorSpread {
    let mg = 9.80665e-3;
    ErrorSpread {
        bias_sigma: 20.0 * mg / 3.0,
        scale_sigma: 0.0264 / 3.0,
        misalignment_sigma_deg: 0.6 / 3.0,
        misalignment_form: MisalignmentForm::SmallAngle,
        temp_ref_c: 25.0,
        temp_coeff_sigma: [0.15 * mg / 3.0, 0.0, 0.0],
        g_sensitivity_sigma: 0.0,
        noise: noise3(
            [0.00150, 0.00110, 0.00205],
            [0.00017, 0.00014, 0.00011],
            [5.0, 2000.0],
        ),
    }
}

/// Default gyroscope spread (sources in `crates/sim/README.md`): Table IV noise and drift,
/// ITG-3200 ZRO ±40 °/s, SF ±6 %, cross-axis ±2 % (1.15°), taken as 3σ; cubic temperature drift.
pub fn default_gyro_spread() -> ErrorSpread {
    let dps = core::f64::consts::PI / 180.0;
    ErrorSpread {
        bias_sigma: 40.0 * dps / 3.0,
        scale_sigma: 0.06 / 3.0,
        misalignment_sigma_deg: 1.15 / 3.0,
        misalignment_form: MisalignmentForm::SmallAngle,
        temp_ref_c: 25.0,
        // ≈ 1 °/s (1σ) of drift between 5 and 55 °C, cubic as in Fig. 11
        temp_coeff_sigma: [0.02 * dps, 5e-4 * dps, 2e-5 * dps],
        g_sensitivity_sigma: 0.0,
        noise: noise3(
            [0.00012, 0.00009, 0.00008],
            [0.00004, 0.00005, 0.00002],
            [5.0, 2000.0],
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_angle_matrix_is_linearised_rotation() {
        let a = [1e-3, -2e-3, 3e-3];
        let r = misalignment_matrix(MisalignmentForm::Rotation, a);
        let s = misalignment_matrix(MisalignmentForm::SmallAngle, a);
        assert!((r - s).abs().max() < 1e-5);
        assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-12);
    }

    #[test]
    fn offset_is_bias_plus_cubic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let e = default_gyro_spread().draw(&mut rng);
        let o = e.offset(35.0);
        let c = e.temp_coeffs[1];
        let want = e.bias[1] + 10.0 * c[0] + 100.0 * c[1] + 1000.0 * c[2];
        assert!((o[1] - want).abs() < 1e-15);
        assert_eq!(e.offset(25.0), Vector3::from(e.bias));
    }

    use rand::SeedableRng;
}
