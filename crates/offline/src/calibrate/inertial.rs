//! The inertial sensors: accelerometer multi-position fit, gyroscope rotation table or imu_tk
//! pose-to-pose integration.

use std::path::Path;

use anyhow::{Context, Result, bail};
use calib::accel::{self as accel_fit, AccelOptions};
use calib::detect;
use calib::file::{CalibrationFile, Table3};
use calib::gyro as gyro_fit;
use nalgebra::Vector3;
use recording::Recording;

use super::columns::{check_full_scale, triples};
use super::section::{full_section, norm_section, observability};
use super::{
    CalibrateOptions, Calibration, GyroMethod, Report, Section, TempSensor, lib_err, provenance,
    rate,
};
use crate::notice::{Notice, Notify};

/// Accelerometer, multi-position norm fit on static-pose means.
pub fn accel(
    rec: &Recording,
    input: &Path,
    opts: &CalibrateOptions,
    notify: Notify,
) -> Result<Calibration> {
    let loss = opts.loss;
    let acc = triples(rec, recording::columns::ACCEL, input)?;
    let rate = rate(rec, input)?;
    let opt = AccelOptions {
        gravity: opts.gravity,
        loss,
        detector: opts.detector,
        full_scale: opts.full_scale,
        ..Default::default()
    };
    let res = accel_fit::calibrate(&acc, rate, rec.column(recording::columns::POSE), &opt)
        .map_err(|e| lib_err(e, input))?;
    let sec = norm_section(
        &res.fit,
        "A = S (A' + B): A measured specific force, A' true, m/s²; S = diag(scale)·Nᵀ with N the \
         unit sensing-axis directions, upper-triangular (x axis = frame x, y axis in the frame's x–y plane); apply: A' = S⁻¹ A − B",
        format!("multi-position norm fit ‖A'ᵢ‖ = g = {} m/s², {} loss, on static-pose means", opts.gravity, loss.name()),
        "m/s^2",
        Table3 {
            metric: "RMS over static poses of ‖A_pose‖ − g (before: nominal scale; after: calibrated), eq. (11)".into(),
            unit: "m/s^2".into(),
            rms_before: res.fit.before.rms,
            rms_after: res.fit.after.rms,
        },
        provenance(rec, input, opts, res.intervals.len(), "static poses"),
    );
    let summary = format!(
        "accel: {} static poses, norm error RMS {:.5} → {:.5} m/s² (leave-one-pose-out {:.5}), loss {}",
        res.intervals.len(),
        res.fit.before.rms,
        res.fit.after.rms,
        res.loo_rms,
        loss.name()
    );
    observability(&sec, notify);
    Ok(Calibration {
        section: Section::Accel(sec),
        summary,
        report: Report::Accel {
            before: res.fit.residuals_before.clone(),
            after: res.fit.residuals.clone(),
        },
    })
}

