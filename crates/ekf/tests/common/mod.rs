//! Shared test helpers: a synthetic foot-mounted walk with exact truth, and a CSV loader for the
//! copied PyShoe trials.

#![allow(dead_code)]

use ekf::ImuSample;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const G: f64 = 9.80665;

/// Minimum-jerk profile s(u), s'(u), s''(u) for u in [0, 1].
fn min_jerk(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    (
        10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5),
        30.0 * u.powi(2) - 60.0 * u.powi(3) + 30.0 * u.powi(4),
        60.0 * u - 180.0 * u.powi(2) + 120.0 * u.powi(3),
    )
}

/// Truth of one sample.
#[derive(Clone, Copy, Debug)]
pub struct Truth {
    pub pos: Vector3<f64>,
    pub vel: Vector3<f64>,
}

/// Parameters of the synthetic walk.
pub struct WalkSpec {
    pub rate_hz: f64,
    pub strides: usize,
    pub stride_len: f64,
    pub stance_s: f64,
    pub swing_s: f64,
    /// Heading change per stride (rad), applied during swing.
    pub turn: f64,
    pub gyro_noise: f64,
    pub acc_noise: f64,
    pub gyro_bias: Vector3<f64>,
    pub seed: u64,
    /// Sensor mounting: rotation from sensor to foot frame.
    pub mount: UnitQuaternion<f64>,
    /// Earth magnetic field in the navigation frame (µT); `None` = no magnetometer.
    pub mag_field: Option<Vector3<f64>>,
    /// Magnetometer white noise per sample (µT).
    pub mag_noise: f64,
    /// A field disturbance (µT, navigation frame) added between two times (s).
    pub mag_disturbance: Option<(f64, f64, Vector3<f64>)>,
}

impl Default for WalkSpec {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            strides: 20,
            stride_len: 1.2,
            stance_s: 0.5,
            swing_s: 0.6,
            turn: 0.0,
            gyro_noise: 0.005,
            acc_noise: 0.02,
            gyro_bias: Vector3::zeros(),
            seed: 7,
            // PyShoe-like: sensor z axis points down.
            mount: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            mag_field: None,
            mag_noise: 0.3,
            mag_disturbance: None,
        }
    }
}

/// A walk of `strides` strides, each a stance followed by a swing in which the foot moves
/// `stride_len` forward on a minimum-jerk profile, lifts 0.1 m, pitches by up to ±0.5 rad, sways by 0.15 rad
/// and turns by `turn`. Starts and ends with 1 s at rest.
pub fn walk(spec: &WalkSpec) -> (Vec<ImuSample>, Vec<Truth>) {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let ng = Normal::new(0.0, spec.gyro_noise).unwrap();
    let na = Normal::new(0.0, spec.acc_noise).unwrap();
    let period = spec.stance_s + spec.swing_s;
    let t_end = 1.0 + spec.strides as f64 * period + 1.0;
    let n = (t_end * spec.rate_hz) as usize;
    let mut imu = Vec::with_capacity(n);
    let mut truth = Vec::with_capacity(n);
    let r_fs = spec.mount.to_rotation_matrix();
    for k in 0..n {
        let t = k as f64 / spec.rate_hz;
        // Which stride, and where in its swing.
        let tt = t - 1.0;
        let (i, u) = if tt < 0.0 {
            (0usize, 0.0)
        } else {
            let i = (tt / period).floor() as usize;
            if i >= spec.strides {
                (spec.strides, 0.0)
            } else {
                let local = tt - i as f64 * period - spec.stance_s;
                (i, (local / spec.swing_s).clamp(0.0, 1.0))
            }
        };
        let swinging = tt >= 0.0 && i < spec.strides && u > 0.0 && u < 1.0;
        // Position and heading at the start of stride i.
        let mut p0 = Vector3::zeros();
        let mut psi0 = 0.0;
        for _ in 0..i.min(spec.strides) {
            // Each stride moves along the mean heading of its swing (turn spread on the profile).
            // Exact integration below is done on the profile; start points are accumulated the
            // same way so that positions are continuous.
            p0 += stride_delta(psi0, spec, 1.0);
            psi0 += spec.turn;
        }
        let (s, sd, sdd) = min_jerk(u);
        let ds = 1.0 / spec.swing_s;
        let (b, bd, bdd) = bump(u);
        let psi = psi0 + spec.turn * s;
        let psid = spec.turn * sd * ds;
        // Pitch: toe down after push-off, toe up before heel strike; roll: a small sway. Their
        // rates never vanish together during swing, as on a real foot.
        let (pa, pad) = pitch(u);
        let theta = 0.8 * pa;
        let thetad = 0.8 * pad * ds;
        let phi = 0.15 * b;
        let phid = 0.15 * bd * ds;
        let pos = if swinging || (i < spec.strides && u >= 1.0) {
            p0 + stride_delta(psi0, spec, u)
        } else {
            p0
        };
        let dir = Vector3::new(psi.cos(), psi.sin(), 0.0);
        let perp = Vector3::new(-psi.sin(), psi.cos(), 0.0);
        let speed = spec.stride_len * sd * ds;
        let accel_along = spec.stride_len * sdd * ds * ds;
        let h = 0.1;
        let vel = dir * speed + Vector3::new(0.0, 0.0, h * bd * ds);
        let acc =
            dir * accel_along + perp * (speed * psid) + Vector3::new(0.0, 0.0, h * bdd * ds * ds);
        let pos = pos + Vector3::new(0.0, 0.0, h * b);
        let (vel, acc) = if swinging {
            (vel, acc)
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), theta);
        let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), phi);
        let r_nf = Rotation3::from_axis_angle(&Vector3::z_axis(), psi) * ry * rx;
        // R = Rz(ψ)·Ry(θ)·Rx(φ)  ⇒  ω_body = Rxᵀ Ryᵀ ẑ ψ̇ + Rxᵀ ŷ θ̇ + x̂ φ̇.
        let omega_f = if swinging {
            rx.inverse() * (ry.inverse() * Vector3::z() * psid + Vector3::y() * thetad)
                + Vector3::x() * phid
        } else {
            Vector3::zeros()
        };
        let r_ns = r_nf * r_fs;
        let f_n = acc + Vector3::new(0.0, 0.0, G);
        let f_s = r_ns.inverse() * f_n;
        let w_s = r_fs.inverse() * omega_f;
        let noise3 = |d: &Normal<f64>, rng: &mut ChaCha8Rng| {
            Vector3::new(d.sample(rng), d.sample(rng), d.sample(rng))
        };
        let a_meas = f_s + noise3(&na, &mut rng);
        let g_meas = w_s + spec.gyro_bias + noise3(&ng, &mut rng);
        let mut sample = ImuSample::new(t, a_meas, g_meas);
        // Noise for the magnetometer is drawn only when there is one, so that walks without it
        // keep their random sequence.
        if let Some(field) = spec.mag_field {
            let nm = Normal::new(0.0, spec.mag_noise).unwrap();
            let d = match spec.mag_disturbance {
                Some((t0, t1, d)) if t >= t0 && t < t1 => d,
                _ => Vector3::zeros(),
            };
            sample.mag = Some(r_ns.inverse() * (field + d) + noise3(&nm, &mut rng));
        }
        imu.push(sample);
        truth.push(Truth { pos, vel });
    }
    (imu, truth)
}

