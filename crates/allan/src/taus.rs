//! Averaging-time grids, as averaging factors m (τ = m τ₀).
//!
//! Every generated grid also contains m = round(1 s / τ₀) when the rate is an integer number of
//! samples per second, so that τ = 1 s (where the white-noise density is read) is an exact grid
//! point: at 340 Hz the octave grid alone jumps from m = 256 (0.753 s) to m = 512 (1.506 s).

use crate::Error;
use crate::estimators::Deviation;

/// How to choose the averaging times.
#[derive(Debug, Clone, PartialEq)]
pub enum TauGrid {
    /// m = 1, 2, 4, 8, … (the closest-to-independent set; good for fitting).
    Octave,
    /// m = 1, 2, 5, 10, 20, 50, … .
    Decade,
    /// About `n` logarithmically spaced m per decade, anchored so that τ = 1 s is a point.
    PerDecade(u32),
    /// Explicit averaging times in s; each is rounded to the nearest integer m.
    Explicit(Vec<f64>),
    /// Every m from 1 to the stop-ratio limit (O(N²) in total: short series only).
    All,
}

impl Default for TauGrid {
    fn default() -> Self {
        Self::PerDecade(10)
    }
}

impl TauGrid {
    /// Parses `octave`, `decade`, `all`, `N/decade` (e.g. `10/decade`) or a comma-separated list of
    /// τ values in s.
    pub fn parse(text: &str) -> Result<Self, Error> {
        let t = text.trim();
        match t {
            "octave" => return Ok(Self::Octave),
            "decade" => return Ok(Self::Decade),
            "all" => return Ok(Self::All),
            _ => {}
        }
        if let Some(n) = t.strip_suffix("/decade") {
            return match n.trim().parse::<u32>() {
                Ok(n) if (1..=1000).contains(&n) => Ok(Self::PerDecade(n)),
                _ => Err(Error::BadTaus(format!(
                    "{text:?}: expected N/decade with N in 1..=1000"
                ))),
            };
        }
        let mut taus = Vec::new();
        for part in t.split(',') {
            let v: f64 = part.trim().parse().map_err(|_| {
                Error::BadTaus(format!(
                    "{part:?} in {text:?} is not a number (expected octave, decade, all, N/decade or a list of τ in s)"
                ))
            })?;
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::BadTaus(format!("τ = {v} must be positive")));
            }
            taus.push(v);
        }
        Ok(Self::Explicit(taus))
    }

    /// The averaging factors for a record of `len` phase points at sample interval `tau0` (s),
    /// ascending, de-duplicated, limited to the deviation's stop ratio (m ≤ (len − 1)/ratio) and to
    /// m values that leave at least one term.
    pub fn factors(&self, len: usize, tau0: f64, dev: Deviation) -> Vec<usize> {
        let intervals = len.saturating_sub(1);
        let max_m = (intervals / dev.stop_ratio()).max(1);
        let mut ms: Vec<usize> = match self {
            Self::Octave => std::iter::successors(Some(1usize), |m| m.checked_mul(2))
                .take_while(|&m| m <= max_m)
                .collect(),
            Self::Decade => {
                let mut v = Vec::new();
                let mut p = 1usize;
                'outer: loop {
                    for k in [1usize, 2, 5] {
                        let m = k.saturating_mul(p);
                        if m > max_m {
                            break 'outer;
                        }
                        v.push(m);
                    }
                    p = match p.checked_mul(10) {
                        Some(p) => p,
                        None => break,
                    };
                }
                v
            }
            Self::PerDecade(n) => {
                let n = f64::from((*n).max(1));
                let anchor = one_second_factor(tau0).map_or(1.0, |m| m as f64);
                let lo = (1.0f64 / anchor).log10();
                let hi = (max_m as f64 / anchor).log10();
                let j0 = (lo * n).floor() as i64;
                let j1 = (hi * n).ceil() as i64;
                (j0..=j1)
                    .map(|j| (anchor * 10f64.powf(j as f64 / n)).round() as usize)
                    .filter(|&m| m >= 1 && m <= max_m)
                    .collect()
            }
            Self::Explicit(taus) => taus
                .iter()
                .map(|&t| (t / tau0).round())
                .filter(|&m| m >= 1.0 && m <= intervals as f64)
                .map(|m| m as usize)
                .collect(),
            Self::All => (1..=max_m).collect(),
        };
        if !matches!(self, Self::Explicit(_))
            && let Some(m1) = one_second_factor(tau0)
            && m1 <= max_m
        {
            ms.push(m1);
        }
        ms.sort_unstable();
        ms.dedup();
        ms.retain(|&m| dev.term_count(len, m) > 0);
        ms
    }
}

/// The m with m τ₀ = 1 s, when the rate 1/τ₀ is an integer (within 1e-9 relative).
pub fn one_second_factor(tau0: f64) -> Option<usize> {
    let rate = 1.0 / tau0;
    let r = rate.round();
    ((rate - r).abs() <= 1e-9 * r && r >= 1.0).then_some(r as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octave_at_340_hz_contains_one_second() {
        let ms = TauGrid::Octave.factors(4_896_001, 1.0 / 340.0, Deviation::Oadev);
        assert!(ms.contains(&340));
        assert!(ms.contains(&256) && ms.contains(&512));
        assert_eq!(*ms.last().unwrap(), 1 << 20);
    }

    #[test]
    fn per_decade_is_anchored_at_one_second() {
        let ms = TauGrid::PerDecade(10).factors(4_896_001, 1.0 / 340.0, Deviation::Oadev);
        assert!(ms.contains(&340) && ms.contains(&3400) && ms.contains(&34) && ms.contains(&1));
        assert!(ms.len() > 55 && ms.len() < 70, "{}", ms.len());
    }

    #[test]
    fn stop_ratio_and_parse() {
        let ms = TauGrid::Octave.factors(1001, 1.0, Deviation::Oadev);
        assert_eq!(ms, vec![1, 2, 4, 8, 16, 32, 64, 128]);
        let ms = TauGrid::Octave.factors(1001, 1.0, Deviation::Totdev);
        assert_eq!(*ms.last().unwrap(), 256);
        assert_eq!(TauGrid::parse("octave").unwrap(), TauGrid::Octave);
        assert_eq!(TauGrid::parse("7/decade").unwrap(), TauGrid::PerDecade(7));
        assert_eq!(
            TauGrid::parse("1, 3").unwrap(),
            TauGrid::Explicit(vec![1.0, 3.0])
        );
        assert!(TauGrid::parse("1,x").is_err());
        assert!(TauGrid::parse("-1").is_err());
        let ms = TauGrid::Decade.factors(1001, 1.0, Deviation::Oadev);
        assert_eq!(ms, vec![1, 2, 5, 10, 20, 50, 100, 200]);
    }
}
