//! Allan deviation of static recordings and the paper's Table IV noise figures (docs/allan.md).
//!
//! A CSV file is streamed row by row; only the selected columns are kept, one f64 per sample,
//! and turned into phase in place, so memory is 8 bytes × samples × columns whatever the file
//! size. MCAP recordings and raw streams are decoded first and then go through the same rate
//! inference and gap policy ([`crate::series`]).

use std::path::Path;

use allan::analysis::{NoiseModel, Options, analyse as analyse_curve};
use allan::{Phase, edf, params};
use anyhow::{Result, bail};
use serde::Serialize;

pub use allan::{Curve, Deviation, NoiseParams, Point, TauGrid};

use crate::input::{InputOptions, Source};
use crate::notice::Notify;
use crate::series::{self, GapOptions, RATE_PROBE_ROWS, Rate, Regularizer};

/// What to analyse and how.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanOptions {
    /// Columns to analyse; `None` = the gyro/accelerometer columns that are present
    /// ([`DEFAULT_COLUMNS`]), else the only non-`t` column.
    pub columns: Option<Vec<String>>,
    /// Sample rate, Hz; `None` = the `rate_hz` metadata, else 1/median Δt of the first rows.
    pub rate_hz: Option<f64>,
    /// τ grid.
    pub taus: TauGrid,
    /// Deviation of the table (the Table IV figures always use overlapping ADEV).
    pub deviation: Deviation,
    /// Two-sided confidence level of the `lo`/`hi` bounds, in (0, 1).
    pub confidence: f64,
    /// What to do with gaps.
    pub gaps: GapOptions,
    /// How to read the input.
    pub input: InputOptions,
}

impl Default for AllanOptions {
    fn default() -> Self {
        Self {
            columns: None,
            rate_hz: None,
            taus: TauGrid::PerDecade(10),
            deviation: Deviation::Oadev,
            confidence: edf::ONE_SIGMA,
            gaps: GapOptions::default(),
            input: InputOptions::default(),
        }
    }
}

/// How far loading and analysis have got, for a progress display. Every method has a no-op
/// default; `()` reports nothing.
pub trait Progress {
    /// Rows read so far (called every 65 536 rows).
    fn rows_read(&mut self, _rows: u64) {}
    /// Reading is over.
    fn read_done(&mut self) {}
    /// Analysis of `column` starts.
    fn column(&mut self, _column: &str) {}
    /// Fraction of the whole analysis done, 0–1.
    fn analysed(&mut self, _fraction: f64) {}
    /// Analysis is over.
    fn analysis_done(&mut self) {}
}

impl Progress for () {}

/// Columns analysed by default, when present.
pub const DEFAULT_COLUMNS: [&str; 6] = ["gx", "gy", "gz", "ax", "ay", "az"];

/// Unit of a column's rate samples, from its name (SI, docs/FORMATS.md).
pub fn unit_of(column: &str) -> &'static str {
    match column {
        "gx" | "gy" | "gz" | "wx_ref" | "wy_ref" | "wz_ref" => "rad/s",
        "ax" | "ay" | "az" => "m/s^2",
        "mx" | "my" | "mz" => "uT",
        "temp" | "temp_gyro" => "degC",
        _ => "u",
    }
}

/// Evenly spaced samples of the selected columns, ready for analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The input, as named in messages and the summary.
    pub input: String,
    /// Column names, in analysis order.
    pub columns: Vec<String>,
    /// Rate samples per column (column units), all equally long.
    pub data: Vec<Vec<f64>>,
    /// Sample rate and where it came from.
    pub rate: Rate,
    /// 1-based data row of the first sample kept.
    pub first_row: u64,
    /// Data rows in the input.
    pub rows_total: u64,
    /// Gaps skipped, or a note of the samples filled.
    pub gaps: Vec<String>,
}

impl Series {
    /// Samples per column.
    pub fn samples(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }
}

