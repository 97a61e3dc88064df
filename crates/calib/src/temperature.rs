//! Temperature drift of the offset (paper eq. 1, Figs. 11–12): least-squares cubic spline of the
//! static sensor output against temperature, per axis, knots chosen by cross-validation.
//!
//! Outside the calibrated temperature range the curve is held at its end value (clamped) and the
//! caller is told how many samples were clamped, so a user never gets a silent extrapolation.

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::spline::{self, CubicSpline};
use crate::stats::ResidualStats;

/// Largest number of interior knots tried by the cross-validation.
pub const MAX_KNOTS: usize = 8;
/// Number of temperature bins the samples are averaged into before fitting.
pub const BINS: usize = 200;
/// Cross-validation folds (bin i goes to fold i mod 5).
pub const FOLDS: usize = 5;
/// Minimum temperature span of the recording, °C.
pub const MIN_SPAN_C: f64 = 5.0;

/// Spline of one axis with its uncertainty.
#[derive(Debug, Clone)]
pub struct AxisFit {
    /// The curve (sensor units: rad/s or m/s²).
    pub spline: CubicSpline,
    /// Cross-validated weighted RMS per candidate knot count (index = number of interior knots).
    pub cv_rms: Vec<f64>,
    /// Largest standard error of the curve over the range (sensor units).
    pub max_std_error: f64,
    /// Residuals of the bin means (sample-weighted) after subtracting the curve.
    pub after: ResidualStats,
    /// Bin means minus the reference level (0 for absolute, f(T_ref) for relative) before.
    pub before: ResidualStats,
}

/// Temperature calibration of a three-axis sensor.
#[derive(Debug, Clone)]
pub struct TempFit {
    /// Per axis.
    pub axes: [AxisFit; 3],
    /// Calibrated range, °C.
    pub t_min: f64,
    /// Calibrated range, °C.
    pub t_max: f64,
    /// When set, the correction is f(T) − f(T_ref) (accelerometer: gravity is in the static output,
    /// only the change with temperature is drift). When None, f(T) is the whole offset (gyroscope).
    pub reference_c: Option<f64>,
    /// Bin centres, bin means per axis and counts (for plots).
    pub bins: Vec<(f64, [f64; 3], usize)>,
    /// Number of samples used.
    pub n: usize,
}

fn knots_at_quantiles(t: &[f64], m: usize) -> Vec<f64> {
    (1..=m)
        .map(|i| {
            let q = i as f64 / (m + 1) as f64;
            t[((t.len() - 1) as f64 * q).round() as usize]
        })
        .collect()
}