/// Gyroscope: rotation table (reference vector or its magnitude) or imu_tk's pose-to-pose
/// integration, after removing `existing`'s `[temp.gyro]` drift when the recording has
/// temperatures.
pub fn gyro(
    rec: &Recording,
    input: &Path,
    existing: &CalibrationFile,
    existing_name: &Path,
    opts: &CalibrateOptions,
    notify: Notify,
) -> Result<Calibration> {
    let loss = opts.loss;
    let prov = |items: usize, kind: &str| provenance(rec, input, opts, items, kind);
    let mut g = triples(rec, recording::columns::GYRO, input)?;
    let removed = remove_temperature(
        existing,
        rec,
        &opts.temp_column,
        &mut g,
        TempSensor::Gyro,
        notify,
    );
    if let Some(fs) = opts.full_scale {
        check_full_scale(&g, fs, "gyroscope")?;
    }
    let has_ref = rec.has(&recording::columns::W_REF);
    let method = match opts.gyro_method {
        GyroMethod::Auto if has_ref => GyroMethod::Table,
        GyroMethod::Auto => GyroMethod::ImuTk,
        m => m,
    };
    let note = if removed {
        " after removing the [temp.gyro] drift"
    } else {
        ""
    };
    if let GyroMethod::Table | GyroMethod::TableScalar = method {
        // Empty reference cells mark ramps between table rates: no segment there.
        let [rx, ry, rz] = rec.require3(recording::columns::W_REF)?;
        let r: Vec<[f64; 3]> = (0..rx.len()).map(|i| [rx[i], ry[i], rz[i]]).collect();
        let rate = rate(rec, input)?;
        let segs = gyro_fit::reference_segments(&r, (0.5 * rate) as usize, (0.1 * rate) as usize);
        let means: Vec<[f64; 3]> = segs.iter().map(|s| detect::interval_mean(&g, s)).collect();
        let refs: Vec<[f64; 3]> = segs.iter().map(|s| r[s.start]).collect();
        if method == GyroMethod::Table {
            let f =
                gyro_fit::fit_table_vector(&means, &refs, loss).map_err(|e| lib_err(e, input))?;
            let summary = format!(
                "gyro (table, reference vector): {} segments, component RMS {:.3} → {:.4} °/s",
                segs.len(),
                f.before.rms.to_degrees(),
                f.after.rms.to_degrees()
            );
            let sec = full_section(
                &f,
                format!(
                    "rotation table, C·Ω̄ − B = ω_ref per segment{note}, {} loss",
                    loss.name()
                ),
                Table3 {
                    metric: "RMS over segments and axes of Ω − ω_ref, eq. (11)".into(),
                    unit: "rad/s".into(),
                    rms_before: f.before.rms,
                    rms_after: f.after.rms,
                },
                prov(segs.len(), "rate segments"),
            );
            observability(&sec, notify);
            return Ok(Calibration {
                section: Section::Gyro(sec),
                summary,
                report: Report::GyroTable {
                    reference: refs.iter().map(|v| Vector3::from(*v).norm()).collect(),
                    before: f.per_item_before.clone(),
                    after: f.per_item_after.clone(),
                },
            });
        }
        let rabs: Vec<f64> = refs.iter().map(|v| Vector3::from(*v).norm()).collect();
        let f = gyro_fit::fit_table_scalar(&means, &rabs, loss).map_err(|e| lib_err(e, input))?;
        let summary = format!(
            "gyro (table, scalar eq. 8): {} segments, norm error RMS {:.3} → {:.4} °/s",
            segs.len(),
            f.before.rms.to_degrees(),
            f.after.rms.to_degrees()
        );
        let sec = norm_section(
            &f,
            GYRO_MODEL_TRI,
            format!(
                "rotation table, ‖Ω'ᵢ‖ = |ω_ref| (paper eq. 8){note}, {} loss",
                loss.name()
            ),
            "rad/s",
            Table3 {
                metric: "RMS over segments of ‖Ω‖ − |ω_ref|, eq. (11)".into(),
                unit: "rad/s".into(),
                rms_before: f.before.rms,
                rms_after: f.after.rms,
            },
            prov(segs.len(), "rate segments"),
        );
        observability(&sec, notify);
        return Ok(Calibration {
            section: Section::Gyro(sec),
            summary,
            report: Report::GyroTable {
                reference: rabs,
                before: f.residuals_before.iter().map(|v| v.abs()).collect(),
                after: f.residuals.iter().map(|v| v.abs()).collect(),
            },
        });
    }
    let Some(acc_sec) = &existing.accel else {
        bail!(
            "{}: the gyro calibration without a rotation table needs the accelerometer calibration: run `basestation calibrate accel {} --out {}` first",
            existing_name.display(),
            input.display(),
            existing_name.display()
        );
    };
    let acc = triples(rec, recording::columns::ACCEL, input)?;
    let t = rec.require(recording::columns::T)?;
    let rate = rate(rec, input)?;
    let intervals = match rec.column(recording::columns::POSE) {
        Some(p) => detect::pose_intervals(p, 1),
        None => {
            detect::static_intervals(&acc, rate, &opts.detector).map_err(|e| lib_err(e, input))?
        }
    };
    let tri = acc_sec.triad();
    let c = tri.correction().context("accelerometer S is singular")?;
    let acc_cal: Vec<[f64; 3]> = acc
        .iter()
        .map(|a| (c * Vector3::from(*a) - tri.b).into())
        .collect();
    let f =
        gyro_fit::fit_imu_tk(&g, t, &acc_cal, &intervals, loss).map_err(|e| lib_err(e, input))?;
    let summary = format!(
        "gyro (imu_tk, {} transitions): gravity-direction error RMS {:.2}° → {:.3}° (max {:.3}°)",
        f.per_item_after.len(),
        f.before.rms.to_degrees(),
        f.after.rms.to_degrees(),
        f.after.max_abs.to_degrees()
    );
    let sec = full_section(
        &f,
        format!(
            "integration between consecutive static poses matching the calibrated gravity direction (imu_tk){note}; bias = mean rate over the static poses; {} loss; gyro frame aligned to the accelerometer frame",
            loss.name()
        ),
        Table3 {
            metric: "RMS over transitions of the angle between the calibrated gravity direction after the transition and the one before rotated by the integrated gyro".into(),
            unit: "rad".into(),
            rms_before: f.before.rms,
            rms_after: f.after.rms,
        },
        prov(f.per_item_after.len(), "transitions"),
    );
    observability(&sec, notify);
    Ok(Calibration {
        section: Section::Gyro(sec),
        summary,
        report: Report::GyroTransitions {
            before: f.per_item_before.clone(),
            after: f.per_item_after.clone(),
        },
    })
}

const GYRO_MODEL_TRI: &str = "Ω = S (Ω' + B) (eq. 7): Ω measured rate after the temperature drift is removed, Ω' true, rad/s; S lower-triangular (norm criterion: x axis = frame x); apply: Ω' = S⁻¹ Ω − B";

/// Subtracts the stored temperature drift; returns whether it did.
fn remove_temperature(
    cal: &CalibrationFile,
    rec: &Recording,
    column: &str,
    v: &mut [[f64; 3]],
    sensor: TempSensor,
    notify: Notify,
) -> bool {
    let sec = match sensor {
        TempSensor::Gyro => cal.temp.as_ref().and_then(|t| t.gyro.as_ref()),
        TempSensor::Accel => cal.temp.as_ref().and_then(|t| t.accel.as_ref()),
    };
    let (Some(sec), Some(t)) = (sec, rec.column(column)) else {
        return false;
    };
    let clamped = crate::apply::subtract_drift(sec, t, v);
    if clamped > 0 {
        notify(Notice::warning(format!(
            "{clamped} samples outside the calibrated temperature range {:.1}–{:.1} °C (drift clamped)",
            sec.t_min_c, sec.t_max_c
        )));
    }
    true
}
