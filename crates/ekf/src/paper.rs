//! The paper's filter (Höflinger et al. 2013, section V, Fig. 28, after its ref. \[27\]).
//!
//! A strapdown quaternion attitude Θ is integrated from the bias-corrected gyro Ω̂ = Ω − δΩ. A
//! 6-state Kalman filter on the orientation error δΘ and the gyro-bias error δΩ takes as
//! measurement the difference Θᴿ − Θ between the accelerometer/magnetometer reference
//! orientation and Θ, but only while the accelerometer is static (‖a‖ ≈ g). After each update
//! the estimated errors are fed back (Θ̂ = Θ − δΘ, bias corrected), so with no static samples
//! Θ̂ = Θ and Ω̂ = Ω as the paper notes. A magnetometer reading whose norm or dip angle deviates
//! from the reference is replaced by a substitute field vector (the reference field seen from
//! the current attitude), which removes its heading information. Velocity and position are
//! integrated from the navigation-frame acceleration; the velocity is reset to zero (ZUPT)
//! whenever the stance detector (the paper: ‖Ω‖ below a threshold) fires.
//!
//! Without a magnetometer (e.g. the PyShoe and x-io data) Θᴿ has no heading: only the
//! roll/pitch part of Θᴿ − Θ is used.

use crate::mag::{MagConfig, MagReference};
use nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};

/// Paper-filter parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperConfig {
    /// Gyroscope white-noise density driving δΘ (rad/s/√Hz).
    pub gyro_noise: f64,
    /// Gyroscope bias random-walk density driving δΩ (rad/s²/√Hz).
    pub gyro_bias_walk: f64,
    /// Initial orientation-error standard deviation (rad).
    pub init_att_std: f64,
    /// Initial gyro-bias standard deviation (rad/s).
    pub init_gyro_bias_std: f64,
    /// ‖a‖ counts as static when within this distance of g (m/s²).
    pub static_tol: f64,
    /// Standard deviation of the roll/pitch part of Θᴿ (rad).
    pub tilt_std: f64,
    /// Magnetic disturbance test and heading noise; used when samples carry a field.
    pub mag: MagConfig,
    /// Also require the stance detector to flag the sample before using Θᴿ. The paper gates
    /// on ‖a‖ ≈ g only; during swing ‖a‖ crosses g many times, and each crossing then pulls
    /// the attitude towards a wrong reference.
    pub reference_in_stance_only: bool,
}

impl Default for PaperConfig {
    fn default() -> Self {
        let dt: f64 = 1.0 / 200.0;
        Self {
            gyro_noise: 0.5f64.to_radians() * dt.sqrt(),
            gyro_bias_walk: 1e-5,
            init_att_std: 1f64.to_radians(),
            init_gyro_bias_std: 0.3f64.to_radians(),
            static_tol: 0.3,
            tilt_std: 2f64.to_radians(),
            mag: MagConfig::default(),
            reference_in_stance_only: true,
        }
    }
}

/// State of the paper's filter.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperFilter {
    /// Position (m).
    pub pos: Vector3<f64>,
    /// Velocity (m/s).
    pub vel: Vector3<f64>,
    /// Corrected attitude Θ̂ (body to navigation).
    pub q_nb: UnitQuaternion<f64>,
    /// Gyro bias estimate (rad/s), subtracted from Ω.
    pub gyro_bias: Vector3<f64>,
    /// Covariance of [δΘ, δΩ].
    pub cov: SMatrix<f64, 6, 6>,
    gravity: f64,
    cfg: PaperConfig,
    mag_ref: Option<MagReference>,
    /// Count of magnetometer samples replaced by the substitute vector.
    pub mag_disturbed: usize,
}

impl PaperFilter {
    /// Prefetch hint for the whole filter state (see `OnlineTracker::prefetch`).
    pub(crate) fn prefetch(&self) {
        crate::prefetch::line(&self.pos);
        crate::prefetch::slice(self.cov.as_slice());
        crate::prefetch::line(&self.cfg);
        crate::prefetch::line(&self.mag_ref);
    }

    /// Filter at the origin, at rest, with attitude `q_nb` and local gravity `gravity` (m/s²).
    pub fn new(q_nb: UnitQuaternion<f64>, gravity: f64, cfg: PaperConfig) -> Self {
        let mut d = SVector::<f64, 6>::zeros();
        for i in 0..3 {
            d[i] = cfg.init_att_std * cfg.init_att_std;
            d[3 + i] = cfg.init_gyro_bias_std * cfg.init_gyro_bias_std;
        }
        Self {
            pos: Vector3::zeros(),
            vel: Vector3::zeros(),
            q_nb,
            gyro_bias: Vector3::zeros(),
            cov: SMatrix::from_diagonal(&d),
            gravity,
            cfg,
            mag_ref: None,
            mag_disturbed: 0,
        }
    }

    /// Sets the initial gyro-bias estimate (rad/s), e.g. the mean rate over an initial rest.
    pub fn set_gyro_bias(&mut self, b: Vector3<f64>) {
        self.gyro_bias = b;
    }

