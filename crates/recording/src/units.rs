//! Foreign units accepted on import (`--units`), converted to the SI units of the format.

use crate::error::{Error, ErrorKind};

/// Standard gravity, m/s², used to convert from g.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Unit of the accelerometer columns in a foreign file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AccelUnit {
    /// m/s² (the format's unit).
    #[default]
    MetrePerSecond2,
    /// Standard gravities (1 g = 9.80665 m/s²).
    G,
}

/// Unit of the gyroscope columns in a foreign file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GyroUnit {
    /// rad/s (the format's unit).
    #[default]
    RadPerSecond,
    /// Degrees per second.
    DegPerSecond,
}

/// Unit of the magnetometer columns in a foreign file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MagUnit {
    /// µT (the format's unit).
    #[default]
    MicroTesla,
    /// nT.
    NanoTesla,
    /// Milligauss (1 mG = 0.1 µT).
    MilliGauss,
    /// Gauss (1 G = 100 µT).
    Gauss,
}

/// Unit of the time column `t` in a foreign file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeUnit {
    /// Seconds (the format's unit).
    #[default]
    Second,
    /// Milliseconds.
    MilliSecond,
    /// Microseconds.
    MicroSecond,
}

/// The units of a foreign file's sensor and time columns; the default is the format's own SI
/// units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Units {
    /// Unit of `ax ay az`.
    pub accel: AccelUnit,
    /// Unit of `gx gy gz` and `wx_ref wy_ref wz_ref`.
    pub gyro: GyroUnit,
    /// Unit of `mx my mz`.
    pub mag: MagUnit,
    /// Unit of `t`.
    pub time: TimeUnit,
}

impl Units {
    /// Parses a comma-separated list such as `g,deg/s,mG` or `accel=g,gyro=deg/s,mag=gauss`.
    ///
    /// Each item names a unit (`m/s2`, `g`, `rad/s`, `deg/s`, `uT`, `nT`, `mG`, `G`/`gauss`,
    /// and for the time column `s`, `ms`, `us`/`µs`); the bare `g` means standard gravities and
    /// `G` gauss, as in common logger headers.
    pub fn parse(spec: &str) -> Result<Self, Error> {
        let mut units = Units::default();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, value) = match item.split_once('=') {
                Some((k, v)) => (Some(k.trim().to_ascii_lowercase()), v.trim()),
                None => (None, item),
            };
            let bad = || {
                Error::new(ErrorKind::BadUnits(format!(
                    "unknown unit {item:?} (known: m/s2, g, rad/s, deg/s, uT, nT, mG, gauss; time: s, ms, us)"
                )))
            };
            let accel = match value {
                "m/s2" | "m/s^2" | "m/s²" => Some(AccelUnit::MetrePerSecond2),
                "g" => Some(AccelUnit::G),
                _ => None,
            };
            let gyro = match value.to_ascii_lowercase().as_str() {
                "rad/s" => Some(GyroUnit::RadPerSecond),
                "deg/s" | "dps" | "°/s" => Some(GyroUnit::DegPerSecond),
                _ => None,
            };
            let mag = match value {
                "uT" | "µT" | "ut" => Some(MagUnit::MicroTesla),
                "nT" | "nt" => Some(MagUnit::NanoTesla),
                "mG" | "mgauss" | "milligauss" => Some(MagUnit::MilliGauss),
                "G" | "gauss" | "Gs" => Some(MagUnit::Gauss),
                _ => None,
            };
            let time = match value {
                "s" => Some(TimeUnit::Second),
                "ms" => Some(TimeUnit::MilliSecond),
                "us" | "µs" => Some(TimeUnit::MicroSecond),
                _ => None,
            };
            match key.as_deref() {
                None => {
                    if let Some(t) = time {
                        units.time = t;
                    } else if let Some(a) = accel {
                        units.accel = a;
                    } else if let Some(g) = gyro {
                        units.gyro = g;
                    } else if let Some(m) = mag {
                        units.mag = m;
                    } else {
                        return Err(bad());
                    }
                }
                Some("accel" | "acc" | "a") => units.accel = accel.ok_or_else(bad)?,
                Some("gyro" | "gyr" | "w") => units.gyro = gyro.ok_or_else(bad)?,
                Some("mag" | "m") => units.mag = mag.ok_or_else(bad)?,
                Some("t" | "time") => units.time = time.ok_or_else(bad)?,
                Some(k) => {
                    return Err(Error::new(ErrorKind::BadUnits(format!(
                        "unknown sensor {k:?} (use accel=, gyro=, mag=, t=)"
                    ))));
                }
            }
        }
        Ok(units)
    }

    /// The factor that converts column `name` from this file's unit to the format's SI unit.
    pub fn factor(&self, name: &str) -> f64 {
        match name {
            "ax" | "ay" | "az" => match self.accel {
                AccelUnit::MetrePerSecond2 => 1.0,
                AccelUnit::G => STANDARD_GRAVITY,
            },
            "gx" | "gy" | "gz" | "wx_ref" | "wy_ref" | "wz_ref" => match self.gyro {
                GyroUnit::RadPerSecond => 1.0,
                GyroUnit::DegPerSecond => std::f64::consts::PI / 180.0,
            },
            "mx" | "my" | "mz" => match self.mag {
                MagUnit::MicroTesla => 1.0,
                MagUnit::NanoTesla => 1e-3,
                MagUnit::MilliGauss => 0.1,
                MagUnit::Gauss => 100.0,
            },
            "t" => match self.time {
                TimeUnit::Second => 1.0,
                TimeUnit::MilliSecond => 1e-3,
                TimeUnit::MicroSecond => 1e-6,
            },
            _ => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_stamps_in_ms_and_us_convert_to_s() {
        assert_eq!(Units::parse("g,ms").unwrap().factor("t"), 1e-3);
        assert_eq!(Units::parse("t=us").unwrap().factor("t"), 1e-6);
        assert_eq!(Units::parse("deg/s").unwrap().factor("t"), 1.0);
        assert!(Units::parse("t=g").is_err());
    }

    #[test]
    fn parses_shorthand_and_keyed_forms() {
        let u = Units::parse("g,deg/s,mG").unwrap();
        assert_eq!(u.accel, AccelUnit::G);
        assert_eq!(u.gyro, GyroUnit::DegPerSecond);
        assert_eq!(u.mag, MagUnit::MilliGauss);
        let u = Units::parse("mag=gauss, gyro=rad/s").unwrap();
        assert_eq!(u.mag, MagUnit::Gauss);
        assert_eq!(u.accel, AccelUnit::MetrePerSecond2);
        assert!((u.factor("mx") - 100.0).abs() < 1e-12);
        assert!((Units::parse("g").unwrap().factor("az") - 9.80665).abs() < 1e-12);
    }

    #[test]
    fn rejects_unknown_units() {
        let e = Units::parse("furlong/fortnight").unwrap_err();
        assert!(e.to_string().contains("furlong"));
        assert!(Units::parse("accel=deg/s").is_err());
        assert!(Units::parse("baro=hPa").is_err());
    }
}
