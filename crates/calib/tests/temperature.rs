//! Temperature drift spline (paper eq. 1, Fig. 11) on synthetic climate-chamber data.

mod common;

use calib::Error;
use calib::temperature;
use common::*;
use rand::Rng;

/// A realistic MEMS gyro drift over 5–55 °C: a few °/s, cubic-ish with a kink (not a polynomial).
fn drift(t: f64, axis: usize) -> f64 {
    let u = (t - 30.0) / 25.0;
    let base = [0.02, -0.015, 0.01][axis];
    base + 0.03 * u
        + [0.01, -0.02, 0.005][axis] * u * u
        + 0.008 * u.powi(3)
        + 0.004 * (3.0 * u).sin()
}

fn chamber(seed: u64, sigma: f64, n: usize) -> (Vec<f64>, Vec<[f64; 3]>) {
    let mut r = rng(seed);
    let mut t = Vec::new();
    let mut v = Vec::new();
    for i in 0..n {
        // A slow ramp 5 → 55 °C with sensor-temperature jitter.
        let tc = 5.0 + 50.0 * i as f64 / n as f64 + r.random_range(-0.05..0.05);
        t.push(tc);
        let truth = nalgebra::Vector3::new(drift(tc, 0), drift(tc, 1), drift(tc, 2));
        v.push(noisy(&mut r, truth, sigma));
    }
    (t, v)
}

#[test]
fn spline_recovers_drift_within_reported_error() {
    let sigma = 0.005; // rad/s per sample
    let (t, v) = chamber(1, sigma, 100_000);
    let f = temperature::fit(&t, &v, false).unwrap();
    for a in 0..3 {
        let ax = &f.axes[a];
        let mut worst = 0.0f64;
        for k in 0..=50 {
            let tc = 6.0 + 48.0 * k as f64 / 50.0;
            worst = worst.max((ax.spline.eval(tc) - drift(tc, a)).abs());
        }
        // Truth within 4 reported standard errors (plus a bias allowance of the same size for a
        // spline approximating a non-polynomial curve).
        assert!(
            worst < 4.0 * ax.max_std_error + 2e-4,
            "axis {a}: worst {worst}, se {}",
            ax.max_std_error
        );
        assert!(ax.after.rms < 0.1 * ax.before.rms, "axis {a}");
        // Cross-validation picked some interior knots: the kinked curve is not one cubic.
        assert!(
            !ax.spline.interior.is_empty(),
            "axis {a} knots {:?} cv {:?}",
            ax.spline.interior,
            ax.cv_rms
        );
    }
    // Outside the calibrated range: clamped to the end value and reported.
    let (b_hot, clamped) = f.bias(70.0);
    assert!(clamped);
    assert_eq!(b_hot, f.bias(f.t_max).0);
    assert!(!f.bias(30.0).1);
}

#[test]
fn relative_policy_removes_only_the_change() {
    let (t, v) = chamber(2, 0.002, 20_000);
    let f = temperature::fit(&t, &v, true).unwrap();
    let r = f.reference_c.unwrap();
    let (b, _) = f.bias(r);
    assert!(b.iter().all(|x| x.abs() < 1e-12));
}

#[test]
fn too_small_temperature_span_is_an_error() {
    let t: Vec<f64> = (0..1000).map(|i| 25.0 + i as f64 * 0.001).collect();
    let v = vec![[0.0; 3]; 1000];
    assert!(matches!(
        temperature::fit(&t, &v, false).unwrap_err(),
        Error::Degenerate(_)
    ));
    let mut t2: Vec<f64> = (0..1000).map(|i| 5.0 + i as f64 * 0.05).collect();
    t2[7] = f64::NAN;
    assert_eq!(
        temperature::fit(&t2, &v, false).unwrap_err(),
        Error::NonFinite {
            what: "temperature",
            index: 7
        }
    );
}
