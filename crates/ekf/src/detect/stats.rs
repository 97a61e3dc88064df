//! Windowed detector statistics (one value per sample, window centred on the sample).

use super::ShoeWeights;
use crate::ImuSample;
use nalgebra::Vector3;

/// Start index of the window of `w` samples centred on `k` in a recording of `n` samples.
pub(crate) fn window_start(k: usize, w: usize, n: usize) -> usize {
    let half = w / 2;
    k.saturating_sub(half).min(n.saturating_sub(w))
}

/// Applies `f` to the window (a slice of at most `w` samples) around every sample.
fn windowed(samples: &[ImuSample], w: usize, f: impl Fn(&[ImuSample]) -> f64) -> Vec<f64> {
    let n = samples.len();
    let w = w.min(n).max(1);
    (0..n)
        .map(|k| {
            let s = window_start(k, w, n);
            f(&samples[s..s + w])
        })
        .collect()
}

/// The SHOE / GLRT statistic (Skog 2010, pyshoe's normalisation):
/// (1/W) Σ [‖a − g·ā/‖ā‖‖²/σ_a² + ‖ω‖²/σ_ω²] over a window of `w` samples. Dimensionless.
pub fn shoe_statistic(
    samples: &[ImuSample],
    w: usize,
    gravity: f64,
    weights: &ShoeWeights,
) -> Vec<f64> {
    let (ia, ig) = shoe_inverse_weights(weights);
    windowed(samples, w, |win| shoe_window(win, gravity, ia, ig))
}

/// 1/σ_a² and 1/σ_ω² of the SHOE statistic.
pub(crate) fn shoe_inverse_weights(weights: &ShoeWeights) -> (f64, f64) {
    (
        1.0 / (weights.sigma_a * weights.sigma_a),
        1.0 / (weights.sigma_g * weights.sigma_g),
    )
}

/// SHOE statistic of one window (`ia` = 1/σ_a², `ig` = 1/σ_ω²). Shared by the batch and the
/// online detectors so that both give bit-identical values.
pub(crate) fn shoe_window(win: &[ImuSample], gravity: f64, ia: f64, ig: f64) -> f64 {
    let mean: Vector3<f64> = win.iter().map(|s| s.acc).sum::<Vector3<f64>>() / win.len() as f64;
    let n = mean.norm();
    let g_dir = if n > 0.0 { mean * (gravity / n) } else { mean };
    let sum: f64 = win
        .iter()
        .map(|s| (s.acc - g_dir).norm_squared() * ia + s.gyro.norm_squared() * ig)
        .sum();
    sum / win.len() as f64
}

/// Angular-rate energy: window mean of ‖ω‖² (rad²/s²).
pub fn are_statistic(samples: &[ImuSample], w: usize) -> Vec<f64> {
    windowed(samples, w, are_window)
}

/// ARE statistic of one window (rad²/s²).
pub(crate) fn are_window(win: &[ImuSample]) -> f64 {
    win.iter().map(|s| s.gyro.norm_squared()).sum::<f64>() / win.len() as f64
}

/// Acceleration moving variance: window mean of ‖a − ā‖² (m²/s⁴).
pub fn mv_statistic(samples: &[ImuSample], w: usize) -> Vec<f64> {
    windowed(samples, w, mv_window)
}

/// MV statistic of one window (m²/s⁴).
pub(crate) fn mv_window(win: &[ImuSample]) -> f64 {
    let mean: Vector3<f64> = win.iter().map(|s| s.acc).sum::<Vector3<f64>>() / win.len() as f64;
    win.iter()
        .map(|s| (s.acc - mean).norm_squared())
        .sum::<f64>()
        / win.len() as f64
}

/// Per-sample angular-rate norm ‖ω‖ (rad/s), the paper's stance statistic.
pub fn gyro_norm(samples: &[ImuSample]) -> Vec<f64> {
    samples.iter().map(|s| s.gyro.norm()).collect()
}
