//! The variance estimators, reading the phase in place (no copy per τ): one O(N) pass per
//! averaging factor m, except OADEV, which sums all factors together in a few cache-blocked passes.
//!
//! Definitions follow NIST SP 1065 (Riley 2008) §5.2, with x the phase and τ = m τ₀:
//! * ADEV (non-overlapping) / OADEV: `σ² = Σ (x[i+2m] − 2x[i+m] + x[i])² / (2 n τ²)`, i stepping by m
//!   or by 1; n = number of terms.
//! * MDEV: `σ² = Σᵢ (Σ_{j=i}^{i+m−1} x[j+2m] − 2x[j+m] + x[j])² / (2 m² τ² n)`.
//! * HDEV / OHDEV: `σ² = Σ (x[i+3m] − 3x[i+2m] + 3x[i+m] − x[i])² / (6 n τ²)`.
//! * TOTDEV: OADEV terms over the record extended by reflection at both ends, n = N − 2
//!   (SP 1065 eq. 25).

use serde::{Deserialize, Serialize};

use crate::kernels::{self, Kernels, Simd, WithKernels};
use crate::phase::{CompensatedSum, Phase};
use crate::sweep::OadevSums;

/// Which deviation to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Deviation {
    /// Non-overlapping Allan deviation.
    Adev,
    /// Overlapping Allan deviation (the default for IMU characterisation).
    Oadev,
    /// Modified Allan deviation.
    Mdev,
    /// Non-overlapping Hadamard deviation.
    Hdev,
    /// Overlapping Hadamard deviation.
    Ohdev,
    /// Total deviation (reflected-record overlapping Allan).
    Totdev,
}

impl Deviation {
    /// Stable32's stop ratio: the largest averaging factor is (number of phase intervals) / ratio.
    pub fn stop_ratio(self) -> usize {
        match self {
            Self::Adev | Self::Hdev => 5,
            Self::Oadev | Self::Mdev | Self::Ohdev => 4,
            Self::Totdev => 2,
        }
    }

    /// Short lower-case name (`oadev`, …).
    pub fn name(self) -> &'static str {
        match self {
            Self::Adev => "adev",
            Self::Oadev => "oadev",
            Self::Mdev => "mdev",
            Self::Hdev => "hdev",
            Self::Ohdev => "ohdev",
            Self::Totdev => "totdev",
        }
    }

    /// Parses a name as printed by [`Deviation::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "adev" => Self::Adev,
            "oadev" => Self::Oadev,
            "mdev" => Self::Mdev,
            "hdev" => Self::Hdev,
            "ohdev" => Self::Ohdev,
            "totdev" => Self::Totdev,
            _ => return None,
        })
    }

    /// Number of terms the estimator sums for averaging factor `m` on `len` phase points
    /// (0 when `m` is too large).
    pub fn term_count(self, len: usize, m: usize) -> usize {
        if m == 0 {
            return 0;
        }
        let intervals = len.saturating_sub(1);
        match self {
            Self::Oadev => len.saturating_sub(2 * m),
            Self::Adev => (intervals / m).saturating_sub(1),
            Self::Mdev => (len + 1).saturating_sub(3 * m),
            Self::Ohdev => len.saturating_sub(3 * m),
            Self::Hdev => (intervals / m).saturating_sub(2),
            Self::Totdev => {
                if m <= intervals.saturating_sub(1) {
                    len.saturating_sub(2)
                } else {
                    0
                }
            }
        }
    }
}

/// Sum of squares of the second differences x[i+2m] − 2x[i+m] + x[i] for i = 0, m, 2m, … (n terms,
/// the non-overlapping ADEV; OADEV goes through [`crate::kernels`]).
fn strided_second_diff_sq_sum(x: &[f64], m: usize, n: usize) -> f64 {
    (0..n)
        .map(|k| {
            let i = k * m;
            let d = x[i + 2 * m] - 2.0 * x[i + m] + x[i];
            d * d
        })
        .sum()
}

/// Overlapping Allan variances for all `factors` in a few cache-blocked passes over the phase
/// (docs/allan.md, Speed), with the fastest kernels the CPU supports ([`oadev_variances_with`]
/// to choose). Returns `(variance, n)` per factor (`None` where m leaves no term);
/// `progress(done, total)` is called every few blocks with the terms summed so far.
pub fn oadev_variances(
    phase: &Phase,
    factors: &[usize],
    progress: &mut dyn FnMut(u64, u64),
) -> Vec<Option<(f64, usize)>> {
    oadev_variances_with(phase, factors, Simd::Auto, progress)
}

/// [`oadev_variances`] with an explicit instruction-set choice (e.g. [`Simd::Baseline`] to
/// measure or reproduce the portable path).
pub fn oadev_variances_with(
    phase: &Phase,
    factors: &[usize],
    simd: Simd,
    progress: &mut dyn FnMut(u64, u64),
) -> Vec<Option<(f64, usize)>> {
    let x = phase.values();
    let counts: Vec<usize> = factors
        .iter()
        .map(|&m| Deviation::Oadev.term_count(x.len(), m))
        .collect();
    let sums = kernels::dispatch(
        simd,
        OadevSums {
            x,
            factors,
            counts: &counts,
            progress,
        },
    );
    factors
        .iter()
        .zip(counts.iter().zip(&sums))
        .map(|(&m, (&n, &sum))| {
            (n > 0).then(|| {
                let tau = m as f64 * phase.tau0();
                (sum / (2.0 * n as f64 * tau * tau), n)
            })
        })
        .collect()
}

