//! Residual summaries (the paper's eq. 11 RMS and friends).

use serde::{Deserialize, Serialize};

/// Summary of a set of residuals, in the unit of the residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ResidualStats {
    /// Number of residuals.
    pub n: usize,
    /// Root mean square, eq. (11).
    pub rms: f64,
    /// Mean (signed).
    pub mean: f64,
    /// Largest absolute value.
    pub max_abs: f64,
}

impl ResidualStats {
    /// Summarises `r` (empty input gives all zeros).
    pub fn of(r: impl IntoIterator<Item = f64>) -> ResidualStats {
        let (mut n, mut s, mut s2, mut mx) = (0usize, 0.0, 0.0, 0.0f64);
        for v in r {
            n += 1;
            s += v;
            s2 += v * v;
            mx = mx.max(v.abs());
        }
        if n == 0 {
            return ResidualStats::default();
        }
        ResidualStats {
            n,
            rms: (s2 / n as f64).sqrt(),
            mean: s / n as f64,
            max_abs: mx,
        }
    }
}
