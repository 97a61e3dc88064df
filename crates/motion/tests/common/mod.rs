//! Independent checks shared by the tests: finite differences and a strapdown integrator.

#![allow(dead_code)]

use motion::{Motion, TruthSample, sample_grid};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest deviations between analytic and central-difference derivatives.
#[derive(Debug, Default)]
pub struct DiffErrors {
    pub vel: f64,
    pub f_b: f64,
    pub omega: f64,
}

/// Compares `vel`, `f_b` and `omega_b` with central differences of `pos`, `vel` and `q_nb` at
/// `n` seeded random times. Step 1 µs: rounding error ~1e-9, truncation ~1e-12; within 1 µs of a
/// C2 joint (jerk jumps by at most ~10³ m/s³) the acceleration difference is off by ≤ 1e-3 m/s².
pub fn diff_errors(m: &dyn Motion, gravity: f64, n: usize, seed: u64) -> DiffErrors {
    let h = 1e-6;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut e = DiffErrors::default();
    for _ in 0..n {
        let t = rng.random_range(2.0 * h..m.duration_s() - 2.0 * h);
        let (a, s, b) = (m.sample(t - h), m.sample(t), m.sample(t + h));
        let vel = (b.pos - a.pos) / (2.0 * h);
        let acc = (b.vel - a.vel) / (2.0 * h);
        let f_b = s
            .q_nb
            .inverse_transform_vector(&(acc + Vector3::new(0.0, 0.0, gravity)));
        let omega = (a.q_nb.inverse() * b.q_nb).scaled_axis() / (2.0 * h);
        e.vel = e.vel.max((vel - s.vel).norm());
        e.f_b = e.f_b.max((f_b - s.f_b).norm());
        e.omega = e.omega.max((omega - s.omega_b).norm());
    }
    e
}

/// Largest position (m) and attitude (rad) errors of strapdown integration.
#[derive(Debug, Default)]
pub struct StrapdownErrors {
    pub pos: f64,
    pub att: f64,
    pub samples: usize,
}

struct State {
    q: Quaternion<f64>,
    v: Vector3<f64>,
    p: Vector3<f64>,
}

fn deriv(s: &State, w: &Vector3<f64>, f: &Vector3<f64>, g: f64) -> State {
    let qn = UnitQuaternion::new_normalize(s.q);
    State {
        q: s.q * Quaternion::from_imag(*w) * 0.5,
        v: qn * f - Vector3::new(0.0, 0.0, g),
        p: s.v,
    }
}

fn add(s: &State, d: &State, h: f64) -> State {
    State {
        q: s.q + d.q * h,
        v: s.v + d.v * h,
        p: s.p + d.p * h,
    }
}

/// Integrates `omega_b` and `f_b` sampled at `rate_hz` from the first sample's state, with RK4
/// steps over two sample intervals (start, middle and end samples, no other information), and
/// compares with the truth at every step.
pub fn strapdown(m: &dyn Motion, rate_hz: f64, gravity: f64) -> StrapdownErrors {
    let samples: Vec<TruthSample> = sample_grid(m, rate_hz).collect();
    let s0 = &samples[0];
    let mut st = State {
        q: *s0.q_nb.quaternion(),
        v: s0.vel,
        p: s0.pos,
    };
    let mut e = StrapdownErrors {
        samples: samples.len(),
        ..Default::default()
    };
    for k in (0..samples.len().saturating_sub(2)).step_by(2) {
        let (a, b, c) = (&samples[k], &samples[k + 1], &samples[k + 2]);
        let h = c.t - a.t;
        let k1 = deriv(&st, &a.omega_b, &a.f_b, gravity);
        let k2 = deriv(&add(&st, &k1, h / 2.0), &b.omega_b, &b.f_b, gravity);
        let k3 = deriv(&add(&st, &k2, h / 2.0), &b.omega_b, &b.f_b, gravity);
        let k4 = deriv(&add(&st, &k3, h), &c.omega_b, &c.f_b, gravity);
        let q = st.q + (k1.q + k2.q * 2.0 + k3.q * 2.0 + k4.q) * (h / 6.0);
        st = State {
            q: *UnitQuaternion::new_normalize(q).quaternion(),
            v: st.v + (k1.v + k2.v * 2.0 + k3.v * 2.0 + k4.v) * (h / 6.0),
            p: st.p + (k1.p + k2.p * 2.0 + k3.p * 2.0 + k4.p) * (h / 6.0),
        };
        e.pos = e.pos.max((st.p - c.pos).norm());
        e.att = e
            .att
            .max((UnitQuaternion::new_normalize(st.q).inverse() * c.q_nb).angle());
    }
    e
}
