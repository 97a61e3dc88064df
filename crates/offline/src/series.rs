//! Evenly spaced series from recordings: the sample rate and what to do where samples are
//! missing, one policy for every input format.
//!
//! A gap is a time step longer than 1.5 nominal sample intervals (lost radio packets show up
//! like this in a decoded recording) or an empty cell in a selected column. [`GapPolicy::Refuse`]
//! names the row of the first one; [`GapPolicy::Interpolate`] fills short gaps (up to `max_fill`
//! missing samples) by linear interpolation between the neighbouring samples of each column —
//! this smooths only the filled samples, which biases ADEV at τ ≈ τ₀ by about the lost fraction
//! and leaves longer τ unaffected — and refuses longer ones; [`GapPolicy::Longest`] keeps the
//! longest gap-free stretch.

use std::fmt;
use std::str::FromStr;

use anyhow::{Context, Result, bail};

/// What to do with gaps in `t` or empty cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GapPolicy {
    /// An error naming the row of the first gap.
    #[default]
    Refuse,
    /// Fill gaps of up to `max_fill` samples linearly; refuse longer ones.
    Interpolate,
    /// Keep the longest gap-free stretch.
    Longest,
}

impl GapPolicy {
    /// The policy's name (`refuse`, `interpolate`, `longest`).
    pub fn name(self) -> &'static str {
        match self {
            GapPolicy::Refuse => "refuse",
            GapPolicy::Interpolate => "interpolate",
            GapPolicy::Longest => "longest",
        }
    }
}

impl fmt::Display for GapPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for GapPolicy {
    type Err = anyhow::Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "refuse" => Ok(GapPolicy::Refuse),
            "interpolate" => Ok(GapPolicy::Interpolate),
            "longest" => Ok(GapPolicy::Longest),
            _ => bail!("unknown gap policy {s:?} (refuse, interpolate or longest)"),
        }
    }
}

/// The gap policy with its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GapOptions {
    /// What to do.
    pub policy: GapPolicy,
    /// Longest gap (missing samples) that [`GapPolicy::Interpolate`] fills.
    pub max_fill: usize,
}

impl Default for GapOptions {
    fn default() -> Self {
        Self {
            policy: GapPolicy::Refuse,
            max_fill: 16,
        }
    }
}

/// Rows buffered to estimate the rate from the median Δt when it is not given.
pub const RATE_PROBE_ROWS: usize = 2001;

/// A sample rate and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Rate {
    /// Samples per second, Hz.
    pub hz: f64,
    /// Where it came from (`--rate`, `metadata rate_hz`, `1/median(dt) of the first N rows`).
    pub source: String,
}

/// `v` when it is a positive, finite rate; `what` names it in the error.
pub fn positive_rate(v: f64, what: &str) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!("{what}: sample rate {v} Hz must be positive and finite")
    }
}

/// The rate from the caller (`given`, Hz) or else from the `rate_hz` metadata; `None` when
/// neither is there. `name` (the input) prefixes a metadata error.
pub fn given_or_metadata(
    given: Option<f64>,
    meta: Option<&str>,
    name: &str,
) -> Result<Option<Rate>> {
    match (given, meta) {
        (Some(r), _) => Ok(Some(Rate {
            hz: positive_rate(r, "--rate")?,
            source: "--rate".into(),
        })),
        (None, Some(m)) => {
            let r: f64 = m
                .trim()
                .parse()
                .with_context(|| format!("{name}: metadata rate_hz={m:?} is not a number"))?;
            Ok(Some(Rate {
                hz: positive_rate(r, "metadata rate_hz")?,
                source: "metadata rate_hz".into(),
            }))
        }
        (None, None) => Ok(None),
    }
}

/// 1 / median of the positive, finite steps between consecutive times `t`, s; `None` when
/// there is no such step.
pub fn median_step_rate(t: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut prev: Option<f64> = None;
    let mut dt = Vec::new();
    for x in t {
        if let Some(p) = prev {
            let d = x - p;
            if d.is_finite() && d > 0.0 {
                dt.push(d);
            }
        }
        prev = Some(x);
    }
    if dt.is_empty() {
        return None;
    }
    let mid = dt.len() / 2;
    let (_, med, _) = dt.select_nth_unstable_by(mid, f64::total_cmp);
    Some(1.0 / *med)
}

/// Why a series was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GapError {
    /// [`GapPolicy::Refuse`] met a gap.
    #[error(
        "gap in the record at {0}; Allan variance needs evenly spaced samples (use --gaps longest to analyse the longest gap-free stretch)"
    )]
    Gap(String),
    /// [`GapPolicy::Interpolate`] met a gap longer than `max_fill`.
    #[error(
        "gap of {missing} samples in column {column} before data row {row}, longer than --max-fill {max_fill}; raise it, or use --gaps longest"
    )]
    TooLong {
        /// Missing samples.
        missing: usize,
        /// The column.
        column: String,
        /// 1-based data row after the gap.
        row: u64,
        /// The limit.
        max_fill: usize,
    },
}

