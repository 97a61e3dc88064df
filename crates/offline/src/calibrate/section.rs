//! Calibration-file sections built from the fits, and what they say about observability.

use calib::file::{Provenance, Table3, TriadSection, rows};
use calib::normfit::NormFit;
use calib::{Triad, gyro};
use nalgebra::{Matrix3, Vector3};

use crate::notice::{Notice, Notify};

/// The section's observability problems, as warnings.
pub fn observability_warnings(sec: &TriadSection) -> Vec<Notice> {
    let mut out = Vec::new();
    if !sec.fixed.is_empty() {
        out.push(Notice::warning(format!(
            "the data cannot determine {}; held at nominal (add poses/segments that excite them)",
            sec.fixed.join(", ")
        )));
    }
    if !sec.observability.poorly_conditioned.is_empty() {
        out.push(Notice::warning(format!(
            "poorly determined: {}",
            sec.observability.poorly_conditioned.join(", ")
        )));
    }
    out
}

pub(super) fn observability(sec: &TriadSection, notify: Notify) {
    for n in observability_warnings(sec) {
        notify(n);
    }
}

pub(super) fn norm_section(
    f: &NormFit,
    model: &str,
    method: String,
    unit: &str,
    table3: Table3,
    provenance: Provenance,
) -> TriadSection {
    triad_section(
        &f.triad,
        &f.s_std,
        &f.b_std,
        model.into(),
        method,
        unit,
        f.fixed.clone(),
        f.observability.clone(),
        f.after,
        table3,
        provenance,
    )
}

pub(super) fn full_section(
    f: &gyro::FullFit,
    method: String,
    table3: Table3,
    provenance: Provenance,
) -> TriadSection {
    triad_section(
        &f.triad,
        &f.s_std,
        &f.b_std,
        "Ω = S (Ω' + B) (eq. 7): Ω measured rate after the temperature drift is removed, Ω' true, rad/s; S full 3×3 (scale, misalignment and the rotation into the reference frame); apply: Ω' = S⁻¹ Ω − B".into(),
        method,
        "rad/s",
        f.fixed.clone(),
        f.observability.clone(),
        f.after,
        table3,
        provenance,
    )
}

#[allow(clippy::too_many_arguments)]
fn triad_section(
    t: &Triad,
    s_std: &Matrix3<f64>,
    b_std: &Vector3<f64>,
    model: String,
    method: String,
    unit: &str,
    fixed: Vec<String>,
    observability: calib::observability::Observability,
    residuals: calib::stats::ResidualStats,
    table3: Table3,
    provenance: Provenance,
) -> TriadSection {
    TriadSection {
        model,
        method,
        unit: unit.into(),
        s: rows(&t.s),
        b: t.b.into(),
        s_std: rows(s_std),
        b_std: (*b_std).into(),
        axis_scale: t.axis_scales().into(),
        nonorthogonality_rad: t.nonorthogonality().into(),
        field_ut: None,
        fixed,
        observability,
        residuals,
        table3,
        provenance,
    }
}
