//! Zero-velocity-aided error-state EKF (OpenShoe/pyshoe family) with bias states.
//!
//! Error state δx = [δp, δv, δθ, δb_a, δb_g] (15), closed-loop: every measurement update is
//! injected into the nominal state and the error reset to zero. Attitude error is in the
//! navigation frame: R_true = (I + \[δθ\]×) R̂. Noise parameters are continuous-time densities so
//! that the filter behaves the same at 200 Hz and 640 Hz.

use crate::mag::{MagConfig, MagReference};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// 15 × 15 covariance.
pub type Cov15 = SMatrix<f64, 15, 15>;
/// 15-element error state.
pub type Err15 = SVector<f64, 15>;

const P: usize = 0;
const V: usize = 3;
const TH: usize = 6;
const BA: usize = 9;
const BG: usize = 12;

/// ESKF parameters. The defaults are pyshoe/OpenShoe's noise values converted to densities
/// at their 200 Hz rate, plus OpenShoe's bias priors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EskfConfig {
    /// Accelerometer white-noise density driving velocity (m/s²/√Hz).
    pub acc_noise: f64,
    /// Gyroscope white-noise density driving attitude (rad/s/√Hz).
    pub gyro_noise: f64,
    /// Accelerometer bias random-walk density (m/s³/√Hz).
    pub acc_bias_walk: f64,
    /// Gyroscope bias random-walk density (rad/s²/√Hz).
    pub gyro_bias_walk: f64,
    /// Initial position standard deviation (m).
    pub init_pos_std: f64,
    /// Initial velocity standard deviation (m/s).
    pub init_vel_std: f64,
    /// Initial roll/pitch standard deviation (rad).
    pub init_tilt_std: f64,
    /// Initial heading standard deviation (rad); heading is defined as 0 at the start.
    pub init_yaw_std: f64,
    /// Initial accelerometer bias standard deviation (m/s²).
    pub init_acc_bias_std: f64,
    /// Initial gyroscope bias standard deviation (rad/s).
    pub init_gyro_bias_std: f64,
    /// Zero-velocity pseudo-measurement standard deviation (m/s).
    pub zupt_std: f64,
    /// Zero-angular-rate update standard deviation (rad/s) during stance, or `None` for off.
    pub zaru_std: Option<f64>,
    /// Magnetometer heading updates while the field is undisturbed, or `None` for off.
    pub mag: Option<MagConfig>,
    /// Longest time (s) whose covariance propagation is taken in one step between measurement
    /// updates; 0 propagates it every sample. The navigation state is always integrated every
    /// sample; only P waits, and its transitions over the wait are summed (first order, as a
    /// filter at 1/`cov_step_max_s` Hz would take them). Every update first applies what waits,
    /// so where updates come every sample (stance) nothing changes. Default 1/160 s: groups of
    /// 4 samples during swing at 640 Hz, and none at 200 Hz, where two samples are longer.
    pub cov_step_max_s: f64,
    /// Shortest time (s) between two stance updates (ZUPT, and ZARU if on) in the batch and
    /// online drivers: a stance sample closer than this to the last update is not an update.
    /// 0 updates on every stance sample. Default 1/320 s: every other stance sample at 640 Hz,
    /// every one at 200 Hz.
    pub zupt_min_interval_s: f64,
}

impl Default for EskfConfig {
    fn default() -> Self {
        // pyshoe: per-step σ 0.5 m/s² and 0.5 °/s at dt = 1/200 s; density = σ·√dt.
        let dt: f64 = 1.0 / 200.0;
        Self {
            acc_noise: 0.5 * dt.sqrt(),
            gyro_noise: 0.5f64.to_radians() * dt.sqrt(),
            acc_bias_walk: 1e-4,
            gyro_bias_walk: 1e-5,
            init_pos_std: 1e-5,
            init_vel_std: 1e-5,
            init_tilt_std: 0.1f64.to_radians(),
            init_yaw_std: 0.1f64.to_radians(),
            init_acc_bias_std: 0.3,
            // OpenShoe's 0.3 °/s let false ZUPTs corrupt the bias on the PyShoe data (mean
            // ARMSE-2D 0.104 → 0.084 m with this value); a large turn-on bias is instead taken
            // from the initial rest (see `TrackConfig::gyro_bias_from_rest`).
            init_gyro_bias_std: 3e-4,
            zupt_std: 0.01,
            zaru_std: None,
            mag: None,
            cov_step_max_s: 1.0 / 160.0,
            zupt_min_interval_s: 1.0 / 320.0,
        }
    }
}