    /// Sets the magnetic reference (field norm, dip and direction at the start).
    pub fn set_mag_reference(&mut self, r: Option<MagReference>) {
        self.mag_ref = r;
    }

    /// One sample: attitude, orientation-KF predict and (if static) update, then velocity and
    /// position integration. `dt` in s, `acc` in m/s², `gyro` in rad/s, `mag` in µT; `stance`
    /// is the detector's flag for this sample.
    ///
    /// With `prev` = the previous sample's (specific force, angular rate), the step uses the
    /// mean rate for the attitude and the trapezoid rule for the acceleration.
    pub fn step(
        &mut self,
        prev: Option<(&Vector3<f64>, &Vector3<f64>)>,
        acc: &Vector3<f64>,
        gyro: &Vector3<f64>,
        mag: Option<&Vector3<f64>>,
        dt: f64,
        stance: bool,
    ) {
        let (w, a_n_prev) = match prev {
            Some((a0, g0)) => ((gyro + g0) * 0.5 - self.gyro_bias, Some(self.q_nb * a0)),
            None => (gyro - self.gyro_bias, None),
        };
        self.q_nb *= UnitQuaternion::from_scaled_axis(w * dt);
        let r = *self.q_nb.to_rotation_matrix().matrix();

        // δΘ̇ = −R δΩ (nav-frame orientation error driven by the bias error).
        let b = r * (-dt);
        let p = &mut self.cov;
        let r0 = p.fixed_rows::<3>(0) + b * p.fixed_rows::<3>(3);
        p.fixed_rows_mut::<3>(0).copy_from(&r0);
        let c0 = p.fixed_columns::<3>(0) + p.fixed_columns::<3>(3) * b.transpose();
        p.fixed_columns_mut::<3>(0).copy_from(&c0);
        let (qg, qb) = (
            self.cfg.gyro_noise * self.cfg.gyro_noise * dt,
            self.cfg.gyro_bias_walk * self.cfg.gyro_bias_walk * dt,
        );
        for i in 0..3 {
            p[(i, i)] += qg;
            p[(3 + i, 3 + i)] += qb;
        }

        let an = acc.norm();
        let gate = stance || !self.cfg.reference_in_stance_only;
        if gate && (an - self.gravity).abs() < self.cfg.static_tol {
            self.reference_update(acc, mag);
        }

        let f_n = self.q_nb * acc;
        let f_n = match a_n_prev {
            Some(p) => (f_n + p) * 0.5,
            None => f_n,
        };
        let a_n = f_n - Vector3::new(0.0, 0.0, self.gravity);
        self.pos += self.vel * dt + a_n * (0.5 * dt * dt);
        self.vel += a_n * dt;
    }

    /// ZUPT (Fig. 29): the foot is still, so the velocity is reset.
    pub fn zupt(&mut self) {
        self.vel = Vector3::zeros();
    }

    /// Measurement Θᴿ − Θ as a rotation vector in the navigation frame, with per-axis
    /// variances; heading only when a usable field is present.
    fn reference_update(&mut self, acc: &Vector3<f64>, mag: Option<&Vector3<f64>>) {
        let up_pred = self.q_nb * acc.normalize();
        // Shortest rotation taking the predicted up direction onto nav z: the tilt part of Θᴿ−Θ.
        let c = up_pred.cross(&Vector3::z());
        let s = c.norm();
        let tilt = if s > 1e-12 {
            c * (s.atan2(up_pred.z) / s)
        } else {
            Vector3::zeros()
        };
        let tv = self.cfg.tilt_std * self.cfg.tilt_std;
        let mut y = Vector3::new(tilt.x, tilt.y, 0.0);
        let mut var = Vector3::new(tv, tv, f64::INFINITY);
        if let (Some(m), Some(r)) = (mag, self.mag_ref) {
            let (field, ok) = r.field_or_substitute(m, &self.q_nb, &self.cfg.mag);
            if !ok {
                self.mag_disturbed += 1;
            }
            y.z = r.heading_residual(&field, &self.q_nb);
            var.z = self.cfg.mag.heading_std * self.cfg.mag.heading_std;
        }
        // Sequential scalar updates (H = [I 0] row by row); skipped axes have infinite variance.
        for i in 0..3 {
            if !var[i].is_finite() {
                continue;
            }
            let s = self.cov[(i, i)] + var[i];
            let pht: SVector<f64, 6> = self.cov.column(i).into_owned();
            let k = pht / s;
            self.cov -= k * pht.transpose();
            let dx = k * y[i];
            let dth = Vector3::new(dx[0], dx[1], dx[2]);
            self.q_nb = UnitQuaternion::from_scaled_axis(dth) * self.q_nb;
            self.gyro_bias += Vector3::new(dx[3], dx[4], dx[5]);
            // Later axes see the corrected attitude: shift their residual accordingly.
            for j in i + 1..3 {
                y[j] -= dth[j];
            }
        }
        let sym = (self.cov + self.cov.transpose()) * 0.5;
        self.cov = sym;
    }
}