/// Evenly spaced samples of the selected columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Even {
    /// One vector per column, in selection order, all equally long.
    pub data: Vec<Vec<f64>>,
    /// 1-based data row of the first sample kept.
    pub first_row: u64,
    /// Rows read.
    pub rows: u64,
    /// Gaps skipped ([`GapPolicy::Longest`]) or a note of the samples filled
    /// ([`GapPolicy::Interpolate`]); empty under [`GapPolicy::Refuse`].
    pub gaps: Vec<String>,
}

/// Applies the gap policy row by row (bounded memory: only the kept samples are stored).
pub struct Regularizer {
    columns: Vec<String>,
    has_t: bool,
    dt_nominal: f64,
    gaps_opts: GapOptions,
    best: Option<(u64, Vec<Vec<f64>>)>,
    current: Vec<Vec<f64>>,
    current_start: u64,
    gaps: Vec<String>,
    last_t: Option<f64>,
    index: u64,
    last_valid: Vec<Option<f64>>,
    missing: Vec<usize>,
    filled: u64,
}

impl Regularizer {
    /// A regularizer for `columns` sampled at `rate_hz`; rows carry a time value after the
    /// columns when `has_t`.
    pub fn new(columns: Vec<String>, has_t: bool, rate_hz: f64, gaps: GapOptions) -> Self {
        let ncol = columns.len();
        Self {
            columns,
            has_t,
            dt_nominal: 1.0 / rate_hz,
            gaps_opts: gaps,
            best: None,
            current: vec![Vec::new(); ncol],
            current_start: 1,
            gaps: Vec::new(),
            last_t: None,
            index: 0,
            last_valid: vec![None; ncol],
            missing: vec![0; ncol],
            filled: 0,
        }
    }

    /// Rows taken so far.
    pub fn rows(&self) -> u64 {
        self.index
    }

    /// Takes one row: the selected columns' values, then `t` when the series has one.
    pub fn push(&mut self, r: &[f64]) -> Result<(), GapError> {
        let ncol = self.columns.len();
        self.index += 1;
        let index = self.index;
        let dt_nominal = self.dt_nominal;
        if self.gaps_opts.policy == GapPolicy::Interpolate {
            if self.has_t {
                let t = r[ncol];
                if let Some(prev) = self.last_t
                    && t - prev > 1.5 * dt_nominal
                {
                    let k = ((t - prev) / dt_nominal).round() as usize - 1;
                    self.missing.iter_mut().for_each(|m| *m += k);
                }
                if t.is_finite() {
                    self.last_t = Some(t);
                }
            }
            for c in 0..ncol {
                let v = r[c];
                if !v.is_finite() {
                    self.missing[c] += 1;
                    continue;
                }
                if self.missing[c] > 0 {
                    if self.missing[c] > self.gaps_opts.max_fill {
                        return Err(GapError::TooLong {
                            missing: self.missing[c],
                            column: self.columns[c].clone(),
                            row: index,
                            max_fill: self.gaps_opts.max_fill,
                        });
                    }
                    // Leading missing samples have no left neighbour: they are dropped.
                    if let Some(lv) = self.last_valid[c] {
                        let k = self.missing[c];
                        for j in 1..=k {
                            self.current[c].push(lv + (v - lv) * j as f64 / (k + 1) as f64);
                        }
                        self.filled += k as u64;
                    }
                    self.missing[c] = 0;
                }
                self.current[c].push(v);
                self.last_valid[c] = Some(v);
            }
            return Ok(());
        }
        let mut gap: Option<String> = None;
        if let Some(c) = r[..ncol].iter().position(|v| !v.is_finite()) {
            gap = Some(format!(
                "data row {index}: column {} is empty or not finite",
                self.columns[c]
            ));
        }
        if self.has_t {
            let t = r[ncol];
            if let Some(prev) = self.last_t
                && t - prev > 1.5 * dt_nominal
            {
                gap = Some(format!(
                    "data row {index}: t jumps from {prev} s to {t} s (Δt {:.6} s, nominal {:.6} s)",
                    t - prev,
                    dt_nominal
                ));
            }
            if t.is_finite() {
                self.last_t = Some(t);
            }
        }
        let Some(g) = gap else {
            for (c, &v) in self.current.iter_mut().zip(&r[..ncol]) {
                c.push(v);
            }
            return Ok(());
        };
        if self.gaps_opts.policy == GapPolicy::Refuse {
            return Err(GapError::Gap(g));
        }
        self.gaps.push(g);
        let len = self.current[0].len();
        if self.best.as_ref().is_none_or(|(_, b)| len > b[0].len()) {
            let fresh = vec![Vec::new(); ncol];
            self.best = Some((
                self.current_start,
                std::mem::replace(&mut self.current, fresh),
            ));
        } else {
            self.current.iter_mut().for_each(Vec::clear);
        }
        // A row with an empty cell is dropped; a row after a time jump starts the new stretch.
        if r[..ncol].iter().all(|v| v.is_finite()) {
            self.current_start = index;
            for (c, &v) in self.current.iter_mut().zip(&r[..ncol]) {
                c.push(v);
            }
        } else {
            self.current_start = index + 1;
        }
        Ok(())
    }

