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

    /// The first sample (a window of one is asked for; an empty one gives zeros).
    fn first(&self) -> ImuSample {
        self.a
            .first()
            .or(self.b.first())
            .copied()
            .unwrap_or_else(|| ImuSample::new(0.0, Vector3::zeros(), Vector3::zeros()))
    }

    fn fold<T>(&self, init: T, mut f: impl FnMut(T, &ImuSample) -> T) -> T {
        let x = self.a.iter().fold(init, &mut f);
        self.b.iter().fold(x, f)
    }
}

/// Applies `f` to the window around every sample: its start index and its samples (at most `w`).
fn windowed(samples: &[ImuSample], w: usize, mut f: impl FnMut(usize, Win<'_>) -> f64) -> Vec<f64> {
    let n = samples.len();
    let w = w.min(n).max(1);
    (0..n)
        .map(|k| {
            let s = window_start(k, w, n);
            f(s, Win::of(&samples[s..s + w]))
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
    let mut slider = ShoeSlider::default();
    windowed(samples, w, |s, win| {
        let w = win.len();
        slider
            .sums(s, w, |a, len| Win::of(&samples[a..a + len]))
            .statistic(w, gravity, ia, ig)
    })
}

/// 1/σ_a² and 1/σ_ω² of the SHOE statistic.
pub(crate) fn shoe_inverse_weights(weights: &ShoeWeights) -> (f64, f64) {
    (
        1.0 / (weights.sigma_a * weights.sigma_a),
        1.0 / (weights.sigma_g * weights.sigma_g),
    )
}

/// Σa (m/s²), Σ‖a‖² (m²/s⁴) and Σ‖ω‖² (rad²/s²) over a window: all the SHOE statistic needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ShoeSums {
    sa: Vector3<f64>,
    sa2: f64,
    sg2: f64,
}

impl ShoeSums {
    fn of(win: Win<'_>) -> Self {
        let zero = Self {
            sa: Vector3::zeros(),
            sa2: 0.0,
            sg2: 0.0,
        };
        win.fold(zero, |m, s| Self {
            sa: m.sa + s.acc,
            sa2: m.sa2 + s.acc.norm_squared(),
            sg2: m.sg2 + s.gyro.norm_squared(),
        })
    }

    /// The sums with `old` leaving the window and `new` entering it.
    fn slid(self, old: &ImuSample, new: &ImuSample) -> Self {
        Self {
            sa: self.sa + new.acc - old.acc,
            sa2: self.sa2 + new.acc.norm_squared() - old.acc.norm_squared(),
            sg2: self.sg2 + new.gyro.norm_squared() - old.gyro.norm_squared(),
        }
    }

    /// SHOE statistic of a window of `w` samples (`ia` = 1/σ_a², `ig` = 1/σ_ω²).
    ///
    /// One pass: with ā = Σa/W and g_dir = g·ā/‖ā‖, Σ‖a − g_dir‖² = (Σ‖a‖² − W‖ā‖²) +
    /// W(‖ā‖ − g)². The scatter term cancels to ~1e-12 m²/s⁴ absolute against the ~1e-3 of
    /// sensor noise at rest, far below any threshold's resolution.
    pub(crate) fn statistic(&self, w: usize, gravity: f64, ia: f64, ig: f64) -> f64 {
        let w = w as f64;
        let mean: Vector3<f64> = self.sa / w;
        let n = mean.norm();
        let acc = if n > 0.0 {
            (self.sa2 - w * n * n).max(0.0) + w * (n - gravity) * (n - gravity)
        } else {
            self.sa2
        };
        (acc * ia + self.sg2 * ig) / w
    }
}

/// Windows whose start is a multiple of this have their sums computed from the samples; the
/// starts in between slide the previous window's sums by one sample. Sliding adds and removes
/// values of ~g² = 96 m²/s⁴, each with a rounding error of ~1e-14: after at most 31 slides the
/// error stays ~1e-12, the same as the one-pass formula's own cancellation.
pub(crate) const REFRESH: usize = 32;

/// SHOE window sums computed by sliding, shared by the batch and the online detectors.
///
/// The sums of the window `[s, s + w)` are defined as: computed from the samples at the start
/// `b = s − s mod REFRESH`, then slid one sample at a time up to `s`. Whatever order the starts
/// are asked in, the result is those bits, so the batch statistic and the online tracker's
/// (which sees the samples one at a time through a ring) agree exactly. A detector window costs
/// two samples instead of `w` (the daemon computes one per sample per device).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ShoeSlider {
    /// Start, length and sums of the last window asked for.
    last: Option<(usize, usize, ShoeSums)>,
}

impl ShoeSlider {
    /// Sums of the window of `w` samples starting at sample `s`; `win(start, len)` returns
    /// samples `start .. start + len` (from `s − REFRESH + 1` on).
    pub(crate) fn sums<'a>(
        &mut self,
        s: usize,
        w: usize,
        win: impl Fn(usize, usize) -> Win<'a>,
    ) -> ShoeSums {
        let one = |i: usize| win(i, 1).first();
        let sums = match self.last {
            Some((ls, lw, m)) if lw == w && ls == s => m,
            Some((ls, lw, m)) if lw == w && ls + 1 == s && !s.is_multiple_of(REFRESH) => {
                m.slid(&one(s - 1), &one(s + w - 1))
            }
            _ => {
                let b = s - s % REFRESH;
                let mut m = ShoeSums::of(win(b, w));
                for t in b + 1..=s {
                    m = m.slid(&one(t - 1), &one(t + w - 1));
                }
                m
            }
        };
        self.last = Some((s, w, sums));
        sums
    }
}