/// The columns to analyse: `requested`, or the defaults found among `available`.
pub fn pick_columns(requested: Option<&[String]>, available: &[String]) -> Result<Vec<String>> {
    if let Some(c) = requested {
        let c: Vec<String> = c
            .iter()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect();
        if c.is_empty() {
            bail!("--columns is empty");
        }
        for name in &c {
            if !available.iter().any(|a| a == name) {
                bail!(
                    "column {name:?} is not in the file (columns: {})",
                    available.join(",")
                );
            }
        }
        return Ok(c);
    }
    let present: Vec<String> = DEFAULT_COLUMNS
        .iter()
        .filter(|c| available.iter().any(|a| a == *c))
        .map(|c| c.to_string())
        .collect();
    if !present.is_empty() {
        return Ok(present);
    }
    let others: Vec<&String> = available.iter().filter(|a| *a != "t").collect();
    match others.as_slice() {
        [one] => Ok(vec![(*one).clone()]),
        _ => bail!(
            "no gyro/accelerometer columns; choose with --columns (columns: {})",
            available.join(",")
        ),
    }
}

/// Loads the selected columns of `path` (CSV streamed; MCAP and raw streams decoded) as an
/// evenly spaced series under the gap policy. At least 8 samples must remain.
pub fn load(
    path: &Path,
    opts: &AllanOptions,
    progress: &mut dyn Progress,
    notify: Notify,
) -> Result<Series> {
    check(opts)?;
    let name = path.display().to_string();
    let source = Source::open(path, &opts.input, notify)?;
    let series = load_source(source, &name, opts, progress)?;
    let samples = series.samples();
    if samples < 8 {
        bail!("{name}: only {samples} usable samples; need at least 8");
    }
    Ok(series)
}

fn check(opts: &AllanOptions) -> Result<()> {
    if !(opts.confidence > 0.0 && opts.confidence < 1.0) {
        bail!("--confidence {} must be between 0 and 1", opts.confidence);
    }
    Ok(())
}

/// [`load`] from an opened source; `name` is the input in messages.
pub fn load_source(
    source: Source,
    name: &str,
    opts: &AllanOptions,
    progress: &mut dyn Progress,
) -> Result<Series> {
    let available = source.names().to_vec();
    let columns = pick_columns(opts.columns.as_deref(), &available)?;
    let has_t = available.iter().any(|c| c == "t");
    let mut rate = series::given_or_metadata(opts.rate_hz, source.meta("rate_hz"), name)?;
    let mut names: Vec<&str> = columns.iter().map(String::as_str).collect();
    if has_t {
        names.push("t");
    }
    let ncol = columns.len();
    let mut rows = source.select(&names)?;
    let mut row = vec![0.0; names.len()];
    // Without a given rate, buffer the first rows and take the median Δt.
    let mut pending: Vec<Vec<f64>> = Vec::new();
    if rate.is_none() {
        if !has_t {
            bail!("{name}: no `t` column and no rate_hz metadata: give --rate");
        }
        while pending.len() < RATE_PROBE_ROWS && rows.next_row(&mut row)? {
            pending.push(row.clone());
        }
        let Some(hz) = series::median_step_rate(pending.iter().map(|r| r[ncol])) else {
            bail!("{name}: cannot infer the sample rate from `t`: give --rate");
        };
        rate = Some(Rate {
            hz,
            source: format!("1/median(dt) of the first {} rows", pending.len()),
        });
    }
    let rate = rate.unwrap_or(Rate {
        hz: 1.0,
        source: String::new(),
    });
    let mut reg = Regularizer::new(columns.clone(), has_t, rate.hz, opts.gaps);
    let mut push = |r: &[f64], reg: &mut Regularizer| -> Result<()> {
        reg.push(r).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        if reg.rows().is_multiple_of(65_536) {
            progress.rows_read(reg.rows());
        }
        Ok(())
    };
    for r in &pending {
        push(r, &mut reg)?;
    }
    drop(pending);
    while rows.next_row(&mut row)? {
        push(&row, &mut reg)?;
    }
    progress.read_done();
    let even = reg.finish();
    Ok(Series {
        input: name.to_string(),
        columns,
        data: even.data,
        rate,
        first_row: even.first_row,
        rows_total: even.rows,
        gaps: even.gaps,
    })
}