/// One factor's overlapping sum (the single-τ [`variance`] path).
struct OneOadev<'a> {
    x: &'a [f64],
    m: usize,
    n: usize,
}

impl WithKernels for OneOadev<'_> {
    type Output = f64;

    #[inline(always)]
    fn run<K: Kernels>(self, k: K) -> f64 {
        let (x, m, n) = (self.x, self.m, self.n);
        k.second_diff_sq_sum(&x[..n], &x[m..m + n], &x[2 * m..2 * m + n])
    }
}

/// Sum of squares of third differences x[i+3m] − 3x[i+2m] + 3x[i+m] − x[i].
fn third_diff_sq_sum(x: &[f64], m: usize, n: usize, stride: usize) -> f64 {
    if stride == 1 {
        let a = &x[..n];
        let b = &x[m..m + n];
        let c = &x[2 * m..2 * m + n];
        let e = &x[3 * m..3 * m + n];
        let mut acc = [0.0f64; 4];
        let mut i = 0;
        while i + 4 <= n {
            for k in 0..4 {
                let d = e[i + k] - 3.0 * c[i + k] + 3.0 * b[i + k] - a[i + k];
                acc[k] += d * d;
            }
            i += 4;
        }
        let mut tail = 0.0;
        while i < n {
            let d = e[i] - 3.0 * c[i] + 3.0 * b[i] - a[i];
            tail += d * d;
            i += 1;
        }
        acc.iter().sum::<f64>() + tail
    } else {
        (0..n)
            .map(|k| {
                let i = k * stride;
                let d = x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i];
                d * d
            })
            .sum()
    }
}

/// Modified Allan: window sums of second differences, updated by one add and one subtract per
/// step with a compensated running sum so that drift stays at the rounding level over millions of
/// steps.
fn mod_sq_sum(x: &[f64], m: usize, n: usize) -> f64 {
    let d = |j: usize| x[j + 2 * m] - 2.0 * x[j + m] + x[j];
    let mut window = CompensatedSum::default();
    for j in 0..m {
        window.add(d(j));
    }
    let mut acc = 0.0;
    for i in 0..n {
        let s = window.value();
        acc += s * s;
        if i + 1 < n {
            window.add(d(i + m));
            window.add(-d(i));
        }
    }
    acc
}

/// Total variance sum over the doubly reflected record (SP 1065 eq. 25), without building the
/// extended array: the reflected value is computed from the index.
fn tot_sq_sum(x: &[f64], m: usize) -> f64 {
    let len = x.len();
    let last = len - 1;
    let first = x[0];
    let end = x[last];
    // Extended phase x*(k) for signed index k (0-based): reflection about both ends.
    let xs = |k: isize| -> f64 {
        if k < 0 {
            2.0 * first - x[(-k) as usize]
        } else if k as usize > last {
            2.0 * end - x[2 * last - k as usize]
        } else {
            x[k as usize]
        }
    };
    let mi = m as isize;
    (1..last as isize)
        .map(|i| {
            let d = xs(i - mi) - 2.0 * xs(i) + xs(i + mi);
            d * d
        })
        .sum()
}

/// Variance (not deviation) and number of terms for one averaging factor `m`.
/// Returns `None` when `m` leaves no term.
pub fn variance(phase: &Phase, dev: Deviation, m: usize) -> Option<(f64, usize)> {
    let x = phase.values();
    let n = dev.term_count(x.len(), m);
    if n == 0 {
        return None;
    }
    let tau = m as f64 * phase.tau0();
    let tau2 = tau * tau;
    let var = match dev {
        Deviation::Oadev => {
            kernels::dispatch(Simd::Auto, OneOadev { x, m, n }) / (2.0 * n as f64 * tau2)
        }
        Deviation::Adev => strided_second_diff_sq_sum(x, m, n) / (2.0 * n as f64 * tau2),
        Deviation::Mdev => {
            let mf = m as f64;
            mod_sq_sum(x, m, n) / (2.0 * mf * mf * tau2 * n as f64)
        }
        Deviation::Ohdev => third_diff_sq_sum(x, m, n, 1) / (6.0 * n as f64 * tau2),
        Deviation::Hdev => third_diff_sq_sum(x, m, n, m) / (6.0 * n as f64 * tau2),
        Deviation::Totdev => tot_sq_sum(x, m) / (2.0 * n as f64 * tau2),
    };
    Some((var, n))
}

/// Amount of work (phase points touched) one averaging factor costs, for progress reporting.
pub(crate) fn work(len: usize, dev: Deviation, m: usize) -> u64 {
    (dev.term_count(len, m) as u64).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn term_counts_match_stable32() {
        // PHASE.DAT: 1001 phase points.
        assert_eq!(Deviation::Oadev.term_count(1001, 1), 999);
        assert_eq!(Deviation::Oadev.term_count(1001, 128), 745);
        assert_eq!(Deviation::Adev.term_count(1001, 2), 499);
        assert_eq!(Deviation::Adev.term_count(1001, 128), 6);
        assert_eq!(Deviation::Mdev.term_count(1001, 2), 996);
        assert_eq!(Deviation::Mdev.term_count(1001, 128), 618);
        assert_eq!(Deviation::Hdev.term_count(1001, 128), 5);
        assert_eq!(Deviation::Ohdev.term_count(1001, 1), 998);
        assert_eq!(Deviation::Totdev.term_count(1001, 256), 999);
    }
}