/// Angular-rate energy: window mean of ‖ω‖² (rad²/s²).
pub fn are_statistic(samples: &[ImuSample], w: usize) -> Vec<f64> {
    windowed(samples, w, |_, win| are_window(win))
}

/// ARE statistic of one window (rad²/s²).
pub(crate) fn are_window(win: Win<'_>) -> f64 {
    win.fold(0.0, |acc, s| acc + s.gyro.norm_squared()) / win.len() as f64
}

/// Acceleration moving variance: window mean of ‖a − ā‖² (m²/s⁴).
pub fn mv_statistic(samples: &[ImuSample], w: usize) -> Vec<f64> {
    windowed(samples, w, |_, win| mv_window(win))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A foot at rest then walking: gravity plus noise, and swings of tens of m/s².
    fn walk(n: usize) -> Vec<ImuSample> {
        let mut x = 12345u64;
        let mut noise = move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        (0..n)
            .map(|i| {
                let t = i as f64 / 640.0;
                let swing = if (t % 1.0) > 0.4 { 1.0 } else { 0.0 };
                let acc = Vector3::new(
                    0.02 * noise() + swing * 20.0 * (9.0 * t).sin(),
                    0.02 * noise(),
                    9.81 + 0.02 * noise() + swing * 15.0 * (7.0 * t).cos(),
                );
                let gyro = Vector3::new(0.003 * noise(), swing * 4.0 * (5.0 * t).sin(), 0.0);
                ImuSample::new(t, acc, gyro)
            })
            .collect()
    }

    #[test]
    fn sliding_sums_stay_at_the_direct_sums_rounding_level() {
        let s = walk(5000);
        let w = 16;
        let mut slider = ShoeSlider::default();
        let mut worst = 0.0f64;
        for start in 0..s.len() - w {
            let slid = slider.sums(start, w, |a, len| Win::of(&s[a..a + len]));
            let direct = ShoeSums::of(Win::of(&s[start..start + w]));
            let (a, b) = (
                slid.statistic(w, 9.81, 1e6, 1e8),
                direct.statistic(w, 9.81, 1e6, 1e8),
            );
            // Relative, with a floor of 1e3: stance thresholds are 1e5 and up, so an absolute
            // 1e-6 is far below anything a detector decides on; a wrong slide is off by O(1).
            worst = worst.max((a - b).abs() / b.abs().max(1e3));
        }
        assert!(worst < 1e-9, "worst relative difference {worst:e}");
    }

    #[test]
    fn sliding_sums_do_not_depend_on_the_order_the_windows_are_asked_in() {
        let s = walk(400);
        let w = 16;
        let get = |a: usize, len: usize| Win::of(&s[a..a + len]);
        let mut forward = ShoeSlider::default();
        let seq: Vec<ShoeSums> = (0..300).map(|k| forward.sums(k, w, get)).collect();
        let mut other = ShoeSlider::default();
        for k in [299, 17, 18, 64, 3, 3, 95, 96, 250, 0] {
            assert_eq!(other.sums(k, w, get), seq[k], "window {k}");
        }
        // Batch: the statistic of the slider's sums, including the clipped end windows.
        let stat = shoe_statistic(&s, w, 9.81, &ShoeWeights::default());
        assert_eq!(stat.len(), s.len());
        let (ia, ig) = shoe_inverse_weights(&ShoeWeights::default());
        assert_eq!(stat[100], seq[100 - w / 2].statistic(w, 9.81, ia, ig));
    }
}
