//! Trajectory metrics against a reference (pyshoe's ARMSE-2D, the paper's 4 Hz error std,
//! final/closure error, error per distance, velocity error).

use crate::Error;
use nalgebra::{Rotation3, Vector3};

/// Distance (m) from the start at which pyshoe's alignment takes the heading.
pub const ALIGN_DISTANCE: f64 = 0.8;

/// Two trajectories brought to a common start and heading by [`align_pyshoe`].
#[derive(Debug, Clone, PartialEq)]
pub struct Aligned {
    /// The estimate, shifted to the origin and rotated about z (m).
    pub est: Vec<Vector3<f64>>,
    /// The reference, shifted to the origin (m).
    pub reference: Vec<Vector3<f64>>,
    /// The rotation applied to the estimate.
    pub rotation: Rotation3<f64>,
}

/// Shifts both trajectories to start at the origin and rotates `est` about z so that its first
/// point at ≥ [`ALIGN_DISTANCE`] horizontal distance from the start points the same way as the
/// reference point with the same index (pyshoe's `align_plots`, including its fallback to index
/// 300 when the estimate never gets that far).
pub fn align_pyshoe(est: &[Vector3<f64>], reference: &[Vector3<f64>]) -> Result<Aligned, Error> {
    if est.len() != reference.len() {
        return Err(Error::LengthMismatch {
            reference: reference.len(),
            estimate: est.len(),
        });
    }
    if est.is_empty() {
        return Err(Error::Empty);
    }
    let e: Vec<Vector3<f64>> = est.iter().map(|p| p - est[0]).collect();
    let r: Vec<Vector3<f64>> = reference.iter().map(|p| p - reference[0]).collect();
    // pyshoe measures the displacement of point i+1 but takes the vectors at index i.
    let ind = (1..e.len())
        .find(|&i| e[i].xy().norm() >= ALIGN_DISTANCE)
        .map(|i| i - 1)
        .unwrap_or(300)
        .min(e.len() - 1);
    let (a, b) = (e[ind].xy(), r[ind].xy());
    let angle = if a.norm() > 0.0 && b.norm() > 0.0 {
        (a.x * b.y - a.y * b.x).atan2(a.dot(&b))
    } else {
        0.0
    };
    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), angle);
    Ok(Aligned {
        est: e.iter().map(|p| rot * p).collect(),
        reference: r,
        rotation: rot,
    })
}

/// Horizontal path length (m) of a trajectory.
pub fn path_length_2d(p: &[Vector3<f64>]) -> f64 {
    p.windows(2).map(|w| (w[1] - w[0]).xy().norm()).sum()
}

/// Closed-loop error |p_end − p_start| of a trajectory: (horizontal, 3-D) in m.
pub fn closure(p: &[Vector3<f64>]) -> (f64, f64) {
    match (p.first(), p.last()) {
        (Some(a), Some(b)) => ((b - a).xy().norm(), (b - a).norm()),
        _ => (0.0, 0.0),
    }
}

/// Horizontal error magnitudes (m) of two trajectories after [`align_pyshoe`].
fn errors_2d(a: &Aligned) -> Vec<f64> {
    a.est
        .iter()
        .zip(&a.reference)
        .map(|(e, r)| (e - r).xy().norm())
        .collect()
}

/// pyshoe's ARMSE-2D of horizontal error magnitudes: mean of √((dx² + dy²)/2).
fn armse_of(err2: &[f64]) -> f64 {
    err2.iter()
        .map(|d| d / std::f64::consts::SQRT_2)
        .sum::<f64>()
        / err2.len() as f64
}

/// pyshoe's ARMSE-2D (m) of estimated positions `est` against `reference` (m, one per
/// sample): the mean over samples of √((dx² + dy²)/2) after [`align_pyshoe`]; the same value
/// as [`Metrics::armse_2d`] from [`evaluate`].
pub fn armse_2d(est: &[Vector3<f64>], reference: &[Vector3<f64>]) -> Result<f64, Error> {
    Ok(armse_of(&errors_2d(&align_pyshoe(est, reference)?)))
}

/// Accuracy of a trajectory against a synchronous reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// pyshoe's ARMSE-2D (m): mean over samples of √((dx² + dy²)/2), after [`align_pyshoe`].
    pub armse_2d: f64,
    /// Mean horizontal Euclidean error (m).
    pub mean_error_2d: f64,
    /// Standard deviation (m) of the horizontal error magnitude sampled at 4 Hz (paper
    /// Figs. 34–36).
    pub error_std_4hz: f64,
    /// Horizontal error at the last sample (m).
    pub final_error_2d: f64,
    /// 3-D error at the last sample (m).
    pub final_error_3d: f64,
    /// Final horizontal error as a percentage of the reference's horizontal path length.
    pub final_error_pct: f64,
    /// Reference horizontal path length (m).
    pub path_length_2d: f64,
    /// RMS horizontal velocity error (m/s) against the differentiated reference (Fig. 37).
    pub vel_rms_2d: f64,
    /// Largest horizontal velocity error (m/s).
    pub vel_max_2d: f64,
}