/// Filter state: nominal navigation state, sensor biases and error covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct Eskf {
    /// Position (m).
    pub pos: Vector3<f64>,
    /// Velocity (m/s).
    pub vel: Vector3<f64>,
    /// Attitude (body to navigation).
    pub q_nb: UnitQuaternion<f64>,
    /// Accelerometer bias (m/s²), subtracted from the measurement.
    pub acc_bias: Vector3<f64>,
    /// Gyroscope bias (rad/s), subtracted from the measurement.
    pub gyro_bias: Vector3<f64>,
    /// Error covariance, without the steps in `pending` (see [`Eskf::covariance`]).
    pub(crate) cov: Cov15,
    /// Covariance steps the navigation state has taken and `cov` not yet.
    pending: Pending,
    /// Time since the last ZUPT (s).
    since_zupt_s: f64,
    gravity_n: Vector3<f64>,
    cfg: EskfConfig,
    mag_ref: Option<MagReference>,
}

/// Summed first-order transitions of the samples whose covariance propagation waits: N = Σ Nᵢ
/// (the blocks of [`Transition::Step`]) over `dt` = Σ dtᵢ; `dt` 0 when nothing waits.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    dt: f64,
    a_th: Matrix3<f64>,
    b: Matrix3<f64>,
}

impl Pending {
    fn step(&self) -> Transition {
        Transition::Step {
            a_th: self.a_th,
            b: self.b,
            dt: self.dt,
        }
    }

    fn none() -> Self {
        Self {
            dt: 0.0,
            a_th: Matrix3::zeros(),
            b: Matrix3::zeros(),
        }
    }
}

/// Replaces every column x of `p` by F·x, F = I + N with the ESKF's sparse blocks
/// N[p,v] = dt·I, N[v,θ] = `a` (skew-symmetric: its diagonal is not read), N[v,b_a] =
/// N[θ,b_g] = `b`.
fn apply_f(p: &mut Cov15, dt: f64, a: &Matrix3<f64>, b: &Matrix3<f64>) {
    f_times_columns(p.as_mut_slice(), dt, a, b, false);
}

/// F·M on the columns of the column-major 15 × 15 `m` (F as in [`apply_f`]): rows p, v, θ of
/// every column change. With `upper`, only what the upper triangle of F M Fᵀ reads is formed
/// (rows v from column v on, rows θ from column θ on); the other rows keep M's values.
/// Inlined so that `upper` is a constant in each caller's loop.
#[inline(always)]
fn f_times_columns(m: &mut [f64], dt: f64, a: &Matrix3<f64>, b: &Matrix3<f64>, upper: bool) {
    // a·x for skew a: its diagonal is zero, so two products per row instead of three.
    let skew_mul = |x: [f64; 3]| {
        [
            a[(0, 1)] * x[1] + a[(0, 2)] * x[2],
            a[(1, 0)] * x[0] + a[(1, 2)] * x[2],
            a[(2, 0)] * x[0] + a[(2, 1)] * x[1],
        ]
    };
    let mat_mul = |x: [f64; 3]| {
        [
            b[(0, 0)] * x[0] + b[(0, 1)] * x[1] + b[(0, 2)] * x[2],
            b[(1, 0)] * x[0] + b[(1, 1)] * x[1] + b[(1, 2)] * x[2],
            b[(2, 0)] * x[0] + b[(2, 1)] * x[1] + b[(2, 2)] * x[2],
        ]
    };
    for (c, col) in m.chunks_exact_mut(15).enumerate() {
        let blk = |o: usize| [col[o], col[o + 1], col[o + 2]];
        let (x0, x1, x2, x3, x4) = (blk(P), blk(V), blk(TH), blk(BA), blk(BG));
        for i in 0..3 {
            col[P + i] = x0[i] + x1[i] * dt;
        }
        if !upper || c >= V {
            let (ax, bx) = (skew_mul(x2), mat_mul(x3));
            for i in 0..3 {
                col[V + i] = x1[i] + ax[i] + bx[i];
            }
        }
        if !upper || c >= TH {
            let bx = mat_mul(x4);
            for i in 0..3 {
                col[TH + i] = x2[i] + bx[i];
            }
        }
    }
}