/// Smooth 0 → 1 → 0 bump on [0, 1] with its derivatives (sin⁴ profile: the second
/// derivative is continuous too, so the specific force has no jumps at lift-off and landing).
fn bump(u: f64) -> (f64, f64, f64) {
    let pi = std::f64::consts::PI;
    let (s, c) = (pi * u).sin_cos();
    (
        s.powi(4),
        4.0 * pi * s.powi(3) * c,
        4.0 * pi * pi * (3.0 * s * s * c * c - s.powi(4)),
    )
}

/// Pitch profile sin(2πu)·sin²(πu) (zero with zero rate at both ends) and its derivative.
fn pitch(u: f64) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let (a, b) = ((2.0 * pi * u).sin(), (pi * u).sin().powi(2));
    let (ad, bd) = (2.0 * pi * (2.0 * pi * u).cos(), pi * (2.0 * pi * u).sin());
    (a * b, ad * b + a * bd)
}

/// Horizontal displacement after swing fraction `u` of a stride starting at heading psi0.
fn stride_delta(psi0: f64, spec: &WalkSpec, u: f64) -> Vector3<f64> {
    // ∫ L s'(v) [cos ψ(v), sin ψ(v)] dv, ψ(v) = psi0 + turn·s(v); Simpson with 200 intervals.
    let m = 200;
    let f = |v: f64| {
        let (s, sd, _) = min_jerk(v);
        let psi = psi0 + spec.turn * s;
        Vector3::new(psi.cos(), psi.sin(), 0.0) * (spec.stride_len * sd)
    };
    let hstep = u / m as f64;
    let mut acc = f(0.0) + f(u);
    for j in 1..m {
        let w = if j % 2 == 1 { 4.0 } else { 2.0 };
        acc += f(j as f64 * hstep) * w;
    }
    acc * (hstep / 3.0)
}

/// Loads a PyShoe trial copied into tests/data (t, ax.., gx.., x, y, z columns).
pub fn load_pyshoe(name: &str) -> (Vec<ImuSample>, Vec<Vector3<f64>>) {
    let path = format!("{}/tests/data/{name}.csv", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let idx = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let ids = ["t", "ax", "ay", "az", "gx", "gy", "gz", "x", "y", "z"].map(idx);
    let mut imu = Vec::new();
    let mut reference = Vec::new();
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
        let c = |i: usize| v[ids[i]];
        imu.push(ImuSample::new(
            c(0),
            Vector3::new(c(1), c(2), c(3)),
            Vector3::new(c(4), c(5), c(6)),
        ));
        reference.push(Vector3::new(c(7), c(8), c(9)));
    }
    (imu, reference)
}
