//! Smooth scalar profiles with analytic derivatives, the building blocks of every trajectory.
//!
//! All profiles are at least C2: value, rate and acceleration are continuous, and the rate and
//! acceleration vanish at the ends of their windows, so that profiles joined end to end (or clamped
//! outside their window) stay C2. The `_c3` variants also have zero jerk at their ends (C3). That is what makes integrated specific force and angular rate reproduce position
//! and attitude exactly.

/// A scalar and its first two time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet {
    /// Value.
    pub v: f64,
    /// First derivative (per second).
    pub d: f64,
    /// Second derivative (per second²).
    pub dd: f64,
}

impl Jet {
    /// A constant.
    pub const fn constant(v: f64) -> Self {
        Self { v, d: 0.0, dd: 0.0 }
    }
}

/// Minimum-jerk step `s(u) = 10u³ − 15u⁴ + 6u⁵` on `u ∈ [0, 1]`: returns `(s, ds/du, d²s/du²)`.
pub fn min_jerk(u: f64) -> (f64, f64, f64) {
    let u2 = u * u;
    let w = 1.0 - u;
    (
        u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * w * w,
        60.0 * u * w * (1.0 - 2.0 * u),
    )
}

/// `∫₀ᵘ s(x) dx = 2.5u⁴ − 3u⁵ + u⁶` of the minimum-jerk step (for integrated rate ramps).
pub fn min_jerk_integral(u: f64) -> f64 {
    let u2 = u * u;
    u2 * u2 * (2.5 - 3.0 * u + u2)
}

/// Bump `b(u) = 64 u³ (1 − u)³` on `u ∈ [0, 1]` (peak 1 at `u = ½`): returns `(b, db/du, d²b/du²)`.
pub fn bump(u: f64) -> (f64, f64, f64) {
    let w = u * (1.0 - u);
    let dw = 1.0 - 2.0 * u;
    (
        64.0 * w * w * w,
        192.0 * w * w * dw,
        64.0 * (6.0 * w * dw * dw - 6.0 * w * w),
    )
}

/// Septic "smootherstep" `s(u) = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷`: also zero jerk at both ends (C3
/// joins). Returns `(s, ds/du, d²s/du²)`.
pub fn smoother_step(u: f64) -> (f64, f64, f64) {
    let w = 1.0 - u;
    let uw = u * w;
    let u2 = u * u;
    (
        u2 * u2 * (35.0 - 84.0 * u + 70.0 * u2 - 20.0 * u2 * u),
        140.0 * uw * uw * uw,
        420.0 * uw * uw * (1.0 - 2.0 * u),
    )
}

/// C3 bump `b(u) = 256 u⁴ (1 − u)⁴` (peak 1 at `u = ½`): returns `(b, db/du, d²b/du²)`.
pub fn bump_c3(u: f64) -> (f64, f64, f64) {
    let w = u * (1.0 - u);
    let dw = 1.0 - 2.0 * u;
    (
        256.0 * w * w * w * w,
        1024.0 * w * w * w * dw,
        256.0 * (12.0 * w * w * dw * dw - 8.0 * w * w * w),
    )
}

/// Minimum-jerk step from `a` (before `t0`) to `b` (after `t1`), as a function of time `t` (s).
///
/// `t1 > t0` is required (callers validate durations).
pub fn step(t: f64, t0: f64, t1: f64, a: f64, b: f64) -> Jet {
    step_with(min_jerk, t, t0, t1, a, b)
}

/// [`step`] with a C3 [`smoother_step`] instead of the minimum-jerk quintic.
pub fn step_c3(t: f64, t0: f64, t1: f64, a: f64, b: f64) -> Jet {
    step_with(smoother_step, t, t0, t1, a, b)
}

fn step_with(shape: fn(f64) -> (f64, f64, f64), t: f64, t0: f64, t1: f64, a: f64, b: f64) -> Jet {
    if t <= t0 {
        return Jet::constant(a);
    }
    if t >= t1 {
        return Jet::constant(b);
    }
    let inv = 1.0 / (t1 - t0);
    let (s, ds, dds) = shape((t - t0) * inv);
    let h = b - a;
    Jet {
        v: a + h * s,
        d: h * ds * inv,
        dd: h * dds * inv * inv,
    }
}

/// Bump of height `amp` on `[t0, t1]`, zero outside, as a function of time `t` (s).
pub fn pulse(t: f64, t0: f64, t1: f64, amp: f64) -> Jet {
    pulse_with(bump, t, t0, t1, amp)
}

/// [`pulse`] with the C3 [`bump_c3`].
pub fn pulse_c3(t: f64, t0: f64, t1: f64, amp: f64) -> Jet {
    pulse_with(bump_c3, t, t0, t1, amp)
}

fn pulse_with(shape: fn(f64) -> (f64, f64, f64), t: f64, t0: f64, t1: f64, amp: f64) -> Jet {
    if t <= t0 || t >= t1 {
        return Jet::constant(0.0);
    }
    let inv = 1.0 / (t1 - t0);
    let (b, db, ddb) = shape((t - t0) * inv);
    Jet {
        v: amp * b,
        d: amp * db * inv,
        dd: amp * ddb * inv * inv,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_derivatives(f: impl Fn(f64) -> (f64, f64, f64)) {
        let h = 1e-6;
        for i in 1..100 {
            let u = f64::from(i) / 100.0;
            let (_, d, dd) = f(u);
            let num_d = (f(u + h).0 - f(u - h).0) / (2.0 * h);
            let num_dd = (f(u + h).1 - f(u - h).1) / (2.0 * h);
            assert!((d - num_d).abs() < 1e-7, "u={u}: {d} vs {num_d}");
            assert!((dd - num_dd).abs() < 1e-6, "u={u}: {dd} vs {num_dd}");
        }
    }

    #[test]
    fn min_jerk_and_bump_derivatives_are_consistent() {
        check_derivatives(min_jerk);
        check_derivatives(bump);
        check_derivatives(smoother_step);
        check_derivatives(bump_c3);
        check_derivatives(|u| (min_jerk_integral(u), min_jerk(u).0, min_jerk(u).1));
    }

    #[test]
    fn ends_are_flat_to_second_order() {
        assert_eq!(min_jerk(0.0), (0.0, 0.0, 0.0));
        assert_eq!(min_jerk(1.0), (1.0, 0.0, 0.0));
        assert_eq!(bump(0.0), (0.0, 0.0, 0.0));
        assert_eq!(bump(1.0), (0.0, 0.0, -0.0));
        assert_eq!(bump(0.5).0, 1.0);
        assert!((min_jerk_integral(1.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn step_in_time_scales_derivatives() {
        let j = step(1.5, 1.0, 3.0, 2.0, 6.0);
        let (s, ds, dds) = min_jerk(0.25);
        assert!((j.v - (2.0 + 4.0 * s)).abs() < 1e-15);
        assert!((j.d - 4.0 * ds / 2.0).abs() < 1e-15);
        assert!((j.dd - 4.0 * dds / 4.0).abs() < 1e-15);
        assert_eq!(step(0.0, 1.0, 3.0, 2.0, 6.0), Jet::constant(2.0));
        assert_eq!(step(9.0, 1.0, 3.0, 2.0, 6.0), Jet::constant(6.0));
    }
}