/// The linearised error-state transition of one step, kept so that an RTS smoother can rebuild
/// F and Q without storing them (see [`crate::smooth`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transition {
    /// A strapdown step of `dt` s: F = I + N with N\[p,v\] = dt·I, N\[v,θ\] = `a_th`,
    /// N\[v,b_a\] = N\[θ,b_g\] = `b`.
    Step {
        /// −dt·\[f_n\]× (s).
        a_th: Matrix3<f64>,
        /// −dt·R_nb (s).
        b: Matrix3<f64>,
        /// Step (s).
        dt: f64,
    },
    /// A gap of `dt` s without data: F = I, Q grown as in [`Eskf::inflate_for_gap`].
    Gap {
        /// Gap length (s).
        dt: f64,
        /// Velocity uncertainty added (m/s).
        vel_std: f64,
    },
    /// No step (a repeated sample): F = I, Q = 0.
    Hold,
}

/// P ← F P Fᵀ + Q for the step `tr`.
pub(crate) fn predict_cov(c: &EskfConfig, p: &mut Cov15, tr: &Transition) {
    match *tr {
        Transition::Step { a_th, b, dt } => {
            propagate_in_place(p, dt, &a_th, &b);
            let q = [
                (V, c.acc_noise * c.acc_noise * dt),
                (TH, c.gyro_noise * c.gyro_noise * dt),
                (BA, c.acc_bias_walk * c.acc_bias_walk * dt),
                (BG, c.gyro_bias_walk * c.gyro_bias_walk * dt),
            ];
            for (o, v) in q {
                for i in 0..3 {
                    p[(o + i, o + i)] += v;
                }
            }
        }
        Transition::Gap { dt, vel_std } => {
            for i in 0..3 {
                p[(P + i, P + i)] += (vel_std * dt) * (vel_std * dt);
                p[(V + i, V + i)] += c.acc_noise * c.acc_noise * dt + vel_std * vel_std;
                p[(TH + i, TH + i)] += c.gyro_noise * c.gyro_noise * dt;
            }
        }
        Transition::Hold => {}
    }
}

/// M ← F·M for the step `tr` (the smoother's gain needs F·P alone).
pub(crate) fn apply_transition(m: &mut Cov15, tr: &Transition) {
    if let Transition::Step { a_th, b, dt } = tr {
        apply_f(m, *dt, a_th, b);
    }
}

/// P ← F P Fᵀ in place, F = I + N as in [`apply_f`], with `a` skew-symmetric (its diagonal is
/// not read). Only the upper triangle is computed, then mirrored, so that P stays exactly
/// symmetric. M = F·P changes rows p, v, θ of each column; P' = M·Fᵀ changes columns p, v, θ,
/// each by a few multiples of other columns (axpy on contiguous column-major storage). Of M
/// only what the upper triangle of P' reads is formed: rows p, v, θ of columns θ, b_a, b_g,
/// rows p, v of columns v and rows p of columns p. ≈ 490 multiplications against ≈ 7,000 for
/// a dense F P Fᵀ, with no temporaries and no transposes.
fn propagate_in_place(p: &mut Cov15, dt: f64, a: &Matrix3<f64>, b: &Matrix3<f64>) {
    let m = p.as_mut_slice();
    // M = F·P on the rows the upper triangle of P' needs.
    f_times_columns(m, dt, a, b, true);
    // Column j of P' (j in block p, v, θ) = column j of M + Σ_k M[:, k]·F[j, k] (k ≠ j), on the
    // rows of the upper triangle's blocks. Block p reads the old block v, block v the old θ and
    // b_a, block θ the old b_g: in this order every read is of a column not yet rewritten.
    // Split borrows keep it index-check free.
    let (pv, rest) = m.split_at_mut(TH * 15);
    let (th, bias) = rest.split_at_mut(BA * 15 - TH * 15);
    let (ba, bg) = bias.split_at(BG * 15 - BA * 15);
    let (pp, vv) = pv.split_at_mut(V * 15);
    let (t0, t1, t2) = columns3(th);
    let (a0, a1, a2) = columns3(ba);
    let (g0, g1, g2) = columns3(bg);
    {
        let (v0, v1, v2) = columns3(vv);
        let (p0, p1, p2) = columns3_mut(pp);
        for (dst, src) in [(p0, v0), (p1, v1), (p2, v2)] {
            for (x, y) in dst[..V].iter_mut().zip(src) {
                *x += dt * y;
            }
        }
    }
    let (v0, v1, v2) = columns3_mut(vv);
    let ts = [t0, t1, t2];
    for (i, dst) in [v0, v1, v2].into_iter().enumerate() {
        // The two θ columns that a's zero diagonal leaves.
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        let (cj, ck, tj, tk) = (a[(i, j)], a[(i, k)], ts[j], ts[k]);
        let (d0, d1, d2) = (b[(i, 0)], b[(i, 1)], b[(i, 2)]);
        let src = tj.iter().zip(tk).zip(a0.iter().zip(a1).zip(a2));
        for (x, ((xj, xk), ((y0, y1), y2))) in dst[..TH].iter_mut().zip(src) {
            *x += cj * xj + ck * xk + d0 * y0 + d1 * y1 + d2 * y2;
        }
    }
    let (t0, t1, t2) = columns3_mut(th);
    for (i, dst) in [t0, t1, t2].into_iter().enumerate() {
        let (d0, d1, d2) = (b[(i, 0)], b[(i, 1)], b[(i, 2)]);
        for (x, ((y0, y1), y2)) in dst[..BA].iter_mut().zip(g0.iter().zip(g1).zip(g2)) {
            *x += d0 * y0 + d1 * y1 + d2 * y2;
        }
    }
    mirror_upper(p.as_mut_slice());
}