/// One column's curves and noise figures.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnResult {
    /// Column name.
    pub name: String,
    /// Unit of the column's samples ([`unit_of`]).
    pub unit: &'static str,
    /// The table's deviation.
    pub table: Curve,
    /// Overlapping ADEV (the same curve as `table` when the table is OADEV).
    pub oadev: Curve,
    /// IEEE 952 / Table IV figures from `oadev`; `None` when the curve is too short.
    pub params: Option<NoiseParams>,
}

/// The analysis of a series.
#[derive(Debug, Clone, PartialEq)]
pub struct AllanResult {
    /// The input, as named in messages and the summary.
    pub input: String,
    /// Sample rate and where it came from.
    pub rate: Rate,
    /// Samples analysed per column.
    pub samples: usize,
    /// 1-based data row of the first sample analysed.
    pub first_row: u64,
    /// Data rows in the input.
    pub rows_total: u64,
    /// Gaps skipped, or a note of the samples filled.
    pub gaps: Vec<String>,
    /// Deviation of the tables.
    pub deviation: Deviation,
    /// Confidence level of the bounds.
    pub confidence: f64,
    /// One result per column.
    pub columns: Vec<ColumnResult>,
}

impl AllanResult {
    /// Length of the analysed stretch, s.
    pub fn duration_s(&self) -> f64 {
        self.samples as f64 * (1.0 / self.rate.hz)
    }
}

/// Analyses every column of `series` (its buffers become phase in place).
pub fn analyse(
    series: Series,
    opts: &AllanOptions,
    progress: &mut dyn Progress,
) -> Result<AllanResult> {
    check(opts)?;
    let tau0 = 1.0 / series.rate.hz;
    let samples = series.samples();
    let deviation = opts.deviation;
    let copts = Options {
        deviation,
        confidence: opts.confidence,
        noise: NoiseModel::Identify,
    };
    let oadev_opts = Options {
        deviation: Deviation::Oadev,
        ..copts
    };
    let ncol = series.columns.len();
    let passes = if deviation == Deviation::Oadev { 1 } else { 2 };
    let mut columns = Vec::new();
    for (ci, (name, data)) in series.columns.iter().zip(series.data).enumerate() {
        progress.column(name);
        let phase = Phase::from_rate_vec(data, tau0)?;
        let table = analyse_curve(&phase, &opts.taus, &copts, &mut |done, total| {
            progress.analysed(fraction(ci * passes, done, total, ncol * passes));
        });
        let oadev = if deviation == Deviation::Oadev {
            table.clone()
        } else {
            analyse_curve(&phase, &opts.taus, &oadev_opts, &mut |done, total| {
                progress.analysed(fraction(ci * passes + 1, done, total, ncol * passes));
            })
        };
        let params = params::extract(&oadev);
        columns.push(ColumnResult {
            name: name.clone(),
            unit: unit_of(name),
            table,
            oadev,
            params,
        });
    }
    progress.analysis_done();
    Ok(AllanResult {
        input: series.input,
        rate: series.rate,
        samples,
        first_row: series.first_row,
        rows_total: series.rows_total,
        gaps: series.gaps,
        deviation,
        confidence: opts.confidence,
        columns,
    })
}

/// Fraction of the whole analysis done in pass `pass` of `passes` after `done` of `total` steps.
fn fraction(pass: usize, done: u64, total: u64, passes: usize) -> f64 {
    (pass as f64 + done as f64 / total.max(1) as f64) / passes as f64
}

