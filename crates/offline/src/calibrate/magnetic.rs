//! The magnetometer: ellipsoid fit of hard and soft iron.

use std::path::Path;

use anyhow::{Context, Result, bail};
use calib::file::{Table3, TriadSection, rows};
use calib::mag as mag_fit;
use nalgebra::Vector3;
use recording::Recording;

use super::columns::{check_full_scale, present_triples};
use super::{CalibrateOptions, Calibration, MagMethod, Report, Section, lib_err, provenance};

/// Magnetometer ellipsoid (hard and soft iron).
pub fn mag(rec: &Recording, input: &Path, opts: &CalibrateOptions) -> Result<Calibration> {
    let m = present_triples(rec, recording::columns::MAG, input)?;
    if let Some(fs) = opts.full_scale {
        check_full_scale(&m, fs, "magnetometer")?;
    }
    if let Some(f) = opts.field_ut
        && !(f.is_finite() && f > 0.0)
    {
        bail!("--field-ut must be a positive number of µT, got {f}");
    }
    let f = match opts.mag_method {
        MagMethod::Svd => mag_fit::fit_svd(&m, opts.field_ut),
        MagMethod::L1 => mag_fit::fit_l1(&m, opts.field_ut),
        MagMethod::Robust => mag_fit::fit_robust(&m, opts.field_ut),
    }
    .map_err(|e| lib_err(e, input))?;
    let unit = if opts.field_ut.is_some() {
        "uT"
    } else {
        "normalised (|M'| = 1)"
    };
    let summary = format!(
        "mag ({:?}{}): {} samples, norm spread std/mean {:.3} % → {:.3} %",
        opts.mag_method,
        if f.constrained {
            ", definiteness constraint active"
        } else {
            ""
        },
        f.n,
        100.0 * f.spread_before,
        100.0 * f.spread
    );
    let sec = TriadSection {
        model: "M = S (M' + B): M measured field (file units), M' true field (norm 1, or field_ut µT); S⁻¹ symmetric positive definite (soft iron), B hard iron in output units; apply: M' = S⁻¹ M − B".into(),
        method: match opts.mag_method {
            MagMethod::Svd => "algebraic ellipsoid fit by SVD (paper eq. 10)".into(),
            MagMethod::Robust => format!(
                "L1 algebraic ellipsoid (linear program, clarabel){}, then geometric Huber and least-squares refinement of ‖S⁻¹M − B‖ = F; {} gross outliers (> {} robust sd) set aside",
                if f.constrained { " with M diagonally dominant" } else { "" },
                f.rejected,
                mag_fit::OUTLIER_SIGMAS
            ),
            MagMethod::L1 => format!(
                "algebraic ellipsoid fit, L1 criterion (linear program, clarabel){}",
                if f.constrained { ", M diagonally dominant" } else { "" }
            ),
        },
        unit: unit.into(),
        s: rows(&f.triad.s),
        b: f.triad.b.into(),
        s_std: rows(&f.s_std),
        b_std: f.b_std.into(),
        axis_scale: f.triad.axis_scales().into(),
        nonorthogonality_rad: f.triad.nonorthogonality().into(),
        field_ut: opts.field_ut,
        fixed: Vec::new(),
        observability: Default::default(),
        residuals: f.after,
        table3: Table3 {
            metric: "RMS over samples of ‖M‖/F − 1 (before: F = mean raw norm; after: F = 1 or field_ut), eq. (11)".into(),
            unit: "1 (relative)".into(),
            rms_before: f.before.rms,
            rms_after: f.after.rms,
        },
        provenance: provenance(rec, input, opts, f.n, "samples"),
    };
    let tri = f.triad;
    let c = tri.correction().context("singular soft-iron matrix")?;
    let calibrated = m
        .iter()
        .map(|x| (c * Vector3::from(*x) - tri.b).into())
        .collect();
    Ok(Calibration {
        section: Section::Mag(sec),
        summary,
        report: Report::Mag { raw: m, calibrated },
    })
}
