//! Phase series: the integrated form every estimator works on.
//!
//! Rate samples (angular rate, specific force, fractional frequency) are "frequency" data in the
//! time-and-frequency sense. They become phase as in Stable32 and allantools: subtract the mean,
//! integrate with a cumulative sum times τ₀ and prepend a zero, so N rate samples give N + 1 phase
//! points and the term counts match Stable32 exactly.

use crate::Error;

/// A phase (integrated rate) series with its sample interval.
///
/// Units: if the rate samples are in `u` (e.g. rad/s), phase is in `u·s` (rad) and every deviation
/// computed from it is again in `u`.
#[derive(Debug, Clone)]
pub struct Phase {
    x: Vec<f64>,
    tau0: f64,
    kind: DataKind,
}

/// Whether a [`Phase`] came from rate samples (frequency data) or was given as phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataKind {
    /// Rate / fractional-frequency samples integrated to phase.
    Rate,
    /// Phase (time error, angle) samples.
    Phase,
}

/// Neumaier-compensated running sum: keeps the error of a long cumulative sum at O(ε·|sum|)
/// instead of O(ε·√n·|sum|).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct CompensatedSum {
    sum: f64,
    comp: f64,
}

impl CompensatedSum {
    #[inline]
    pub(crate) fn add(&mut self, v: f64) {
        let t = self.sum + v;
        if self.sum.abs() >= v.abs() {
            self.comp += (self.sum - t) + v;
        } else {
            self.comp += (v - t) + self.sum;
        }
        self.sum = t;
    }

    #[inline]
    pub(crate) fn value(&self) -> f64 {
        self.sum + self.comp
    }
}

fn check_tau0(tau0: f64) -> Result<(), Error> {
    if tau0.is_finite() && tau0 > 0.0 {
        Ok(())
    } else {
        Err(Error::BadTau0(tau0))
    }
}

fn check_finite(values: &[f64]) -> Result<(), Error> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { index }),
        None => Ok(()),
    }
}

/// Compensated mean of `values`.
fn mean(values: &[f64]) -> f64 {
    let mut s = CompensatedSum::default();
    for &v in values {
        s.add(v);
    }
    s.value() / values.len() as f64
}

impl Phase {
    /// Builds phase from rate (frequency) samples taken every `tau0` seconds, consuming the buffer so
    /// that no second array is needed: the conversion happens in place (peak memory = the input).
    pub fn from_rate_vec(mut y: Vec<f64>, tau0: f64) -> Result<Self, Error> {
        check_tau0(tau0)?;
        if y.len() < 2 {
            return Err(Error::TooShort { len: y.len(), need: 2 });
        }
        check_finite(&y)?;
        let mu = mean(&y);
        // x[k] = Σ_{j<k} (y_j − μ)·τ0, stored in place: slot k−1 receives x[k]; x[0] = 0 is pushed
        // by rotating the buffer by one at the end (one memmove, no extra allocation when the
        // vector has spare capacity for the single extra element).
        let mut s = CompensatedSum::default();
        for v in y.iter_mut() {
            s.add((*v - mu) * tau0);
            *v = s.value();
        }
        y.push(0.0);
        y.rotate_right(1);
        Ok(Self {
            x: y,
            tau0,
            kind: DataKind::Rate,
        })
    }

    /// Builds phase from a slice of rate (frequency) samples taken every `tau0` seconds.
    pub fn from_rate(y: &[f64], tau0: f64) -> Result<Self, Error> {
        let mut v = Vec::with_capacity(y.len() + 1);
        v.extend_from_slice(y);
        Self::from_rate_vec(v, tau0)
    }

    /// Uses `x` (e.g. time error in s, or angle in rad) directly as phase sampled every `tau0` s.
    pub fn from_phase(x: Vec<f64>, tau0: f64) -> Result<Self, Error> {
        check_tau0(tau0)?;
        if x.len() < 3 {
            return Err(Error::TooShort { len: x.len(), need: 3 });
        }
        check_finite(&x)?;
        Ok(Self {
            x,
            tau0,
            kind: DataKind::Phase,
        })
    }

    /// The phase values (N + 1 of them for N rate samples).
    pub fn values(&self) -> &[f64] {
        &self.x
    }

    /// Number of phase points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Always false: a `Phase` holds at least three points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Whether the series came from rate samples or from phase.
    pub fn kind(&self) -> DataKind {
        self.kind
    }

    /// Sample interval τ₀ in s.
    pub fn tau0(&self) -> f64 {
        self.tau0
    }

    /// Mean rate over `m` samples starting at rate sample `k·m`: (x[(k+1)m] − x[km]) / (m τ₀).
    #[inline]
    pub(crate) fn averaged_rate(&self, k: usize, m: usize) -> f64 {
        (self.x[(k + 1) * m] - self.x[k * m]) / (m as f64 * self.tau0)
    }
}

/// Collects rate samples chunk by chunk (e.g. rows streamed from a file) and turns them into a
/// [`Phase`] at the end, without ever holding more than one f64 per sample.
#[derive(Debug, Clone, Default)]
pub struct RateCollector {
    y: Vec<f64>,
}

impl RateCollector {
    /// An empty collector; `capacity_hint` pre-reserves space when the length is known.
    pub fn with_capacity(capacity_hint: usize) -> Self {
        Self {
            y: Vec::with_capacity(capacity_hint),
        }
    }

    /// Appends one rate sample.
    #[inline]
    pub fn push(&mut self, v: f64) {
        self.y.push(v);
    }

    /// Number of samples collected so far.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// True when nothing has been pushed.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// Converts the collected samples (taken every `tau0` s) to phase, in place.
    pub fn finish(self, tau0: f64) -> Result<Phase, Error> {
        Phase::from_rate_vec(self.y, tau0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_to_phase_matches_stable32_convention() {
        let p = Phase::from_rate(&[1.0, 3.0, 2.0], 0.5).unwrap();
        // mean 2 → deviations −1, 1, 0; × 0.5 → −0.5, 0.5, 0; cumsum with leading zero.
        assert_eq!(p.values(), &[0.0, -0.5, 0.0, 0.0]);
        assert_eq!(p.len(), 4);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            Phase::from_rate(&[1.0, f64::NAN, 2.0], 1.0),
            Err(Error::NonFinite { index: 1 })
        ));
        assert!(Phase::from_rate(&[1.0, 2.0], 0.0).is_err());
        assert!(Phase::from_rate(&[1.0], 1.0).is_err());
    }
}
