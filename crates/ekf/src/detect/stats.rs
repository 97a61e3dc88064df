//! Windowed detector statistics (one value per sample, window centred on the sample).

use super::ShoeWeights;
use crate::ImuSample;
use nalgebra::Vector3;

/// Start index of the window of `w` samples centred on `k` in a recording of `n` samples.
pub(crate) fn window_start(k: usize, w: usize, n: usize) -> usize {
    let half = w / 2;
    k.saturating_sub(half).min(n.saturating_sub(w))
}

/// A window of consecutive samples: `a` then `b` (the online tracker's ring splits a window
/// where it wraps; the batch detectors pass one slice). The statistics fold over `a` and then
/// `b` in order, so a split window gives the same bits as the same samples in one slice.
#[derive(Clone, Copy)]
pub(crate) struct Win<'a> {
    pub(crate) a: &'a [ImuSample],
    pub(crate) b: &'a [ImuSample],
}

impl<'a> Win<'a> {
    /// A window in one slice.
    pub(crate) fn of(s: &'a [ImuSample]) -> Self {
        Self { a: s, b: &[] }
    }

    fn len(&self) -> usize {
        self.a.len() + self.b.len()
    }

    fn fold<T>(&self, init: T, mut f: impl FnMut(T, &ImuSample) -> T) -> T {
        let x = self.a.iter().fold(init, &mut f);
        self.b.iter().fold(x, f)
    }
}

/// Applies `f` to the window (a slice of at most `w` samples) around every sample.
fn windowed(samples: &[ImuSample], w: usize, f: impl Fn(Win<'_>) -> f64) -> Vec<f64> {
    let n = samples.len();
    let w = w.min(n).max(1);
    (0..n)
        .map(|k| {
            let s = window_start(k, w, n);
            f(Win::of(&samples[s..s + w]))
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
///
/// One pass: with ā = Σa/W and g_dir = g·ā/‖ā‖, Σ‖a − g_dir‖² = (Σ‖a‖² − W‖ā‖²) + W(‖ā‖ − g)².
/// The scatter term cancels to ~1e-12 m²/s⁴ absolute against the ~1e-3 of sensor noise at
/// rest, far below any threshold's resolution; the live daemon runs this per sample per device.
pub(crate) fn shoe_window(win: Win<'_>, gravity: f64, ia: f64, ig: f64) -> f64 {
    let w = win.len() as f64;
    let (sa, sa2, sg2) = win.fold((Vector3::zeros(), 0.0, 0.0), |(sa, sa2, sg2), s| {
        (
            sa + s.acc,
            sa2 + s.acc.norm_squared(),
            sg2 + s.gyro.norm_squared(),
        )
    });
    let mean: Vector3<f64> = sa / w;
    let n = mean.norm();
    let acc = if n > 0.0 {
        (sa2 - w * n * n).max(0.0) + w * (n - gravity) * (n - gravity)
    } else {
        sa2
    };
    (acc * ia + sg2 * ig) / w
}

/// Angular-rate energy: window mean of ‖ω‖² (rad²/s²).
pub fn are_statistic(samples: &[ImuSample], w: usize) -> Vec<f64> {
    windowed(samples, w, are_window)
}

/// ARE statistic of one window (rad²/s²).
pub(crate) fn are_window(win: Win<'_>) -> f64 {
    win.fold(0.0, |acc, s| acc + s.gyro.norm_squared()) / win.len() as f64
}

/// Acceleration moving variance: window mean of ‖a − ā‖² (m²/s⁴).
pub fn mv_statistic(samples: &[ImuSample], w: usize) -> Vec<f64> {
    windowed(samples, w, mv_window)
}

/// MV statistic of one window (m²/s⁴).
pub(crate) fn mv_window(win: Win<'_>) -> f64 {
    let mean: Vector3<f64> = win.fold(Vector3::zeros(), |acc, s| acc + s.acc) / win.len() as f64;
    win.fold(0.0, |acc, s| acc + (s.acc - mean).norm_squared()) / win.len() as f64
}

/// Per-sample angular-rate norm ‖ω‖ (rad/s), the paper's stance statistic.
pub fn gyro_norm(samples: &[ImuSample]) -> Vec<f64> {
    samples.iter().map(|s| s.gyro.norm()).collect()
}
