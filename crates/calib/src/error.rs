//! The one error type of the calibration fits.

/// Why a calibration could not be computed. Every variant says what the user has to change.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum Error {
    /// Fewer static poses / rate segments / samples than the fit needs.
    #[error("too few {what}: found {found}, need at least {need}")]
    TooFew {
        /// What was counted ("static poses", "rate segments", ...).
        what: &'static str,
        /// How many were found.
        found: usize,
        /// How many the fit needs.
        need: usize,
    },
    /// A sample is NaN or infinite.
    #[error("non-finite value in {what} at sample {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Sample index (0-based).
        index: usize,
    },
    /// A sample in a used interval reaches the sensor's full scale.
    #[error(
        "saturated {what} sample {index} (axis {axis}: |{value:.4}| >= {limit:.4}); re-record that pose within range or exclude it"
    )]
    Saturated {
        /// Which input.
        what: &'static str,
        /// Sample index.
        index: usize,
        /// Axis 0 = x, 1 = y, 2 = z.
        axis: usize,
        /// The sample value (SI).
        value: f64,
        /// The saturation limit used (SI).
        limit: f64,
    },
    /// The data do not span the space the model needs (e.g. magnetometer data from one plane).
    #[error("degenerate geometry: {0}")]
    Degenerate(String),
    /// Inputs of inconsistent length or otherwise malformed.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The numerical solver failed.
    #[error("solver failed: {0}")]
    Solver(String),
}

/// Result alias for the fits.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that every component of every sample is finite.
pub fn check_finite(what: &'static str, samples: &[[f64; 3]]) -> Result<()> {
    match samples
        .iter()
        .position(|s| s.iter().any(|v| !v.is_finite()))
    {
        Some(index) => Err(Error::NonFinite { what, index }),
        None => Ok(()),
    }
}
