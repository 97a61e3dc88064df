//! Errors for input the filters cannot process.

/// Why a recording could not be tracked. Every variant names the offending sample index
/// (0-based, in the order given to the tracker).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The input has no samples.
    #[error("no samples to track")]
    Empty,
    /// A time stamp, acceleration, angular rate or magnetic field value is NaN or infinite.
    #[error("sample {index}: {field} is not a finite number ({value})")]
    NonFinite {
        /// Sample index.
        index: usize,
        /// Which quantity (`t`, `ax`, `gy`, `mz`, ...).
        field: &'static str,
        /// The value found.
        value: f64,
    },
    /// Time does not increase from one sample to the next (a repeated row that is an exact copy
    /// of the previous one is tolerated and gets the previous state).
    #[error(
        "sample {index}: time {t} s does not increase (previous sample at {t_prev} s); \
         time stamps must strictly increase"
    )]
    NonIncreasingTime {
        /// Sample index.
        index: usize,
        /// Time of the previous sample (s).
        t_prev: f64,
        /// Time of this sample (s).
        t: f64,
    },
    /// A configuration value is outside its valid range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The reference trajectory given to a metric does not match the estimate.
    #[error("reference has {reference} samples but the estimate has {estimate}")]
    LengthMismatch {
        /// Samples in the reference.
        reference: usize,
        /// Samples in the estimate.
        estimate: usize,
    },
}
