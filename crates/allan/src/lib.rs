//! Allan variance and noise characterisation (paper sections IV-C..E, IEEE Std 952).
//!
//! Owns: the deviation estimators (overlapping/non-overlapping Allan, modified Allan,
//! overlapping/non-overlapping Hadamard, total), τ grids, Greenhall EDF with chi-square confidence
//! intervals, lag-1 autocorrelation noise identification and IEEE 952 / El-Sheimy noise-parameter
//! extraction (N, B, K, Q, R). Must not know: sensors, files, plots — callers hand it rate or phase
//! samples and a sample interval.
//!
//! Memory: a [`Phase`] holds one f64 per sample (built in place from the rate buffer); every
//! estimator reads it in place, so no copy is made per τ and the peak is the input array plus
//! O(number of τ). Overlapping ADEV sums all τ together in a few cache-blocked passes
//! (`sweep`), with AVX2/FMA kernels picked at run time where the CPU has them ([`kernels`],
//! [`Simd`]); other estimators make one O(N) pass per τ.
//!
//! ```
//! use allan::{Phase, TauGrid, analysis::{analyse, Options}};
//! let rate: Vec<f64> = (0..10_000).map(|i| ((i * 7919) % 1000) as f64 * 1e-3).collect();
//! let phase = Phase::from_rate(&rate, 0.01).unwrap();
//! let curve = analyse(&phase, &TauGrid::Octave, &Options::default(), &mut |_, _| {});
//! assert!(curve.points[0].dev > 0.0 && curve.points[0].n == 9_999);
//! ```
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod analysis;
pub mod edf;
pub mod estimators;
pub mod kernels;
pub mod noise_id;
pub mod params;
pub mod phase;
mod sweep;
pub mod taus;

/// Deterministic test input shared by the unit tests.
#[cfg(test)]
mod testdata {
    /// Uniform values in [0, 1) from a 64-bit LCG started at `seed` (reproducible, no crate).
    pub(crate) fn uniform(seed: u64) -> impl Iterator<Item = f64> {
        std::iter::successors(Some(seed), |s| {
            Some(
                s.wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407),
            )
        })
        .skip(1)
        .map(|s| (s >> 11) as f64 / (1u64 << 53) as f64)
    }

    /// A random walk of `n` steps uniform in [−0.5, 0.5): small differences of large values.
    pub(crate) fn random_walk(n: usize, seed: u64) -> Vec<f64> {
        uniform(seed)
            .take(n)
            .scan(0.0, |v, u| {
                *v += u - 0.5;
                Some(*v)
            })
            .collect()
    }
}

pub use analysis::{Curve, NoiseModel, Options, Point, analyse};
pub use estimators::Deviation;
pub use kernels::Simd;
pub use params::{NoiseParams, extract};
pub use phase::{DataKind, Phase, RateCollector};
pub use taus::TauGrid;

/// Errors for invalid input series or τ specifications.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Sample interval not positive and finite.
    #[error("sample interval τ0 = {0} s must be positive and finite")]
    BadTau0(f64),
    /// Too few samples.
    #[error("series has {len} samples, need at least {need}")]
    TooShort {
        /// Samples given.
        len: usize,
        /// Samples needed.
        need: usize,
    },
    /// A NaN or infinite sample.
    #[error("sample {index} is not finite (NaN marks a gap: split the record or fill it first)")]
    NonFinite {
        /// 0-based index of the offending sample.
        index: usize,
    },
    /// An unparsable τ grid.
    #[error("bad tau specification: {0}")]
    BadTaus(String),
}
