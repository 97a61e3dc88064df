//! Synthetic data from known parameters, using the paper's model `measured = S (true + B)`.
#![allow(dead_code)]

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
        );
        if v.norm() > 1e-3 {
            return v.normalize();
        }
    }
}

pub fn rotation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    let axis = unit(rng);
    let angle = rng.random_range(0.0..std::f64::consts::PI);
    UnitQuaternion::from_scaled_axis(axis * angle)
}

/// A lower-triangular S (x axis = frame x, y axis in the x–y plane): the identifiable family of a
/// norm criterion. Scale errors ±3 %, non-orthogonality ±1°.
pub fn lower_s(rng: &mut ChaCha8Rng) -> Matrix3<f64> {
    let mut s = Matrix3::zeros();
    for i in 0..3 {
        s[(i, i)] = 1.0 + rng.random_range(-0.03..0.03);
        for j in 0..i {
            s[(i, j)] = rng.random_range(-0.017..0.017);
        }
    }
    s
}

/// A general S: lower-triangular errors times a small mounting rotation.
pub fn general_s(rng: &mut ChaCha8Rng) -> Matrix3<f64> {
    let r = UnitQuaternion::from_scaled_axis(unit(rng) * 0.05);
    lower_s(rng) * r.to_rotation_matrix().matrix()
}

pub fn offset(rng: &mut ChaCha8Rng, size: f64) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-size..size),
        rng.random_range(-size..size),
        rng.random_range(-size..size),
    )
}

pub fn noisy(rng: &mut ChaCha8Rng, v: Vector3<f64>, sigma: f64) -> [f64; 3] {
    let n = Normal::new(0.0, sigma).unwrap();
    [
        v.x + n.sample(rng),
        v.y + n.sample(rng),
        v.z + n.sample(rng),
    ]
}

/// Minimal CSV reader for the test data (comment lines `#`, a header, numeric cells).
pub fn read_csv(path: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut cols = vec![Vec::new(); header.len()];
    for l in lines {
        for (i, c) in l.split(',').enumerate() {
            cols[i].push(c.trim().parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    (header, cols)
}

pub fn col<'a>(h: &[String], c: &'a [Vec<f64>], name: &str) -> &'a [f64] {
    &c[h.iter().position(|x| x == name).unwrap()]
}

pub fn triples(h: &[String], c: &[Vec<f64>], names: [&str; 3]) -> Vec<[f64; 3]> {
    let (a, b, d) = (
        col(h, c, names[0]),
        col(h, c, names[1]),
        col(h, c, names[2]),
    );
    (0..a.len()).map(|i| [a[i], b[i], d[i]]).collect()
}

/// Two-sided binomial tolerance: `k` standard deviations of a proportion over `n` trials.
pub fn binomial_tol(p: f64, n: usize, k: f64) -> f64 {
    k * (p * (1.0 - p) / n as f64).sqrt()
}