/// The three 15-element columns of a column-major 15 × 3 block.
fn columns3(s: &[f64]) -> (&[f64], &[f64], &[f64]) {
    let (c0, rest) = s.split_at(15);
    let (c1, c2) = rest.split_at(15);
    (c0, c1, &c2[..15])
}

/// Mutable [`columns3`].
fn columns3_mut(s: &mut [f64]) -> (&mut [f64], &mut [f64], &mut [f64]) {
    let (c0, rest) = s.split_at_mut(15);
    let (c1, c2) = rest.split_at_mut(15);
    (c0, c1, &mut c2[..15])
}

/// Copies the upper triangle of a column-major 15 × 15 matrix onto its lower triangle.
fn mirror_upper(m: &mut [f64]) {
    for c in 0..15 {
        for r in c + 1..15 {
            m[c * 15 + r] = m[r * 15 + c];
        }
    }
}

/// Rotation by the rotation vector `v` (rad): exp(v/2) as a unit quaternion, as
/// `UnitQuaternion::from_scaled_axis` gives it. A strapdown step at 640 Hz turns by less than
/// 0.06 rad (the gyro's 2000 °/s), where the half-angle series through the 6th power is exact
/// to below an ulp (the next terms are < 2e-17); it needs neither the norm's square root nor
/// sin/cos, which were 1.4 % of the daemon's time.
fn exp_rotation(v: Vector3<f64>) -> UnitQuaternion<f64> {
    let t2 = v.norm_squared();
    if t2 >= 0.06 * 0.06 {
        return UnitQuaternion::from_scaled_axis(v);
    }
    // With h = θ/2: cos h = 1 − h²/2 + h⁴/24 − h⁶/720, sin h / θ = (1 − h²/6 + h⁴/120 −
    // h⁶/5040) / 2.
    let h2 = 0.25 * t2;
    let c = 1.0 + h2 * (-1.0 / 2.0 + h2 * (1.0 / 24.0 - h2 * (1.0 / 720.0)));
    let k = 0.5 * (1.0 + h2 * (-1.0 / 6.0 + h2 * (1.0 / 120.0 - h2 * (1.0 / 5040.0))));
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::from_parts(c, v * k))
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl Eskf {
    /// Prefetch hint for the whole filter state (see `OnlineTracker::prefetch`).
    pub(crate) fn prefetch(&self) {
        crate::prefetch::line(&self.pos);
        crate::prefetch::line(&self.gyro_bias);
        crate::prefetch::slice(self.cov.as_slice());
        crate::prefetch::line(&self.gravity_n);
        crate::prefetch::line(&self.cfg);
        crate::prefetch::line(&self.mag_ref);
    }

    /// Filter at the origin, at rest, with attitude `q_nb` and local gravity `gravity` (m/s²).
    pub fn new(q_nb: UnitQuaternion<f64>, gravity: f64, cfg: EskfConfig) -> Self {
        let mut d = Err15::zeros();
        let sq = |x: f64| x * x;
        for i in 0..3 {
            d[P + i] = sq(cfg.init_pos_std);
            d[V + i] = sq(cfg.init_vel_std);
            d[BA + i] = sq(cfg.init_acc_bias_std);
            d[BG + i] = sq(cfg.init_gyro_bias_std);
        }
        d[TH] = sq(cfg.init_tilt_std);
        d[TH + 1] = sq(cfg.init_tilt_std);
        d[TH + 2] = sq(cfg.init_yaw_std);
        Self {
            pos: Vector3::zeros(),
            vel: Vector3::zeros(),
            q_nb,
            acc_bias: Vector3::zeros(),
            gyro_bias: Vector3::zeros(),
            cov: Cov15::from_diagonal(&d),
            pending: Pending::none(),
            since_zupt_s: f64::INFINITY,
            gravity_n: Vector3::new(0.0, 0.0, -gravity),
            cfg,
            mag_ref: None,
        }
    }

    /// The error covariance, with every step the navigation state has taken.
    pub fn covariance(&self) -> Cov15 {
        let mut p = self.cov;
        if self.pending.dt > 0.0 {
            predict_cov(&self.cfg, &mut p, &self.pending.step());
        }
        p
    }

    /// Applies the covariance steps that wait (see [`EskfConfig::cov_step_max_s`]).
    pub fn flush_covariance(&mut self) {
        if self.pending.dt > 0.0 {
            predict_cov(&self.cfg, &mut self.cov, &self.pending.step());
            self.pending = Pending::none();
        }
    }

    /// Sets the initial gyro-bias estimate (rad/s), e.g. the mean rate over an initial rest.
    pub fn set_gyro_bias(&mut self, b: Vector3<f64>) {
        self.gyro_bias = b;
    }

    /// Sets the magnetic reference used by heading updates (see [`EskfConfig::mag`]).
    pub fn set_mag_reference(&mut self, r: Option<MagReference>) {
        self.mag_ref = r;
    }

    /// Strapdown mechanisation and covariance propagation over `dt` (s) with the sample's
    /// specific force `acc` (m/s²) and angular rate `gyro` (rad/s), held over the step.
    pub fn propagate(&mut self, acc: &Vector3<f64>, gyro: &Vector3<f64>, dt: f64) {
        self.propagate_from(None, acc, gyro, dt);
    }

    /// Like [`propagate`](Self::propagate), but with the previous sample `prev` = (specific
    /// force, angular rate) as well: the attitude uses the mean rate and the navigation-frame
    /// acceleration the mean of both ends (trapezoid), second-order accurate for
    /// instantaneous samples.
    pub fn propagate_from(
        &mut self,
        prev: Option<(&Vector3<f64>, &Vector3<f64>)>,
        acc: &Vector3<f64>,
        gyro: &Vector3<f64>,
        dt: f64,
    ) -> Transition {
        let f = acc - self.acc_bias;
        let (w, f_n_prev) = match prev {
            Some((a0, g0)) => (
                (gyro + g0) * 0.5 - self.gyro_bias,
                Some(self.q_nb * (a0 - self.acc_bias)),
            ),
            None => (gyro - self.gyro_bias, None),
        };
        self.q_nb *= exp_rotation(w * dt);
        let r = *self.q_nb.to_rotation_matrix().matrix();
        let f_n = r * f;
        let a = match f_n_prev {
            Some(p) => (f_n + p) * 0.5,
            None => f_n,
        } + self.gravity_n;
        self.pos += self.vel * dt + a * (0.5 * dt * dt);
        self.vel += a * dt;

        // F = I + dt·Fc with Fc blocks: δṗ = δv, δv̇ = −[f_n]×δθ − R δb_a, δθ̇ = −R δb_g.
        let (a_th, b) = (skew(&f_n) * (-dt), r * (-dt));
        self.since_zupt_s += dt;
        self.defer(a_th, b, dt);
        Transition::Step { a_th, b, dt }
    }

    /// Adds one sample's covariance step to those that wait, applying them first if the sum
    /// would exceed `cov_step_max_s`, and all of them once it is reached. A step that waits
    /// alone is applied with its own values, so that P's bits are those of propagating every
    /// sample whenever groups hold one sample (as at 200 Hz).
    fn defer(&mut self, a_th: Matrix3<f64>, b: Matrix3<f64>, dt: f64) {
        let max = self.cfg.cov_step_max_s;
        if self.pending.dt > 0.0 && self.pending.dt + dt > max * (1.0 + 1e-9) {
            self.flush_covariance();
        }
        if self.pending.dt > 0.0 {
            self.pending.dt += dt;
            self.pending.a_th += a_th;
            self.pending.b += b;
        } else {
            self.pending = Pending { dt, a_th, b };
        }
        if self.pending.dt >= max * (1.0 - 1e-9) {
            self.flush_covariance();
        }
    }

    /// Adds the uncertainty of `dt` seconds without inertial data (a long gap in the
    /// recording): velocity and attitude grow as their noise densities integrate, and the
    /// velocity additionally by `vel_std` (m/s) because the motion during the gap is unknown.
    pub fn inflate_for_gap(&mut self, dt: f64, vel_std: f64) -> Transition {
        self.flush_covariance();
        self.since_zupt_s += dt;
        let tr = Transition::Gap { dt, vel_std };
        predict_cov(&self.cfg, &mut self.cov, &tr);
        tr
    }

    /// The configuration.
    pub fn config(&self) -> &EskfConfig {
        &self.cfg
    }

    /// Update with a measurement y = δx[o..o+3] + noise of variance `var` (per axis).
    fn update3(&mut self, o: usize, y: Vector3<f64>, var: f64) {
        self.flush_covariance();
        let s = self.cov.fixed_view::<3, 3>(o, o) + Matrix3::identity() * var;
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        // H = [0 … I … 0] selects three states, so P Hᵀ is three columns of P and the gain
        // K = P Hᵀ S⁻¹; the downdate P − K H P = P − K (P Hᵀ)ᵀ is a rank-3 update, done column
        // by column on the contiguous storage, then the lower triangle is mirrored from the
        // upper so that P stays exactly symmetric.
        let m = self.cov.as_mut_slice();
        let mut hs = [0.0; 45];
        hs.copy_from_slice(&m[o * 15..o * 15 + 45]);
        let mut ks = [0.0; 45];
        let mut dx = Err15::zeros();
        {
            let (h0, h1, h2) = columns3(&hs);
            for j in 0..3 {
                let (s0, s1, s2) = (s_inv[(0, j)], s_inv[(1, j)], s_inv[(2, j)]);
                let kj = &mut ks[j * 15..j * 15 + 15];
                for (k, ((a, b), c)) in kj.iter_mut().zip(h0.iter().zip(h1).zip(h2)) {
                    *k = a * s0 + b * s1 + c * s2;
                }
                for (d, k) in dx.iter_mut().zip(kj.iter()) {
                    *d += k * y[j];
                }
            }
        }
        let (k0, k1, k2) = columns3(&ks);
        for (c, col) in m.chunks_exact_mut(15).enumerate() {
            let (h0, h1, h2) = (hs[c], hs[15 + c], hs[30 + c]);
            // Only the upper triangle (rows ..= c of column c): the lower one is mirrored from
            // it below, so computing it too only cost time (the ZUPT runs on every stance
            // sample). Zipped iterators (no index checks) let the compiler vectorise.
            let n = c + 1;
            for (((x, a), b), d) in col[..n]
                .iter_mut()
                .zip(&k0[..n])
                .zip(&k1[..n])
                .zip(&k2[..n])
            {
                *x -= a * h0 + b * h1 + d * h2;
            }
        }
        mirror_upper(m);
        self.inject(&dx);
    }

    /// Update with a scalar measurement y = δx[i] + noise of variance `var`.
    fn update1(&mut self, i: usize, y: f64, var: f64) {
        self.flush_covariance();
        let s = self.cov[(i, i)] + var;
        if s <= 0.0 {
            return;
        }
        let pht: Err15 = self.cov.column(i).into_owned();
        let k = pht / s;
        self.cov -= k * pht.transpose();
        self.symmetrise();
        self.inject(&(k * y));
    }

    fn symmetrise(&mut self) {
        // Whole-matrix form: vectorises, unlike an element loop over one triangle.
        self.cov = (self.cov + self.cov.transpose()) * 0.5;
    }

    fn inject(&mut self, dx: &Err15) {
        self.pos += dx.fixed_rows::<3>(P);
        self.vel += dx.fixed_rows::<3>(V);
        let dth: Vector3<f64> = dx.fixed_rows::<3>(TH).into_owned();
        self.q_nb = exp_rotation(dth) * self.q_nb;
        self.acc_bias += dx.fixed_rows::<3>(BA);
        self.gyro_bias += dx.fixed_rows::<3>(BG);
    }

    /// Whether a stance update is due: at least `zupt_min_interval_s` since the last ZUPT.
    pub fn zupt_due(&self) -> bool {
        self.since_zupt_s >= self.cfg.zupt_min_interval_s * (1.0 - 1e-9)
    }

    /// Zero-velocity update: the foot is at rest.
    pub fn zupt(&mut self) {
        self.since_zupt_s = 0.0;
        let var = self.cfg.zupt_std * self.cfg.zupt_std;
        self.update3(V, -self.vel, var);
    }

    /// Zero-angular-rate update with the raw gyro sample `gyro` (rad/s), if enabled.
    pub fn zaru(&mut self, gyro: &Vector3<f64>) {
        if let Some(std) = self.cfg.zaru_std {
            // At rest ω_true = 0, so the bias-corrected rate ω − b̂ equals δb_g = b_true − b̂.
            self.update3(BG, gyro - self.gyro_bias, std * std);
        }
    }

    /// Magnetometer heading update with field `mag` (µT), if enabled, a reference is set and
    /// the field passes the disturbance test. Returns whether the update was applied.
    pub fn mag_heading(&mut self, mag: &Vector3<f64>) -> bool {
        let (Some(cfg), Some(r)) = (self.cfg.mag, self.mag_ref) else {
            return false;
        };
        if !r.undisturbed(mag, &self.q_nb, &cfg) {
            return false;
        }
        let y = r.heading_residual(mag, &self.q_nb);
        self.update1(TH + 2, y, cfg.heading_std * cfg.heading_std);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full-rank SPD covariance with every cross term non-zero.
    fn spd(seed: u64) -> Cov15 {
        let mut s = seed;
        let l = Cov15::from_fn(|_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        l * l.transpose() + Cov15::identity() * 0.1
    }

    #[test]
    fn series_rotation_is_the_exact_exponential() {
        let mut s = 7u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for i in 0..20_000 {
            // Magnitudes from 1e-9 rad up to past the series' range (0.06 rad).
            let mag = 10f64.powf(-9.0 + 8.2 * (i as f64 / 20_000.0));
            let dir = Vector3::new(next(), next(), next()).normalize();
            let v = dir * mag;
            let (a, b) = (exp_rotation(v), UnitQuaternion::from_scaled_axis(v));
            let d = (a.coords - b.coords).abs().max();
            assert!(d <= 4.0 * f64::EPSILON, "|v| = {mag:e}: differs by {d:e}");
            assert!((a.coords.norm() - 1.0).abs() <= 4.0 * f64::EPSILON);
        }
        assert_eq!(exp_rotation(Vector3::zeros()), UnitQuaternion::identity());
    }

    #[test]
    fn structured_prediction_is_the_dense_f_p_ft_plus_q() {
        let cfg = EskfConfig::default();
        let dt = 1.0 / 640.0;
        let f_n = Vector3::new(0.3, -1.2, 9.9);
        let r = *UnitQuaternion::from_euler_angles(0.2, -0.4, 1.3)
            .to_rotation_matrix()
            .matrix();
        let (a_th, b) = (skew(&f_n) * (-dt), r * (-dt));
        let mut f = Cov15::identity();
        f.fixed_view_mut::<3, 3>(P, V)
            .copy_from(&(Matrix3::identity() * dt));
        f.fixed_view_mut::<3, 3>(V, TH).copy_from(&a_th);
        f.fixed_view_mut::<3, 3>(V, BA).copy_from(&b);
        f.fixed_view_mut::<3, 3>(TH, BG).copy_from(&b);
        let mut q = Err15::zeros();
        for i in 0..3 {
            q[V + i] = cfg.acc_noise * cfg.acc_noise * dt;
            q[TH + i] = cfg.gyro_noise * cfg.gyro_noise * dt;
            q[BA + i] = cfg.acc_bias_walk * cfg.acc_bias_walk * dt;
            q[BG + i] = cfg.gyro_bias_walk * cfg.gyro_bias_walk * dt;
        }
        for seed in 1..20 {
            let p0 = spd(seed);
            let dense = f * p0 * f.transpose() + Cov15::from_diagonal(&q);
            let mut p = p0;
            predict_cov(&cfg, &mut p, &Transition::Step { a_th, b, dt });
            let err = (p - dense).abs().max() / dense.abs().max();
            assert!(err < 1e-14, "seed {seed}: relative error {err:e}");
            assert_eq!(p, p.transpose(), "seed {seed}: not exactly symmetric");
        }
    }

    /// A swing-then-stance walk at `rate` Hz: `n` samples turning and accelerating, with a ZUPT
    /// on every sample of each 0.4 s stance out of 1 s; returns the filter.
    fn walk(cov_step_max_s: f64, rate: f64, n: usize) -> Eskf {
        let cfg = EskfConfig {
            cov_step_max_s,
            ..EskfConfig::default()
        };
        let mut e = Eskf::new(UnitQuaternion::identity(), 9.81, cfg);
        let dt = 1.0 / rate;
        let mut prev: Option<(Vector3<f64>, Vector3<f64>)> = None;
        for k in 0..n {
            let t = k as f64 * dt;
            let stance = t.fract() < 0.4;
            let (acc, gyro) = if stance {
                (Vector3::new(0.0, 0.0, 9.81), Vector3::zeros())
            } else {
                (
                    Vector3::new(3.0 * (7.0 * t).sin(), 1.0, 9.81 + 4.0 * (5.0 * t).cos()),
                    Vector3::new(2.0 * (3.0 * t).cos(), -1.5, 0.8 * (9.0 * t).sin()),
                )
            };
            e.propagate_from(prev.as_ref().map(|(a, g)| (a, g)), &acc, &gyro, dt);
            if stance {
                e.zupt();
            }
            prev = Some((acc, gyro));
        }
        e
    }

    #[test]
    fn steps_that_wait_alone_give_the_per_sample_bits() {
        // At 200 Hz two samples are longer than 1/160 s: every step waits alone.
        let (grouped, each) = (walk(1.0 / 160.0, 200.0, 1000), walk(0.0, 200.0, 1000));
        assert_eq!(grouped.covariance(), each.covariance());
        assert_eq!((grouped.pos, grouped.vel), (each.pos, each.vel));
        assert_eq!(grouped.q_nb, each.q_nb);
    }

    #[test]
    fn grouped_covariance_steps_stay_close_to_the_per_sample_ones() {
        // 640 Hz, groups of 4 during swing; stop mid-swing, so that steps are waiting.
        let n = 640 * 3 + 501;
        let (grouped, each) = (walk(1.0 / 160.0, 640.0, n), walk(0.0, 640.0, n));
        assert!(
            grouped.pending.dt > 0.0,
            "the test should end with steps waiting"
        );
        let (pg, pe) = (grouped.covariance(), each.covariance());
        assert_eq!(pg, pg.transpose(), "not exactly symmetric");
        assert!(
            pg.symmetric_eigenvalues().min() > 0.0,
            "not positive definite"
        );
        // The summed transitions drop the second-order terms of each group (a 160 Hz filter's
        // discretisation): every standard deviation a user reads stays within 1 % of the
        // per-sample one, even in this swing of 2 rad/s whose velocity error grows to m/s
        // between ZUPTs. (Positions over a realistic walk: tests/tracking_cov_steps.rs.)
        for i in 0..15 {
            let r = pg[(i, i)].sqrt() / pe[(i, i)].sqrt() - 1.0;
            assert!(
                r.abs() < 0.01,
                "state {i}: standard deviation differs by {r:e}"
            );
        }
        // An update applies what waits first: the covariance it starts from is the same.
        let mut g = grouped.clone();
        g.flush_covariance();
        assert_eq!(g.cov, pg);
        assert_eq!(g.pending.dt, 0.0);
    }

    #[test]
    fn stance_updates_come_at_most_every_zupt_min_interval() {
        let rest = (Vector3::new(0.0, 0.0, 9.81), Vector3::zeros());
        for (rate, expect) in [
            (640.0, [true, false, true, false, true]),
            (200.0, [true; 5]),
        ] {
            let mut e = Eskf::new(UnitQuaternion::identity(), 9.81, EskfConfig::default());
            // Swing first: the first stance sample after it is always due.
            for _ in 0..10 {
                e.propagate(&rest.0, &rest.1, 1.0 / rate);
            }
            let due: Vec<bool> = (0..5)
                .map(|_| {
                    e.propagate(&rest.0, &rest.1, 1.0 / rate);
                    let d = e.zupt_due();
                    if d {
                        e.zupt();
                    }
                    d
                })
                .collect();
            assert_eq!(due, expect, "{rate} Hz");
        }
    }
}