/// Compares estimated positions `est` (m) and velocities `vel` (m/s, navigation frame) with
/// reference positions `reference` (m), all sampled at times `t` (s).
pub fn evaluate(
    t: &[f64],
    est: &[Vector3<f64>],
    vel: &[Vector3<f64>],
    reference: &[Vector3<f64>],
) -> Result<Metrics, Error> {
    let n = est.len();
    for len in [t.len(), vel.len()] {
        if len != n {
            return Err(Error::LengthMismatch {
                reference: len,
                estimate: n,
            });
        }
    }
    let aligned = align_pyshoe(est, reference)?;
    let err2 = errors_2d(&aligned);
    let armse_2d = armse_of(&err2);
    let Aligned {
        est: e,
        reference: r,
        rotation: rot,
    } = aligned;
    let mean_error_2d = err2.iter().sum::<f64>() / n as f64;

    let duration = t[n - 1] - t[0];
    let rate = if duration > 0.0 {
        (n - 1) as f64 / duration
    } else {
        1.0
    };
    let stride = ((rate / 4.0).round() as usize).max(1);
    let at4: Vec<f64> = err2.iter().step_by(stride).copied().collect();
    let m4 = at4.iter().sum::<f64>() / at4.len() as f64;
    let error_std_4hz =
        (at4.iter().map(|x| (x - m4) * (x - m4)).sum::<f64>() / at4.len() as f64).sqrt();

    let last = n - 1;
    let path = path_length_2d(&r);
    let final_error_2d = err2[last];

    // Reference velocity by central differences over ±50 ms (MoCap positions are noisy).
    let h = ((0.05 * rate).round() as usize).max(1);
    let mut sq = 0.0;
    let mut vmax: f64 = 0.0;
    let mut cnt = 0usize;
    for k in h..n.saturating_sub(h) {
        let dtk = t[k + h] - t[k - h];
        if dtk <= 0.0 {
            continue;
        }
        let v_ref = (r[k + h] - r[k - h]) / dtk;
        let d = ((rot * vel[k]) - v_ref).xy().norm();
        sq += d * d;
        vmax = vmax.max(d);
        cnt += 1;
    }
    Ok(Metrics {
        armse_2d,
        mean_error_2d,
        error_std_4hz,
        final_error_2d,
        final_error_3d: (e[last] - r[last]).norm(),
        final_error_pct: if path > 0.0 {
            100.0 * final_error_2d / path
        } else {
            0.0
        },
        path_length_2d: path,
        vel_rms_2d: if cnt > 0 {
            (sq / cnt as f64).sqrt()
        } else {
            0.0
        },
        vel_max_2d: vmax,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn rotated_copy_has_zero_error() {
        let r: Vec<Vector3<f64>> = (0..400)
            .map(|i| {
                let s = i as f64 * 0.01;
                Vector3::new(s, (s * 2.0).sin(), 0.1)
            })
            .collect();
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.0);
        let e: Vec<Vector3<f64>> = r
            .iter()
            .map(|p| rot * p + Vector3::new(5.0, 1.0, 0.0))
            .collect();
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        let v = vec![Vector3::zeros(); 400];
        let m = evaluate(&t, &e, &v, &r).unwrap();
        assert!(m.armse_2d < 1e-9, "{m:?}");
        assert!(m.final_error_3d < 1e-9);
    }

    #[test]
    fn constant_offset_gives_armse_over_sqrt2() {
        // Pure translation after the alignment point: estimate shifted by 1 m along y after
        // index 200, reference straight along x.
        let r: Vec<Vector3<f64>> = (0..400)
            .map(|i| Vector3::new(i as f64 * 0.01, 0.0, 0.0))
            .collect();
        let e: Vec<Vector3<f64>> = r
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i >= 200 {
                    p + Vector3::new(0.0, 1.0, 0.0)
                } else {
                    *p
                }
            })
            .collect();
        let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
        let v = vec![Vector3::zeros(); 400];
        let m = evaluate(&t, &e, &v, &r).unwrap();
        assert!((m.armse_2d - 0.5 / 2f64.sqrt()).abs() < 1e-12, "{m:?}");
        assert_eq!(armse_2d(&e, &r).unwrap(), m.armse_2d);
        assert!((m.mean_error_2d - 0.5).abs() < 1e-12);
    }

    #[test]
    fn length_mismatch_is_an_error() {
        let a = vec![Vector3::zeros(); 3];
        let b = vec![Vector3::zeros(); 4];
        assert!(matches!(
            align_pyshoe(&a, &b),
            Err(Error::LengthMismatch { .. })
        ));
    }
}