/// [`load`] then [`analyse`].
pub fn run(
    path: &Path,
    opts: &AllanOptions,
    progress: &mut dyn Progress,
    notify: Notify,
) -> Result<AllanResult> {
    let series = load(path, opts, progress, notify)?;
    analyse(series, opts, progress)
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6e}"))
}

/// Writes the table `column,tau,m,n,deviation,lo,hi` (τ in s, deviation in column units).
pub fn write_table(path: &Path, result: &AllanResult) -> Result<()> {
    recording::output::write_with(path, |w| {
        writeln!(w, "column,tau,m,n,deviation,lo,hi")?;
        for r in &result.columns {
            for p in &r.table.points {
                writeln!(
                    w,
                    "{},{:.9e},{},{},{:.9e},{},{}",
                    r.name,
                    p.tau,
                    p.m,
                    p.n,
                    p.dev,
                    fmt_opt(p.lo),
                    fmt_opt(p.hi)
                )?;
            }
        }
        Ok(())
    })?;
    Ok(())
}

#[derive(Serialize)]
struct ColumnSummary<'a> {
    column: &'a str,
    unit: &'static str,
    #[serde(flatten)]
    params: Option<&'a NoiseParams>,
}

#[derive(Serialize)]
struct Summary<'a> {
    input: &'a str,
    rate_hz: f64,
    rate_source: &'a str,
    samples: usize,
    duration_s: f64,
    first_data_row: u64,
    rows_in_file: u64,
    gaps_skipped: &'a [String],
    table_deviation: &'static str,
    summary_deviation: &'static str,
    confidence: f64,
    columns: Vec<ColumnSummary<'a>>,
}

/// The Table IV summary per column as JSON text (pretty-printed, newline-terminated).
pub fn summary_json(result: &AllanResult) -> Result<String> {
    let summary = Summary {
        input: &result.input,
        rate_hz: result.rate.hz,
        rate_source: &result.rate.source,
        samples: result.samples,
        duration_s: result.duration_s(),
        first_data_row: result.first_row,
        rows_in_file: result.rows_total,
        gaps_skipped: &result.gaps,
        table_deviation: result.deviation.name(),
        summary_deviation: "oadev",
        confidence: result.confidence,
        columns: result
            .columns
            .iter()
            .map(|r| ColumnSummary {
                column: &r.name,
                unit: r.unit,
                params: r.params.as_ref(),
            })
            .collect(),
    };
    Ok(serde_json::to_string_pretty(&summary)? + "\n")
}

