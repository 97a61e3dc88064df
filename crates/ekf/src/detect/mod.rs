//! Stance (zero-velocity) detectors.
//!
//! All detectors work offline on a whole recording and return one flag per sample (`true` =
//! the foot is at rest). The windowed statistics follow pyshoe/OpenShoe (Skog et al. 2010) so
//! that thresholds compare with theirs, except that windows slide (one window centred on each
//! sample) instead of pyshoe's non-overlapping blocks.

pub(crate) mod adaptive;
pub(crate) mod extremes;
pub(crate) mod stats;

pub use adaptive::{AdaptiveConfig, adaptive_threshold};
pub use stats::{are_statistic, gyro_norm, mv_statistic, shoe_statistic};

use crate::{Error, ImuSample};

/// Weights of the SHOE statistic. pyshoe's values for its VICON data, so that SHOE thresholds
/// are on pyshoe's scale (its fixed G = 8.5e7 corresponds to an RMS angular rate ≈ 46 °/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShoeWeights {
    /// Accelerometer noise σ_a (m/s²).
    pub sigma_a: f64,
    /// Gyroscope noise σ_ω (rad/s).
    pub sigma_g: f64,
}

impl Default for ShoeWeights {
    fn default() -> Self {
        Self {
            sigma_a: 0.00098,
            sigma_g: 8.726_646_3e-5,
        }
    }
}

/// Which stance detector to run, with its parameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Detector {
    /// The paper's rule: stance while ‖ω‖ < `threshold` (rad/s), sample by sample.
    GyroNorm {
        /// Angular-rate norm threshold (rad/s).
        threshold: f64,
    },
    /// SHOE / GLRT (Skog 2010): stance while the window statistic is below `threshold`.
    Shoe {
        /// Window length (s); pyshoe uses 5 samples at 200 Hz = 0.025 s.
        window: f64,
        /// Statistic weights.
        weights: ShoeWeights,
        /// Threshold on the statistic (dimensionless, pyshoe's scale).
        threshold: f64,
    },
    /// Angular-rate energy: window mean of ‖ω‖² (rad²/s²) below `threshold`.
    Are {
        /// Window length (s).
        window: f64,
        /// Threshold (rad²/s²).
        threshold: f64,
    },
    /// Acceleration moving variance: window mean of ‖a − ā‖² (m²/s⁴) below `threshold`.
    Mv {
        /// Window length (s).
        window: f64,
        /// Threshold (m²/s⁴).
        threshold: f64,
    },
    /// SHOE statistic with a threshold that follows the recording's own gait (see
    /// [`AdaptiveConfig`]); no per-recording threshold.
    Adaptive(AdaptiveConfig),
}

impl Default for Detector {
    /// The published default: the adaptive detector.
    fn default() -> Self {
        Detector::Adaptive(AdaptiveConfig::default())
    }
}

impl Detector {
    /// The paper's gyro-norm detector with its default threshold (0.6 rad/s ≈ 34 °/s, the
    /// gyro-norm value gaitmap publishes; the paper gives no number).
    pub fn paper_default() -> Self {
        Detector::GyroNorm { threshold: 0.6 }
    }

    /// pyshoe's SHOE detector with its best single fixed threshold on the VICON set (8.5e7).
    pub fn shoe_default() -> Self {
        Detector::Shoe {
            window: 0.025,
            weights: ShoeWeights::default(),
            threshold: 8.5e7,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), Error> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::Config(format!(
                    "detector {name} must be > 0, got {v}"
                )))
            }
        };
        match self {
            Detector::GyroNorm { threshold } => pos("threshold", *threshold),
            Detector::Shoe {
                window,
                weights,
                threshold,
            } => {
                pos("window", *window)?;
                pos("sigma_a", weights.sigma_a)?;
                pos("sigma_g", weights.sigma_g)?;
                pos("threshold", *threshold)
            }
            Detector::Are { window, threshold } | Detector::Mv { window, threshold } => {
                pos("window", *window)?;
                pos("threshold", *threshold)
            }
            Detector::Adaptive(a) => a.validate(),
        }
    }
}

/// Window length in samples for a window of `seconds` at `rate_hz` (at least one sample).
pub fn window_samples(seconds: f64, rate_hz: f64) -> usize {
    ((seconds * rate_hz).round() as usize).max(1)
}

/// Runs `detector` over `samples` recorded at nominal `rate_hz`, with local gravity `gravity`
/// (m/s²); writes one stance flag per sample into `out` (cleared first).
pub fn detect(
    samples: &[ImuSample],
    rate_hz: f64,
    gravity: f64,
    detector: &Detector,
    out: &mut Vec<bool>,
) -> Result<(), Error> {
    detector.validate()?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(Error::Config(format!(
            "sample rate must be > 0, got {rate_hz}"
        )));
    }
    out.clear();
    match detector {
        Detector::GyroNorm { threshold } => {
            out.extend(samples.iter().map(|s| s.gyro.norm() < *threshold));
        }
        Detector::Shoe {
            window,
            weights,
            threshold,
        } => {
            let w = window_samples(*window, rate_hz);
            let t = shoe_statistic(samples, w, gravity, weights);
            out.extend(t.iter().map(|&v| v < *threshold));
        }
        Detector::Are { window, threshold } => {
            let t = are_statistic(samples, window_samples(*window, rate_hz));
            out.extend(t.iter().map(|&v| v < *threshold));
        }
        Detector::Mv { window, threshold } => {
            let t = mv_statistic(samples, window_samples(*window, rate_hz));
            out.extend(t.iter().map(|&v| v < *threshold));
        }
        Detector::Adaptive(cfg) => adaptive::detect(samples, rate_hz, gravity, cfg, out),
    }
    Ok(())
}
