//! Which parameters the data determine: from the singular values of the column-scaled Jacobian.

use nalgebra::{DMatrix, DVector};

use crate::error::Result;
use crate::lsq::{self, Loss, Residuals};
use serde::{Deserialize, Serialize};

/// A relative singular value below this means the direction is not determined by the data: its
/// standard error would exceed 1000× that of the best-determined combination, so an estimate is
/// noise (or, as for the x–y coupling of the paper's 12 poses, seen only through second-order
/// terms of the offsets). The dominant parameter of such a direction is named unobservable.
pub const UNOBSERVABLE_REL_SV: f64 = 1e-3;
/// A relative singular value below this means the direction is determined only poorly (> 100×).
pub const POOR_REL_SV: f64 = 1e-2;
/// A parameter is named for a weak direction when its component in the singular vector exceeds this.
const NAME_COMPONENT: f64 = 0.3;

/// Observability report of one fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Observability {
    /// Ratio of largest to smallest singular value of the column-scaled Jacobian (free parameters).
    pub condition_number: f64,
    /// Parameters in directions with relative singular value < 1e-6: the data do not determine
    /// them; the fit holds them at their nominal value.
    pub unobservable: Vec<String>,
    /// Parameters in directions with relative singular value < 1e-3.
    pub poorly_conditioned: Vec<String>,
}

/// Analyses the Jacobian `jac` (residuals × parameters); `names[i]` names parameter i, and only
/// columns with `free[i]` are considered.
pub fn analyse(jac: &DMatrix<f64>, names: &[&str], free: &[bool]) -> Observability {
    let idx: Vec<usize> = (0..jac.ncols())
        .filter(|&i| free.get(i).copied().unwrap_or(true))
        .collect();
    let mut js = jac.select_columns(&idx);
    let mut all_zero = Vec::new();
    for (k, mut col) in js.column_iter_mut().enumerate() {
        let n = col.norm();
        if n > 0.0 {
            col /= n;
        } else {
            all_zero.push(idx[k]);
        }
    }
    let svd = js.svd(false, true);
    let Some(vt) = svd.v_t else {
        return Observability::default();
    };
    let s = &svd.singular_values;
    let smax = s.max();
    let smin = s.min();
    let mut out = Observability {
        condition_number: if smin > 0.0 { smax / smin } else { f64::MAX },
        ..Default::default()
    };
    let push = |list: &mut Vec<String>, i: usize| {
        let n = names.get(i).copied().unwrap_or("?").to_string();
        if !list.contains(&n) {
            list.push(n);
        }
    };
    for (k, &sv) in s.iter().enumerate() {
        let rel = if smax > 0.0 { sv / smax } else { 0.0 };
        if rel >= POOR_REL_SV {
            continue;
        }
        let row = vt.row(k);
        if rel < UNOBSERVABLE_REL_SV {
            // Name only the dominant parameter: holding it fixed removes the direction.
            let c = row.transpose().iamax();
            push(&mut out.unobservable, idx[c]);
        } else {
            for (c, v) in row.iter().enumerate() {
                if v.abs() > NAME_COMPONENT {
                    push(&mut out.poorly_conditioned, idx[c]);
                }
            }
        }
    }
    for i in all_zero {
        push(&mut out.unobservable, i);
    }
    if !out.condition_number.is_finite() {
        out.condition_number = f64::MAX;
    }
    out
}

/// Solves `prob` with `loss`, holding at `nominal` every parameter the data cannot determine.
///
/// The dominant parameter of each undetermined direction is fixed one at a time and the Jacobian
/// re-analysed (fixing one parameter can make a direction it shared well determined). Returns the
/// solution, the report (its `unobservable` lists the fixed parameters) and the fixed names.
pub fn solve_observable(
    prob: &impl Residuals,
    nominal: &DVector<f64>,
    names: &[&str],
    loss: Loss,
) -> Result<(lsq::Solution, Observability, Vec<String>)> {
    let mut free = vec![true; nominal.len()];
    let mut fixed: Vec<String> = Vec::new();
    let mut p0 = nominal.clone();
    loop {
        let l2 = lsq::solve(prob, p0.clone(), &free, Loss::L2)?;
        let obs = analyse(&l2.jacobian, names, &free);
        let next = obs
            .unobservable
            .first()
            .and_then(|n| names.iter().position(|m| m == n));
        match next {
            Some(k) if free.iter().filter(|f| **f).count() > 1 => {
                free[k] = false;
                p0 = l2.params;
                p0[k] = nominal[k];
                fixed.push(names[k].to_string());
            }
            _ => {
                let obs = Observability {
                    unobservable: fixed.clone(),
                    ..obs
                };
                let sol = if loss == Loss::L2 {
                    l2
                } else {
                    lsq::solve(prob, l2.params, &free, loss)?
                };
                return Ok((sol, obs, fixed));
            }
        }
    }
}
