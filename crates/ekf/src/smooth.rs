//! Rauch–Tung–Striebel (forward-backward) smoother for offline ESKF runs.
//!
//! The forward pass is the ordinary filter; per sample it keeps the filtered nominal state, the
//! filtered error covariance P(k|k) (upper triangle), the step's transition (F and Q are rebuilt
//! from it, not stored) and the correction its measurement updates injected. Going backwards,
//! the smoothed error relative to the filtered nominal state at k is
//!
//! δx̃(k) = C(k) · (Δ(k+1) + δx̃(k+1)),  C(k) = P(k|k) F(k+1)ᵀ P(k+1|k)⁻¹,
//!
//! where Δ(k+1) is the update's correction at k+1 (so Δ + δx̃ is the smoothed error relative to
//! the predicted nominal state, which is what F propagates); the smoothed state is the filtered
//! one with δx̃ injected. Only the mean is smoothed (no smoothed covariance). Memory:
//! [`BYTES_PER_SAMPLE`] per sample, refused above [`MAX_SAMPLES`].

use nalgebra::{UnitQuaternion, Vector3};

use crate::NavState;
use crate::eskf::{self, Cov15, Err15, Eskf, EskfConfig, Transition};

/// Longest recording (samples) the smoother accepts: ≈ 1.4 GB of records, 26 min at 640 Hz.
pub const MAX_SAMPLES: usize = 1_000_000;

/// Memory the smoother keeps per sample (bytes).
pub const BYTES_PER_SAMPLE: usize = std::mem::size_of::<SmoothRecord>();

/// Nominal navigation state and biases of the ESKF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Nominal {
    pos: Vector3<f64>,
    vel: Vector3<f64>,
    q_nb: UnitQuaternion<f64>,
    acc_bias: Vector3<f64>,
    gyro_bias: Vector3<f64>,
}

impl Nominal {
    pub(crate) fn of(e: &Eskf) -> Self {
        Self {
            pos: e.pos,
            vel: e.vel,
            q_nb: e.q_nb,
            acc_bias: e.acc_bias,
            gyro_bias: e.gyro_bias,
        }
    }

    /// Error state that takes `base` to `self` (attitude as a navigation-frame rotation vector).
    fn minus(&self, base: &Nominal) -> Err15 {
        let dth = (self.q_nb * base.q_nb.inverse()).scaled_axis();
        let mut d = Err15::zeros();
        for i in 0..3 {
            d[i] = self.pos[i] - base.pos[i];
            d[3 + i] = self.vel[i] - base.vel[i];
            d[6 + i] = dth[i];
            d[9 + i] = self.acc_bias[i] - base.acc_bias[i];
            d[12 + i] = self.gyro_bias[i] - base.gyro_bias[i];
        }
        d
    }

    fn plus(&self, dx: &Err15) -> Self {
        let v = |o: usize| Vector3::new(dx[o], dx[o + 1], dx[o + 2]);
        Self {
            pos: self.pos + v(0),
            vel: self.vel + v(3),
            q_nb: UnitQuaternion::from_scaled_axis(v(6)) * self.q_nb,
            acc_bias: self.acc_bias + v(9),
            gyro_bias: self.gyro_bias + v(12),
        }
    }
}

/// What the backward pass needs from one forward step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SmoothRecord {
    /// Transition from the previous sample to this one.
    trans: Transition,
    /// Filtered nominal state after this sample's updates.
    nominal: Nominal,
    /// Correction injected by this sample's measurement updates.
    correction: Err15,
    /// Upper triangle of P(k|k), row by row.
    p_upper: [f64; 120],
}

impl SmoothRecord {
    /// Record of the filter `e` after its updates; `pred` = its nominal state before them
    /// (`None`: no update happened).
    pub(crate) fn new(e: &Eskf, trans: Transition, pred: Option<&Nominal>) -> Self {
        let nominal = Nominal::of(e);
        let correction = pred.map_or_else(Err15::zeros, |p| nominal.minus(p));
        let mut p_upper = [0.0; 120];
        let mut n = 0;
        for r in 0..15 {
            for c in r..15 {
                p_upper[n] = e.cov[(r, c)];
                n += 1;
            }
        }
        Self {
            trans,
            nominal,
            correction,
            p_upper,
        }
    }

    fn cov(&self) -> Cov15 {
        let mut p = Cov15::zeros();
        let mut n = 0;
        for r in 0..15 {
            for c in r..15 {
                p[(r, c)] = self.p_upper[n];
                p[(c, r)] = self.p_upper[n];
                n += 1;
            }
        }
        p
    }
}

/// Replaces the filtered `states` (one per record) by the smoothed ones. Returns the number of
/// steps whose predicted covariance was not positive definite (left unsmoothed).
pub(crate) fn backward(
    records: &[SmoothRecord],
    cfg: &EskfConfig,
    states: &mut [NavState],
) -> usize {
    let n = records.len().min(states.len());
    let mut failed = 0;
    let mut ds = Err15::zeros();
    for k in (0..n.saturating_sub(1)).rev() {
        let next = &records[k + 1];
        let e = next.correction + ds;
        ds = match next.trans {
            Transition::Hold => e,
            // The filter holds its state over a gap (the motion in it is unknown), which the
            // linear model does not describe; information from after the gap is not carried
            // back across it: the segments on either side are smoothed separately.
            Transition::Gap { .. } => Err15::zeros(),
            tr => {
                let pk = records[k].cov();
                let mut pp = pk;
                eskf::predict_cov(cfg, &mut pp, &tr);
                let mut fp = pk;
                eskf::apply_transition(&mut fp, &tr);
                match pp.cholesky() {
                    // C e = (F P)ᵀ P(k+1|k)⁻¹ e, P symmetric.
                    Some(ch) => fp.transpose() * ch.solve(&e),
                    None => {
                        failed += 1;
                        Err15::zeros()
                    }
                }
            }
        };
        let sm = records[k].nominal.plus(&ds);
        let st = &mut states[k];
        st.pos = sm.pos;
        st.vel = sm.vel;
        st.q_nb = sm.q_nb;
    }
    failed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented memory figure (docs/tracking.md, `track --help`) is the real one.
    #[test]
    fn memory_per_sample_is_as_documented() {
        assert_eq!(BYTES_PER_SAMPLE, 1368);
    }
}
