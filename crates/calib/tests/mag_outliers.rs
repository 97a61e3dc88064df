//! The default ("robust") magnetometer fit under gross outliers: spikes on a real hand-rotated
//! recording (LSM9DS1) must not move the calibration, and past the tolerated fraction the fit
//! refuses instead of reporting a collapsed correction as a good one.

mod common;

use calib::mag;
use common::{read_csv, rng, triples};
use nalgebra::Vector3;
use rand::Rng;

const FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/mag_lsm9ds1.csv");

fn clean() -> Vec<[f64; 3]> {
    let (h, c) = read_csv(FILE);
    triples(&h, &c, ["mx", "my", "mz"])
}

/// Replaces `frac` of the samples by spikes of `size` times the data's extent around its centre.
fn spiked(x: &[[f64; 3]], frac: f64, size: f64, seed: u64) -> (Vec<[f64; 3]>, Vec<bool>) {
    let mut r = rng(seed);
    let extent = 3000.0;
    let mut out = x.to_vec();
    let mut bad = vec![false; x.len()];
    let k = ((frac * x.len() as f64).round() as usize).max(1);
    let mut placed = 0;
    while placed < k {
        let i = r.random_range(0..x.len());
        if bad[i] {
            continue;
        }
        bad[i] = true;
        placed += 1;
        for a in 0..3 {
            out[i][a] = x[i][a] + size * extent * (r.random::<f64>() * 2.0 - 1.0);
        }
    }
    (out, bad)
}

/// RMS angle (degrees) between the good samples' calibrated directions under two fits: what a
/// heading computed from the calibrated field would differ by.
fn rms_angle_deg(a: &mag::MagFit, b: &mag::MagFit, x: &[[f64; 3]]) -> f64 {
    let (ca, cb) = (a.triad.correction().unwrap(), b.triad.correction().unwrap());
    let s: f64 = x
        .iter()
        .map(|m| {
            let m = Vector3::from(*m);
            (ca * m - a.triad.b).angle(&(cb * m - b.triad.b)).powi(2)
        })
        .sum();
    (s / x.len() as f64).sqrt().to_degrees()
}

/// Spread of the clean samples under a fit (what the user's good data look like after `apply`).
fn spread_on(f: &mag::MagFit, x: &[[f64; 3]]) -> f64 {
    let c = f.triad.correction().unwrap();
    let n: Vec<f64> = x
        .iter()
        .map(|m| (c * Vector3::from(*m) - f.triad.b).norm())
        .collect();
    mag::relative_spread(&n)
}

#[test]
fn spikes_up_to_five_percent_do_not_move_the_fit() {
    let x = clean();
    let reference = mag::fit_robust(&x, None).unwrap();
    let good = spread_on(&reference, &x);
    for frac in [0.01, 0.05, 0.1] {
        for size in [3.0, 10.0] {
            for seed in 0..4 {
                let (y, bad) = spiked(&x, frac, size, seed);
                let fit = mag::fit_robust(&y, None).unwrap_or_else(|e| {
                    panic!("{frac} spikes of {size}× (seed {seed}): refused: {e}")
                });
                let kept: Vec<[f64; 3]> = x
                    .iter()
                    .zip(&bad)
                    .filter(|(_, b)| !**b)
                    .map(|(m, _)| *m)
                    .collect();
                let s = spread_on(&fit, &kept);
                let angle = rms_angle_deg(&fit, &reference, &kept);
                eprintln!(
                    "{frac} × {size}: spread of the good samples {:.3} % (clean fit {:.3} %), {angle:.3}° from the clean fit, rejected {}",
                    100.0 * s,
                    100.0 * good,
                    fit.rejected
                );
                // The good samples calibrate as well as without spikes: their spread within 10 %
                // of the clean fit's and their directions within 0.5° of it (the clean spread,
                // 2 %, is itself about 1.1°). A collapsed fit has a tiny spread but directions
                // tens of degrees off; one that followed the spikes has a large spread.
                assert!(
                    s < 1.1 * good && s > 0.9 * good,
                    "{frac} × {size} seed {seed}: {s} vs {good}"
                );
                assert!(angle < 0.5, "{frac} × {size} seed {seed}: {angle}°");
                assert!(fit.rejected >= bad.iter().filter(|b| **b).count() / 2);
            }
        }
    }
}

#[test]
fn a_single_absurd_sample_does_not_move_the_fit() {
    let x = clean();
    let reference = mag::fit_robust(&x, None).unwrap();
    let mut y = x.clone();
    y[10] = [1e9, 1e9, 1e9];
    let fit = mag::fit_robust(&y, None).unwrap();
    let mut kept = x.clone();
    kept.remove(10);
    assert!(spread_on(&fit, &kept) < 1.05 * spread_on(&reference, &kept));
    assert!(rms_angle_deg(&fit, &reference, &kept) < 0.1);
    assert!(fit.rejected >= 1);
    // The reported spread is the kept samples', not one inflated by the spike.
    assert!(
        fit.spread < 1.05 * reference.spread,
        "{} vs {}",
        fit.spread,
        reference.spread
    );
}

#[test]
fn past_the_tolerated_fraction_the_fit_refuses() {
    let x = clean();
    let (y, _) = spiked(&x, 0.3, 10.0, 1);
    let e = mag::fit_robust(&y, None).unwrap_err().to_string();
    assert!(e.contains("gross outliers"), "{e}");
}

/// A recording that rests in one pose for most of its length (here 1.5 times the rotation's
/// samples, with the sensor's noise) keeps every rotation sample: no sample of a clean recording
/// is a gross outlier because most of the others sit in one place.
#[test]
fn a_long_rest_in_one_pose_sets_no_rotation_sample_aside() {
    let x = clean();
    let mut r = rng(7);
    let mut y = x.clone();
    let rest = x[0];
    for _ in 0..(3 * x.len() / 2) {
        y.push(std::array::from_fn(|a| {
            rest[a] + 5.0 * (r.random::<f64>() - 0.5)
        }));
    }
    let fit = mag::fit_robust(&y, None).unwrap();
    assert!(
        fit.rejected <= x.len() / 100,
        "{} of {} set aside",
        fit.rejected,
        y.len()
    );
}
