//! Configuration errors (scenario configurations come from user TOML files and `--set` options).

/// A scenario configuration that cannot be turned into a motion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A parameter is outside its valid range.
    #[error("invalid scenario parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Configuration key.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// The configuration would need more segments than this crate is willing to allocate.
    #[error("scenario too large: {what} needs {count} segments (limit {limit})")]
    TooLarge {
        /// What is being counted.
        what: &'static str,
        /// How many would be needed.
        count: u64,
        /// The limit.
        limit: u64,
    },
    /// Unknown scenario name.
    #[error(
        "unknown scenario `{0}` (known: static, cube, turntable, mag-rotation, climate-chamber, walk)"
    )]
    UnknownScenario(String),
}

/// Checks `lo <= value <= hi` (and finiteness), naming the key in the error.
pub(crate) fn check_range(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
) -> Result<f64, MotionError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(MotionError::InvalidParameter {
            name,
            value,
            reason: range_reason(lo, hi),
        })
    }
}

/// Checks `value > 0` (and finiteness and an upper bound), naming the key in the error.
pub(crate) fn check_positive(name: &'static str, value: f64, hi: f64) -> Result<f64, MotionError> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(value)
    } else {
        Err(MotionError::InvalidParameter {
            name,
            value,
            reason: "must be positive, finite and not absurdly large",
        })
    }
}

fn range_reason(lo: f64, hi: f64) -> &'static str {
    // Static strings keep the error type `Clone + PartialEq` without allocation; the ranges in use
    // are few.
    match (lo, hi) {
        (0.0, 1.0) => "must lie in [0, 1]",
        _ => "out of the valid range (see the crate README)",
    }
}
