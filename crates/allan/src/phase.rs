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

/// Rate samples per block of the two-level sums below: inside a block a plain running sum (its
/// error is ε times the small block-local partial sums), across blocks a compensated sum.
const BLOCK: usize = 1024;

/// Σ f(v) over `values`: plain sums per block, Neumaier-compensated across blocks.
fn blocked_sum(values: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let mut total = CompensatedSum::default();
    for chunk in values.chunks(BLOCK) {
        let mut acc = [0.0f64; 8];
        let mut it = chunk.chunks_exact(8);
        for c in &mut it {
            for k in 0..8 {
                acc[k] += f(c[k]);
            }
        }
        let tail: f64 = it.remainder().iter().map(|&v| f(v)).sum();
        total.add(acc.iter().sum::<f64>() + tail);
    }
    total.value()
}

/// Rate samples per chain of [`prefix_sum_in_place`]; [`CHAINS`] of them make one [`BLOCK`].
const SUB: usize = BLOCK / CHAINS;
/// Independent running sums per block: one sum is a chain of dependent additions (one per
/// adder latency); four run in parallel on the adder ports.
const CHAINS: usize = 4;

/// Replaces `y[k]` by x[k] = Σ_{j<k} (y_j − μ)·τ0 in place and returns x[len] (the sum of all).
///
/// Two-level sums as in [`blocked_sum`]: within a sub-block of [`SUB`] samples a plain running sum
/// (error ε times the small sub-block partial sums), the sub-block starts from a compensated sum
/// of everything before, so the error of x stays O(ε·|x|) over millions of samples. Each sample is
/// read before its slot is overwritten, so no second array is needed.
fn prefix_sum_in_place(y: &mut [f64], mu: f64, tau0: f64) -> f64 {
    let term = |v: f64| (v - mu) * tau0;
    let mut prefix = CompensatedSum::default();
    let (blocks, tail) = y.as_chunks_mut::<BLOCK>();
    for block in blocks {
        let (subs, _) = block.as_chunks_mut::<SUB>();
        let mut base = [0.0f64; CHAINS];
        for (b, sub) in base.iter_mut().zip(subs.iter()) {
            *b = prefix.value();
            prefix.add(blocked_sum(sub, term));
        }
        let mut local = [0.0f64; CHAINS];
        // Step j advances every chain by one sample: the index runs across the sub-blocks on
        // purpose, so the iterator form clippy suggests does not apply.
        #[allow(clippy::needless_range_loop)]
        for j in 0..SUB {
            for c in 0..CHAINS {
                let v = subs[c][j];
                subs[c][j] = base[c] + local[c];
                local[c] += term(v);
            }
        }
    }
    let base = prefix.value();
    let mut local = 0.0;
    for slot in tail.iter_mut() {
        let v = *slot;
        *slot = base + local;
        local += term(v);
    }
    prefix.add(local);
    prefix.value()
}

impl Phase {
    /// Builds phase from rate (frequency) samples taken every `tau0` seconds, consuming the buffer so
    /// that no second array is needed: the conversion happens in place (peak memory = the input;
    /// give the vector capacity for one more element to avoid a reallocation).
    pub fn from_rate_vec(mut y: Vec<f64>, tau0: f64) -> Result<Self, Error> {
        check_tau0(tau0)?;
        if y.len() < 2 {
            return Err(Error::TooShort {
                len: y.len(),
                need: 2,
            });
        }
        let n = y.len();
        let total = blocked_sum(&y, |v| v);
        // A NaN or infinity makes the sum non-finite, so the finiteness scan only runs then (it
        // names the first bad sample); finite samples whose sum overflows are averaged scaled.
        let mu = if total.is_finite() {
            total / n as f64
        } else {
            check_finite(&y)?;
            let inv_n = 1.0 / n as f64;
            blocked_sum(&y, |v| v * inv_n)
        };
        y.push(0.0);
        let last = prefix_sum_in_place(&mut y[..n], mu, tau0);
        y[n] = last;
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
            return Err(Error::TooShort {
                len: x.len(),
                need: 3,
            });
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

    /// The blocked, multi-chain prefix sum equals a compensated sequential one across blocks and
    /// the tail, within the worst case of plain summation over one sub-block ((SUB + 4) ε Σ|t|);
    /// a misplaced or dropped term would be off by a whole |t| ≈ 1e-3.
    #[test]
    fn prefix_sum_matches_sequential_reference() {
        let n = 3 * BLOCK + 37;
        let y: Vec<f64> = crate::testdata::uniform(7)
            .take(n)
            .map(|u| 0.25 + u)
            .collect();
        let tau0 = 1.0 / 340.0;
        let p = Phase::from_rate(&y, tau0).unwrap();
        assert_eq!(p.len(), n + 1);
        let mu = blocked_sum(&y, |v| v) / n as f64;
        let mut exact = CompensatedSum::default();
        let mut scale = 0.0f64;
        for (k, &v) in y.iter().enumerate() {
            let got = p.values()[k];
            let want = exact.value();
            let tol = 2.0 * (SUB + 4) as f64 * f64::EPSILON * scale;
            assert!((got - want).abs() <= tol, "x[{k}]: {got} vs {want}");
            let t = (v - mu) * tau0;
            exact.add(t);
            scale += t.abs();
        }
        let tol = 2.0 * (SUB + 4) as f64 * f64::EPSILON * scale;
        assert!((p.values()[n] - exact.value()).abs() <= tol);
    }

    #[test]
    fn huge_finite_samples_do_not_overflow_the_mean() {
        let p = Phase::from_rate(&[1e308, 1e308, 1e308], 1.0).unwrap();
        assert_eq!(p.values(), &[0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            Phase::from_rate(&[1.0, f64::NAN, 2.0], 1.0),
            Err(Error::NonFinite { index: 1 })
        ));
        assert!(matches!(
            Phase::from_rate(&[1.0, 2.0, f64::INFINITY, f64::NAN], 1.0),
            Err(Error::NonFinite { index: 2 })
        ));
        assert!(Phase::from_rate(&[1.0, 2.0], 0.0).is_err());
        assert!(Phase::from_rate(&[1.0], 1.0).is_err());
    }
}
