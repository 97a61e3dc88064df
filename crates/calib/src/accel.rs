//! Accelerometer multi-position calibration (paper eqs. 2–6): static poses found automatically
//! (or from `pose` labels), then the nine-parameter norm fit on the pose means.

use crate::detect::{self, DetectorOptions, Interval};
use crate::error::{Error, Result};
use crate::lsq::Loss;
use crate::normfit::{self, NormFit};

/// Standard gravity, m/s² (the paper's ‖g‖ = 9.81 rounded; use the local value when known).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Settings of the accelerometer calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct AccelOptions {
    /// Local gravity magnitude, m/s².
    pub gravity: f64,
    /// Loss on the norm residuals (default Huber; `L1` is the paper's eq. 6).
    pub loss: Loss,
    /// Static detector settings (ignored when pose labels are given).
    pub detector: DetectorOptions,
    /// Sensor full scale, m/s²: a pose containing a sample with |component| ≥ 0.995 × this is rejected
    /// with an error (a clipped axis biases the pose mean).
    pub full_scale: Option<f64>,
    /// Minimum number of static poses (default 12, as imu_tk and the paper's protocol).
    pub min_poses: usize,
}

impl Default for AccelOptions {
    fn default() -> Self {
        AccelOptions {
            gravity: STANDARD_GRAVITY,
            loss: Loss::Huber,
            detector: DetectorOptions::default(),
            full_scale: None,
            min_poses: 12,
        }
    }
}

/// Result of [`calibrate`].
#[derive(Debug, Clone)]
pub struct AccelCalibration {
    /// The fit (model, standard errors, residuals, observability).
    pub fit: NormFit,
    /// The static intervals used (sample ranges).
    pub intervals: Vec<Interval>,
    /// Raw mean accelerometer reading of each interval, m/s².
    pub means: Vec<[f64; 3]>,
    /// Leave-one-pose-out RMS of the norm error, m/s².
    pub loo_rms: f64,
}

/// Checks samples of the used intervals against the full scale.
pub fn check_saturation(
    what: &'static str,
    x: &[[f64; 3]],
    intervals: &[Interval],
    full_scale: Option<f64>,
) -> Result<()> {
    let Some(fs) = full_scale else { return Ok(()) };
    let limit = 0.995 * fs;
    for iv in intervals {
        for i in iv.start..iv.end {
            for a in 0..3 {
                if x[i][a].abs() >= limit {
                    return Err(Error::Saturated {
                        what,
                        index: i,
                        axis: a,
                        value: x[i][a],
                        limit,
                    });
                }
            }
        }
    }
    Ok(())
}

/// Calibrates from a continuous recording `acc` (m/s², nominal scale) at `rate_hz`; `pose` labels
/// (NaN/negative = moving) replace the detector when given.
pub fn calibrate(
    acc: &[[f64; 3]],
    rate_hz: f64,
    pose: Option<&[f64]>,
    opt: &AccelOptions,
) -> Result<AccelCalibration> {
    crate::error::check_finite("accelerometer", acc)?;
    let intervals = match pose {
        Some(p) => {
            if p.len() != acc.len() {
                return Err(Error::Invalid(
                    "pose column length differs from accelerometer".into(),
                ));
            }
            detect::pose_intervals(p, 1)
        }
        None => detect::static_intervals(acc, rate_hz, &opt.detector)?,
    };
    let need = opt.min_poses.max(10);
    if intervals.len() < need {
        return Err(Error::TooFew {
            what: "static poses",
            found: intervals.len(),
            need,
        });
    }
    check_saturation("accelerometer", acc, &intervals, opt.full_scale)?;
    let means: Vec<[f64; 3]> = intervals
        .iter()
        .map(|iv| detect::interval_mean(acc, iv))
        .collect();
    let targets = vec![opt.gravity; means.len()];
    // Standard errors from the noise measured inside each pose: the residuals of 12 poses leave
    // 3 degrees of freedom, too few for a trustworthy scale.
    let noise: Option<Vec<_>> = intervals
        .iter()
        .map(|iv| detect::interval_mean_covariance(acc, iv))
        .collect();
    let fit = match &noise {
        Some(n) => normfit::fit_with_noise(&means, &targets, opt.loss, n)?,
        None => normfit::fit(&means, &targets, opt.loss)?,
    };
    let loo_rms = if means.len() <= 400 {
        normfit::leave_one_out_rms(&means, &targets, opt.loss)?
    } else {
        fit.after.rms
    };
    Ok(AccelCalibration {
        fit,
        intervals,
        means,
        loo_rms,
    })
}