/// Fits the drift of `values` (static sensor output per sample) against `temp_c`.
/// `relative` selects the accelerometer policy (see [`TempFit::reference_c`]).
pub fn fit(temp_c: &[f64], values: &[[f64; 3]], relative: bool) -> Result<TempFit> {
    if temp_c.len() != values.len() {
        return Err(Error::Invalid(
            "temperature and sensor columns differ in length".into(),
        ));
    }
    if let Some(i) = temp_c.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: "temperature",
            index: i,
        });
    }
    crate::error::check_finite("sensor", values)?;
    let n = temp_c.len();
    let lo = temp_c.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = temp_c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if n == 0 || !(hi - lo >= MIN_SPAN_C) {
        return Err(Error::Degenerate(format!(
            "temperature spans {:.2} °C; the drift fit needs at least {MIN_SPAN_C} °C (climate-chamber run)",
            if n == 0 { 0.0 } else { hi - lo }
        )));
    }
    // Bin: the fit works on ≤ 200 weighted points however long the recording is.
    let width = (hi - lo) / BINS as f64;
    let mut acc = vec![(0.0f64, [0.0f64; 3], 0usize); BINS];
    for (t, v) in temp_c.iter().zip(values) {
        let b = (((t - lo) / width) as usize).min(BINS - 1);
        acc[b].0 += t;
        for a in 0..3 {
            acc[b].1[a] += v[a];
        }
        acc[b].2 += 1;
    }
    let bins: Vec<(f64, [f64; 3], usize)> = acc
        .into_iter()
        .filter(|b| b.2 > 0)
        .map(|(t, v, c)| (t / c as f64, v.map(|x| x / c as f64), c))
        .collect();
    if bins.len() < 2 * FOLDS + 4 {
        return Err(Error::TooFew {
            what: "occupied temperature bins",
            found: bins.len(),
            need: 2 * FOLDS + 4,
        });
    }
    let tb: Vec<f64> = bins.iter().map(|b| b.0).collect();
    let wb: Vec<f64> = bins.iter().map(|b| b.2 as f64).collect();
    let reference_c = if relative {
        Some(temp_c.iter().sum::<f64>() / n as f64)
    } else {
        None
    };
    let max_knots = MAX_KNOTS.min(bins.len() / 4 - 4);
    let mut axes = Vec::new();
    for a in 0..3 {
        let yb: Vec<f64> = bins.iter().map(|b| b.1[a]).collect();
        let mut cv_rms = Vec::new();
        for m in 0..=max_knots {
            let knots = knots_at_quantiles(&tb, m);
            let (mut se, mut sw) = (0.0, 0.0);
            let mut ok = true;
            for f in 0..FOLDS {
                let tr: Vec<usize> = (0..tb.len()).filter(|i| i % FOLDS != f).collect();
                let x: Vec<f64> = tr.iter().map(|&i| tb[i]).collect();
                let y: Vec<f64> = tr.iter().map(|&i| yb[i]).collect();
                let w: Vec<f64> = tr.iter().map(|&i| wb[i]).collect();
                let Some((s, _)) = spline::fit(&x, &y, &w, lo, hi, &knots) else {
                    ok = false;
                    break;
                };
                for i in (0..tb.len()).filter(|i| i % FOLDS == f) {
                    se += wb[i] * (yb[i] - s.eval(tb[i])).powi(2);
                    sw += wb[i];
                }
            }
            cv_rms.push(if ok { (se / sw).sqrt() } else { f64::MAX });
        }
        let best = (0..cv_rms.len())
            .min_by(|&i, &j| cv_rms[i].total_cmp(&cv_rms[j]))
            .unwrap_or(0);
        let knots = knots_at_quantiles(&tb, best);
        let (s, inv) = spline::fit(&tb, &yb, &wb, lo, hi, &knots)
            .ok_or_else(|| Error::Degenerate("temperature spline system is singular".into()))?;
        let resid: Vec<f64> = (0..tb.len()).map(|i| yb[i] - s.eval(tb[i])).collect();
        let dof = (tb.len() - s.coef.len()).max(1) as f64;
        let sigma2 = (0..tb.len()).map(|i| wb[i] * resid[i].powi(2)).sum::<f64>() / dof;
        let mut max_se = 0.0f64;
        for k in 0..=100 {
            let t = lo + (hi - lo) * k as f64 / 100.0;
            let r = DMatrix::from_row_slice(
                1,
                s.coef.len(),
                &CubicSpline::design_row(lo, hi, &knots, t),
            );
            let v = (&r * &inv * r.transpose())[0] * sigma2;
            max_se = max_se.max(v.max(0.0).sqrt());
        }
        let level = reference_c.map(|t| s.eval(t)).unwrap_or(0.0);
        let weighted = |r: &[f64]| {
            let sw: f64 = wb.iter().sum();
            let ms = (0..r.len()).map(|i| wb[i] * r[i] * r[i]).sum::<f64>() / sw;
            let mean = (0..r.len()).map(|i| wb[i] * r[i]).sum::<f64>() / sw;
            let mx = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            ResidualStats {
                n: r.len(),
                rms: ms.sqrt(),
                mean,
                max_abs: mx,
            }
        };
        let before: Vec<f64> = yb.iter().map(|y| y - level).collect();
        let cv_rms = cv_rms
            .into_iter()
            .map(|v| if v == f64::MAX { -1.0 } else { v })
            .collect();
        axes.push(AxisFit {
            spline: s,
            cv_rms,
            max_std_error: max_se,
            after: weighted(&resid),
            before: weighted(&before),
        });
    }
    let axes: [AxisFit; 3] = axes
        .try_into()
        .map_err(|_| Error::Solver("internal: three axes expected".into()))?;
    Ok(TempFit {
        axes,
        t_min: lo,
        t_max: hi,
        reference_c,
        bins,
        n,
    })
}

impl TempFit {
    /// The bias to subtract at temperature `t_c` (sensor units) and whether `t_c` was outside the
    /// calibrated range (then the end value is used).
    pub fn bias(&self, t_c: f64) -> ([f64; 3], bool) {
        bias_from(
            &self.axes.clone().map(|a| a.spline),
            self.t_min,
            self.t_max,
            self.reference_c,
            t_c,
        )
    }
}

/// Bias at `t_c` from stored splines (see [`TempFit::bias`]).
pub fn bias_from(
    splines: &[CubicSpline; 3],
    t_min: f64,
    t_max: f64,
    reference_c: Option<f64>,
    t_c: f64,
) -> ([f64; 3], bool) {
    let clamped = !(t_c >= t_min && t_c <= t_max);
    let t = if t_c.is_finite() {
        t_c.clamp(t_min, t_max)
    } else {
        0.5 * (t_min + t_max)
    };
    let mut out = [0.0; 3];
    for a in 0..3 {
        out[a] = splines[a].eval(t) - reference_c.map(|r| splines[a].eval(r)).unwrap_or(0.0);
    }
    (out, clamped)
}