/// Writes [`summary_json`] to `path`.
pub fn write_summary(path: &Path, result: &AllanResult) -> Result<()> {
    let text = summary_json(result)?;
    Ok(recording::output::write_bytes(path, text.as_bytes())?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::series::GapPolicy;

    /// White rate noise from a small LCG, written as a CSV with optional missing rows.
    fn write_csv(
        dir: &Path,
        name: &str,
        n: usize,
        skip: &[usize],
        meta: bool,
    ) -> std::path::PathBuf {
        let path = dir.join(name);
        let mut s = String::new();
        if meta {
            s.push_str("# rate_hz=100\n");
        }
        s.push_str("t,gx,gy\n");
        let mut state: u64 = 12345;
        for i in 0..n {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            if skip.contains(&i) {
                continue;
            }
            s.push_str(&format!("{},{},{}\n", i as f64 * 0.01, 1e-3 * u, 2e-3 * u));
        }
        std::fs::write(&path, s).unwrap();
        path
    }

    fn run_quiet(path: &Path, opts: &AllanOptions) -> Result<AllanResult> {
        run(path, opts, &mut (), &mut crate::notice::ignore)
    }

    #[test]
    fn writes_table_and_summary() {
        let dir = tempfile::tempdir().unwrap();
        let input = write_csv(dir.path(), "a.csv", 5000, &[], false);
        let out = dir.path().join("t.csv");
        let summary = dir.path().join("s.json");
        let opts = AllanOptions {
            taus: TauGrid::Octave,
            ..Default::default()
        };
        let r = run_quiet(&input, &opts).unwrap();
        write_table(&out, &r).unwrap();
        write_summary(&summary, &r).unwrap();
        let table = std::fs::read_to_string(&out).unwrap();
        let mut lines = table.lines();
        assert_eq!(lines.next(), Some("column,tau,m,n,deviation,lo,hi"));
        let first: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(first[0], "gx");
        assert_eq!(first[2], "1");
        assert_eq!(first[3], "4999");
        // Rate from the median Δt (no metadata): τ = 0.01 s at m = 1; m = 100 (τ = 1 s) present.
        assert!((first[1].parse::<f64>().unwrap() - 0.01).abs() < 1e-12);
        assert!(
            table
                .lines()
                .any(|l| l.starts_with("gy,1.000000000e0,100,"))
        );
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        assert_eq!(s["columns"][0]["column"], "gx");
        assert_eq!(s["columns"][0]["unit"], "rad/s");
        assert!(s["columns"][1]["adev_1s"].as_f64().unwrap() > 0.0);
        assert_eq!(s["rate_source"], "1/median(dt) of the first 2001 rows");
    }

    #[test]
    fn gaps_are_refused_with_the_row_or_filled() {
        let dir = tempfile::tempdir().unwrap();
        let input = write_csv(dir.path(), "g.csv", 3000, &[1000, 1001], true);
        let policy = |policy, max_fill| AllanOptions {
            gaps: GapOptions { policy, max_fill },
            ..Default::default()
        };
        let e = format!(
            "{:#}",
            run_quiet(&input, &policy(GapPolicy::Refuse, 16)).unwrap_err()
        );
        assert!(e.contains("gap") && e.contains("data row 1001"), "{e}");
        let r = run_quiet(&input, &policy(GapPolicy::Interpolate, 16)).unwrap();
        // 2998 rows + 2 filled samples = 3000 samples → 2999 terms at m = 1.
        assert_eq!(r.samples, 3000);
        assert_eq!(r.columns[0].table.points[0].n, 2999);
        let e = run_quiet(&input, &policy(GapPolicy::Interpolate, 1)).unwrap_err();
        assert!(format!("{e:#}").contains("--max-fill"));
        let r = run_quiet(&input, &policy(GapPolicy::Longest, 16)).unwrap();
        assert_eq!(r.columns[0].table.points[0].n, 1997);
        assert_eq!(r.first_row, 1001);
    }

    #[test]
    fn single_column_frequency_record_and_bad_arguments() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("y.csv");
        let mut s = String::from("y\n");
        for i in 0..1000 {
            s.push_str(&format!("{}\n", ((i * 7919) % 1000) as f64 * 1e-9));
        }
        std::fs::write(&path, s).unwrap();
        let e = run_quiet(&path, &AllanOptions::default()).unwrap_err();
        assert!(format!("{e:#}").contains("--rate"));
        let rate = |r| AllanOptions {
            rate_hz: Some(r),
            ..Default::default()
        };
        let r = run_quiet(&path, &rate(1.0)).unwrap();
        assert_eq!(r.columns[0].name, "y");
        assert_eq!(r.columns[0].table.points[0].tau, 1.0);
        assert!(run_quiet(&path, &rate(-1.0)).is_err());
        let opts = AllanOptions {
            columns: Some(vec!["gx".into()]),
            ..Default::default()
        };
        let e = run_quiet(&path, &opts).unwrap_err();
        assert!(format!("{e:#}").contains("not in the file"));
        let opts = AllanOptions {
            confidence: 1.5,
            ..rate(1.0)
        };
        assert!(format!("{:#}", run_quiet(&path, &opts).unwrap_err()).contains("--confidence"));
    }
}
