//! Static-interval detection in a continuous recording (variance detector, after imu_tk).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Settings of the static detector. A sample is static when the summed per-axis variance of the
/// accelerometer over a centred window is below `k · floor`, where `floor` is the noise level of the
/// quietest windows (the `floor_quantile` quantile of all window variances) or, with `init_s`, the
/// variance of the first `init_s` seconds (imu_tk's rule, which needs an initial rest).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectorOptions {
    /// Window length in seconds (default 1 s ≈ imu_tk's 101 samples at 100 Hz).
    pub window_s: f64,
    /// Threshold multiplier on the noise floor (default 6, imu_tk's best k on its Xsens data).
    pub k: f64,
    /// Quantile of window variances taken as the noise floor (default 0.1: at least 10 % of a
    /// calibration recording is at rest).
    pub floor_quantile: f64,
    /// If set, the noise floor is the variance of the first `init_s` seconds instead.
    pub init_s: Option<f64>,
    /// Minimum duration of an interval in seconds (default 1 s).
    pub min_duration_s: f64,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        DetectorOptions {
            window_s: 1.0,
            k: 6.0,
            floor_quantile: 0.1,
            init_s: None,
            min_duration_s: 1.0,
        }
    }
}

/// A half-open sample range `[start, end)` during which the sensor was at rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Interval {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
}

impl Interval {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.end - self.start
    }
    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// Finds the static intervals of `acc` sampled at `rate_hz`.
pub fn static_intervals(
    acc: &[[f64; 3]],
    rate_hz: f64,
    opt: &DetectorOptions,
) -> Result<Vec<Interval>> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(Error::Invalid(format!(
            "sample rate must be positive, got {rate_hz}"
        )));
    }
    let n = acc.len();
    let half = ((opt.window_s * rate_hz / 2.0).round() as usize).max(2);
    if n < 2 * half + 1 {
        return Err(Error::TooFew {
            what: "samples for the static detector window",
            found: n,
            need: 2 * half + 1,
        });
    }
    // Prefix sums of (x − mean) and its square: subtracting the mean keeps the running sums small
    // enough that the variance of a 1-s window survives in f64 over hours of data.
    let mut mean = [0.0; 3];
    for s in acc {
        for a in 0..3 {
            mean[a] += s[a] / n as f64;
        }
    }
    let mut p1 = vec![[0.0f64; 3]; n + 1];
    let mut p2 = vec![[0.0f64; 3]; n + 1];
    for (i, s) in acc.iter().enumerate() {
        for a in 0..3 {
            let d = s[a] - mean[a];
            p1[i + 1][a] = p1[i][a] + d;
            p2[i + 1][a] = p2[i][a] + d * d;
        }
    }
    let var_of = |lo: usize, hi: usize| -> f64 {
        let m = (hi - lo) as f64;
        (0..3)
            .map(|a| {
                let s1 = p1[hi][a] - p1[lo][a];
                let s2 = p2[hi][a] - p2[lo][a];
                ((s2 - s1 * s1 / m) / (m - 1.0)).max(0.0)
            })
            .sum()
    };
    let centre: Vec<f64> = (half..n - half)
        .map(|i| var_of(i - half, i + half + 1))
        .collect();
    let floor = match opt.init_s {
        Some(s) => {
            let m = ((s * rate_hz) as usize).min(n);
            if m < 10 {
                return Err(Error::Invalid(format!(
                    "initial rest of {s} s is shorter than 10 samples"
                )));
            }
            var_of(0, m)
        }
        None => {
            let mut v = centre.clone();
            let k = ((v.len() - 1) as f64 * opt.floor_quantile.clamp(0.0, 1.0)) as usize;
            // Selection, not a sort: O(n) on a million windows.
            *v.select_nth_unstable_by(k, f64::total_cmp).1
        }
    };
    // A perfectly quantised, noiseless recording has floor 0; then only exact rest counts as static.
    let thr = opt.k * floor;
    let min_len = ((opt.min_duration_s * rate_hz).ceil() as usize).max(1);
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for (j, &v) in centre.iter().enumerate() {
        let i = j + half;
        let is_static = v <= thr;
        match (is_static, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                if i - s >= min_len {
                    out.push(Interval { start: s, end: i });
                }
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        let e = n - half;
        if e - s >= min_len {
            out.push(Interval { start: s, end: e });
        }
    }
    Ok(out)
}

/// Intervals from integer `pose` labels: maximal runs of equal label; NaN or negative = moving.
pub fn pose_intervals(pose: &[f64], min_len: usize) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < pose.len() {
        let p = pose[i];
        if !p.is_finite() || p < 0.0 {
            i += 1;
            continue;
        }
        let s = i;
        while i < pose.len() && pose[i] == p {
            i += 1;
        }
        if i - s >= min_len {
            out.push(Interval { start: s, end: i });
        }
    }
    out
}

