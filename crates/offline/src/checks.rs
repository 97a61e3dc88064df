//! Plausibility of options before any work: a NaN, zero or negative number where a positive one
//! is meant is an error naming the option, not a NaN trajectory or a calibration of 1e16.

use anyhow::{Result, bail};

/// `v` when it is a finite number above zero; else an error naming `name` (the option as the
/// CLI spells it, e.g. `--zaru`) and its `unit`.
pub fn positive(name: &str, v: f64, unit: &str) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!("{name} {v} {unit}: give a finite number above 0")
    }
}

/// [`positive`] for an option that may be absent.
pub fn positive_opt(name: &str, v: Option<f64>, unit: &str) -> Result<Option<f64>> {
    v.map(|v| positive(name, v, unit)).transpose()
}

/// `v` when it is finite and not negative.
pub fn non_negative(name: &str, v: f64, unit: &str) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        bail!("{name} {v} {unit}: give a finite number of at least 0")
    }
}

/// Local gravity anywhere on the Earth's surface lies within this band, m/s² (9.780 at the
/// equator to 9.832 at the poles, ±0.01 for altitude and anomalies).
pub const GRAVITY_BAND: (f64, f64) = (9.76, 9.84);

/// A local gravity in [`GRAVITY_BAND`].
pub fn gravity(v: f64) -> Result<f64> {
    let (lo, hi) = GRAVITY_BAND;
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        bail!(
            "--gravity {v} m/s²: local gravity on the Earth's surface is {lo}–{hi} m/s² (give it in m/s², not in g; 9.80665 when unknown)"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_zero_and_negative_are_refused_with_the_option_name() {
        for v in [f64::NAN, 0.0, -1.0, f64::INFINITY] {
            let e = positive("--zaru", v, "rad/s").unwrap_err().to_string();
            assert!(e.starts_with("--zaru"), "{e}");
        }
        assert_eq!(positive("--zaru", 0.01, "rad/s").unwrap(), 0.01);
        assert!(non_negative("--max-fill", 0.0, "samples").is_ok());
        assert!(gravity(1.0).unwrap_err().to_string().contains("not in g"));
        assert!(gravity(0.0).is_err() && gravity(f64::NAN).is_err());
        assert_eq!(gravity(9.81).unwrap(), 9.81);
    }
}