    /// The kept samples.
    pub fn finish(mut self) -> Even {
        if self.filled > 0 {
            self.gaps.push(format!(
                "{} missing samples filled by linear interpolation",
                self.filled
            ));
        }
        let (first_row, data) = match self.best {
            Some((s, b)) if b[0].len() > self.current[0].len() => (s, b),
            _ => (self.current_start, self.current),
        };
        Even {
            data,
            first_row,
            rows: self.index,
            gaps: self.gaps,
        }
    }
}

/// Applies the gap policy to whole columns in memory (`t` optional, same length).
pub fn regularize(
    columns: &[(&str, &[f64])],
    t: Option<&[f64]>,
    rate_hz: f64,
    gaps: GapOptions,
) -> Result<Even, GapError> {
    let names = columns.iter().map(|(n, _)| n.to_string()).collect();
    let mut reg = Regularizer::new(names, t.is_some(), rate_hz, gaps);
    let n = columns.first().map_or(0, |c| c.1.len());
    let mut row = vec![0.0; columns.len() + usize::from(t.is_some())];
    for i in 0..n {
        for (o, (_, c)) in row.iter_mut().zip(columns) {
            *o = c[i];
        }
        if let Some(t) = t {
            row[columns.len()] = t[i];
        }
        reg.push(&row)?;
    }
    Ok(reg.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_step_ignores_repeats_and_non_finite_steps() {
        let t = [0.0, 0.01, 0.01, 0.02, f64::NAN, 0.03, 0.05];
        assert_eq!(median_step_rate(t), Some(100.0));
        assert_eq!(median_step_rate([1.0]), None);
    }

    #[test]
    fn rate_from_argument_beats_metadata_and_bad_values_are_refused() {
        let r = given_or_metadata(Some(50.0), Some("640"), "x")
            .unwrap()
            .unwrap();
        assert_eq!((r.hz, r.source.as_str()), (50.0, "--rate"));
        let r = given_or_metadata(None, Some(" 640 "), "x")
            .unwrap()
            .unwrap();
        assert_eq!((r.hz, r.source.as_str()), (640.0, "metadata rate_hz"));
        assert!(given_or_metadata(None, None, "x").unwrap().is_none());
        let e = given_or_metadata(None, Some("fast"), "x.csv").unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            "x.csv: metadata rate_hz=\"fast\" is not a number: invalid float literal"
        );
        assert!(given_or_metadata(Some(-1.0), None, "x").is_err());
        assert!(given_or_metadata(None, Some("0"), "x").is_err());
    }

    #[test]
    fn policies_on_a_time_jump() {
        let t: Vec<f64> = (0..10)
            .filter(|&i| i != 4 && i != 5)
            .map(|i| i as f64)
            .collect();
        let v: Vec<f64> = t.iter().map(|x| 2.0 * x).collect();
        let opts = |policy, max_fill| GapOptions { policy, max_fill };
        let e = regularize(&[("v", &v)], Some(&t), 1.0, opts(GapPolicy::Refuse, 16)).unwrap_err();
        assert!(
            e.to_string()
                .contains("data row 5: t jumps from 3 s to 6 s"),
            "{e}"
        );
        let even =
            regularize(&[("v", &v)], Some(&t), 1.0, opts(GapPolicy::Interpolate, 2)).unwrap();
        assert_eq!(
            even.data[0],
            (0..10).map(|i| 2.0 * i as f64).collect::<Vec<_>>()
        );
        assert_eq!(
            even.gaps,
            ["2 missing samples filled by linear interpolation"]
        );
        let e =
            regularize(&[("v", &v)], Some(&t), 1.0, opts(GapPolicy::Interpolate, 1)).unwrap_err();
        assert!(
            matches!(
                e,
                GapError::TooLong {
                    missing: 2,
                    row: 5,
                    ..
                }
            ),
            "{e}"
        );
        let even = regularize(&[("v", &v)], Some(&t), 1.0, opts(GapPolicy::Longest, 0)).unwrap();
        assert_eq!(even.data[0], [12.0, 14.0, 16.0, 18.0]);
        assert_eq!((even.first_row, even.rows, even.gaps.len()), (5, 8, 1));
    }

    #[test]
    fn an_empty_cell_is_a_gap_and_its_row_is_dropped_by_longest() {
        let v = [1.0, 2.0, f64::NAN, 4.0, 5.0, 6.0];
        let o = GapOptions {
            policy: GapPolicy::Longest,
            max_fill: 0,
        };
        let even = regularize(&[("v", &v)], None, 1.0, o).unwrap();
        assert_eq!(even.data[0], [4.0, 5.0, 6.0]);
        assert_eq!(even.first_row, 4);
        let o = GapOptions {
            policy: GapPolicy::Refuse,
            ..o
        };
        let e = regularize(&[("v", &v)], None, 1.0, o).unwrap_err();
        assert!(
            e.to_string().contains("data row 3: column v is empty"),
            "{e}"
        );
    }
}
