//! Offset drift against temperature: a cubic B-spline per axis (climate chamber, static).

use std::path::Path;

use anyhow::Result;
use calib::file::{Table3, TempAxis, TempSection};
use calib::temperature as temp_fit;
use recording::Recording;

use super::columns::{check_full_scale, triples};
use super::{CalibrateOptions, Calibration, Report, Section, TempSensor, lib_err, provenance};

/// Offset drift of `sensor` against the temperature column (climate chamber, static).
pub fn temperature(
    rec: &Recording,
    input: &Path,
    sensor: TempSensor,
    opts: &CalibrateOptions,
) -> Result<Calibration> {
    let cols = match sensor {
        TempSensor::Gyro => recording::columns::GYRO,
        TempSensor::Accel => recording::columns::ACCEL,
    };
    let v = triples(rec, cols, input)?;
    let t = rec.require(&opts.temp_column)?;
    if let Some(fs) = opts.full_scale {
        check_full_scale(&v, fs, "sensor")?;
    }
    // A recording starts before its first temperature reading (the CC430's diode comes at
    // 10 Hz, the IMU at 640 Hz): those rows have an empty temperature cell and say nothing about
    // drift. Rows without a reading after the first one are kept, so that the fit refuses them.
    let first = t.iter().position(|x| x.is_finite()).unwrap_or(t.len());
    let (t, v) = (&t[first..], &v[first..]);
    let f = temp_fit::fit(t, v, sensor == TempSensor::Accel).map_err(|e| lib_err(e, input))?;
    let unit = if sensor == TempSensor::Gyro {
        "rad/s"
    } else {
        "m/s^2"
    };
    let ax = |a: &temp_fit::AxisFit| TempAxis {
        knots_c: a.spline.interior.clone(),
        coef: a.spline.coef.clone(),
        cv_rms: a.cv_rms.clone(),
        max_std_error: a.max_std_error,
        residuals: a.after,
    };
    let comb = |g: &dyn Fn(&temp_fit::AxisFit) -> f64| {
        (f.axes.iter().map(|a| g(a).powi(2)).sum::<f64>() / 3.0).sqrt()
    };
    let (before, after) = (comb(&|a| a.before.rms), comb(&|a| a.after.rms));
    let summary = format!(
        "temp ({sensor:?}): {} samples over {:.1}–{:.1} °C, knots per axis {:?}, offset RMS {:.3e} → {:.3e} {unit}",
        f.n,
        f.t_min,
        f.t_max,
        f.axes
            .iter()
            .map(|a| a.spline.interior.len())
            .collect::<Vec<_>>(),
        before,
        after
    ) + &if first > 0 {
        format!(" ({first} rows before the first temperature reading skipped)")
    } else {
        String::new()
    };
    let sec = TempSection {
        model: match sensor {
            TempSensor::Gyro => "O(T) = B + C(T) (eq. 1): raw output at rest = f(T), a cubic B-spline per axis in sensor output units; apply: Ω ← Ω − f(T) before eq. (7) is inverted".into(),
            TempSensor::Accel => "C(T) (eq. 1): change of the raw output at rest with temperature, f(T) − f(reference_c), a cubic B-spline per axis; apply: A ← A − (f(T) − f(reference_c)) before eq. (2) is inverted".into(),
        },
        unit: unit.into(),
        t_min_c: f.t_min,
        t_max_c: f.t_max,
        reference_c: f.reference_c,
        outside_range: "clamp: below t_min_c the value at t_min_c is used, above t_max_c the value at t_max_c; apply warns with the number of clamped samples".into(),
        x: ax(&f.axes[0]),
        y: ax(&f.axes[1]),
        z: ax(&f.axes[2]),
        table3: Table3 {
            metric: "sample-weighted RMS over temperature bins and axes of the static output minus its reference (gyro: 0; accel: f(reference_c)), before and after subtracting the spline".into(),
            unit: unit.into(),
            rms_before: before,
            rms_after: after,
        },
        provenance: provenance(rec, input, opts, f.bins.len(), "temperature bins"),
    };
    Ok(Calibration {
        section: Section::Temp(sensor, sec),
        summary,
        report: Report::Temp {
            fit: Box::new(f),
            unit: unit.to_string(),
        },
    })
}