/// Mean of `x` over an interval.
pub fn interval_mean(x: &[[f64; 3]], iv: &Interval) -> [f64; 3] {
    let mut m = [0.0; 3];
    for s in &x[iv.start..iv.end] {
        for a in 0..3 {
            m[a] += s[a];
        }
    }
    let n = iv.len().max(1) as f64;
    m.map(|v| v / n)
}

/// Number of batches of [`interval_mean_covariance`]: 9 degrees of freedom per interval, and
/// batches long enough (≈ 0.8 s of a 10 s pose at 640 Hz) that sensor low-pass filtering and
/// quantisation do not correlate neighbouring batch means.
pub const MEAN_BATCHES: usize = 10;

/// Covariance of the mean of `x` over an interval, (unit of `x`)², by batch means: the interval is
/// split into [`MEAN_BATCHES`] contiguous batches and the sample covariance of their means divided
/// by the number of batches. Unlike the sample covariance over n, this stays right when the noise
/// is correlated over times shorter than a batch. `None` if the interval is shorter than
/// 2 · [`MEAN_BATCHES`] samples.
pub fn interval_mean_covariance(x: &[[f64; 3]], iv: &Interval) -> Option<Matrix3<f64>> {
    let n = iv.len();
    if n < 2 * MEAN_BATCHES || iv.end > x.len() {
        return None;
    }
    let k = MEAN_BATCHES;
    let means: Vec<Vector3<f64>> = (0..k)
        .map(|j| {
            let b = Interval {
                start: iv.start + j * n / k,
                end: iv.start + (j + 1) * n / k,
            };
            Vector3::from(interval_mean(x, &b))
        })
        .collect();
    let m = means.iter().sum::<Vector3<f64>>() / k as f64;
    let s = means
        .iter()
        .map(|v| (v - m) * (v - m).transpose())
        .sum::<Matrix3<f64>>();
    Some(s / ((k - 1) * k) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    fn series(seed: u64, n: usize, sigma: [f64; 3], phi: f64) -> Vec<[f64; 3]> {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut state = [0.0; 3];
        (0..n)
            .map(|_| {
                for a in 0..3 {
                    let e: f64 = StandardNormal.sample(&mut r);
                    state[a] = phi * state[a] + sigma[a] * (1.0 - phi * phi).sqrt() * e;
                }
                [9.0 + state[0], state[1], state[2]]
            })
            .collect()
    }

    /// White noise: the batch-means variance of the mean averages to σ²/n over many intervals
    /// (each estimate has 9 degrees of freedom: 200 intervals give ±3·√(2/1800) ≈ ±10 %).
    #[test]
    fn batch_means_match_white_noise_variance_of_the_mean() {
        let (n, sigma) = (2000, [0.01, 0.02, 0.005]);
        let mut sum = Matrix3::zeros();
        for seed in 0..200 {
            let x = series(seed, n, sigma, 0.0);
            sum += interval_mean_covariance(&x, &Interval { start: 0, end: n }).unwrap();
        }
        let avg = sum / 200.0;
        for a in 0..3 {
            let want = sigma[a] * sigma[a] / n as f64;
            assert!((avg[(a, a)] / want - 1.0).abs() < 0.1, "axis {a}");
        }
        assert!(avg[(0, 1)].abs() < 0.1 * (avg[(0, 0)] * avg[(1, 1)]).sqrt());
    }

    /// Correlated noise (AR(1), 20-sample correlation): the naive σ²/n is ~40× too small, batch
    /// means (200-sample batches) stay within the bias of finite batches.
    #[test]
    fn batch_means_see_short_correlation() {
        let (n, phi) = (2000, 0.95);
        let mut sum = 0.0;
        for seed in 0..200 {
            let x = series(seed, n, [0.01; 3], phi);
            sum += interval_mean_covariance(&x, &Interval { start: 0, end: n }).unwrap()[(0, 0)];
        }
        // Var of the mean of an AR(1): σ²/n · (1 + φ)/(1 − φ) for n ≫ 1/(1 − φ).
        let want = 1e-4 / n as f64 * (1.0 + phi) / (1.0 - phi);
        let got = sum / 200.0;
        assert!(got / want > 0.75 && got / want < 1.1, "{got} vs {want}");
        assert!(
            interval_mean_covariance(
                &series(1, 19, [0.01; 3], 0.0),
                &Interval { start: 0, end: 19 }
            )
            .is_none()
        );
    }
}
