//! `basestation allan INPUT --out TABLE.csv [--summary S.json] [--plot P.png|svg]`: Allan
//! deviation of static recordings and the paper's Table IV noise figures (docs/allan.md).
//!
//! The CSV is streamed row by row (`recording::CsvStream`); only the selected columns are kept,
//! one f64 per sample, and turned into phase in place, so memory is 8 bytes × samples × columns
//! whatever the file size. Gaps — a time step longer than 1.5 nominal sample intervals, or an
//! empty cell in a selected column — are refused by default with the line where they occur;
//! `--gaps interpolate` fills short gaps (up to `--max-fill` missing samples, e.g. packets lost on
//! the radio link) by linear interpolation between the neighbouring samples of each column — this
//! smooths only the filled samples, which biases ADEV at τ ≈ τ₀ by about the lost fraction and
//! leaves longer τ unaffected — and refuses longer ones; `--gaps longest` analyses the longest
//! gap-free stretch instead.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use allan::analysis::{NoiseModel, Options, analyse};
use allan::{Curve, Deviation, NoiseParams, RateCollector, TauGrid, edf, params};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use recording::{CsvStream, ReadOptions};
use serde::Serialize;

use crate::plot::{Figure, de, save};

/// Allan deviation and IEEE 952 noise parameters (N, B, K) of a static recording.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Recording (CSV; MCAP through the common loader). Any single numeric column works too.
    input: PathBuf,
    /// Columns to analyse (default: gx,gy,gz,ax,ay,az that are present, else the only non-`t`
    /// column).
    #[arg(long, value_delimiter = ',')]
    columns: Option<Vec<String>>,
    /// Sample rate in Hz (default: `# rate_hz=` metadata, else 1/median Δt of the first rows).
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// τ grid: `octave`, `decade`, `all`, `N/decade` or a list of τ in s (`0.1,1,10`).
    #[arg(long, default_value = "10/decade")]
    taus: String,
    /// Deviation written to the table (the summary always uses overlapping ADEV).
    #[arg(long, default_value = "oadev", value_parser = ["oadev", "adev", "mdev", "hdev", "ohdev", "totdev"])]
    deviation: String,
    /// Two-sided confidence level of the `lo`/`hi` bounds.
    #[arg(long, default_value_t = edf::ONE_SIGMA)]
    confidence: f64,
    /// What to do with gaps in `t` or empty cells: `refuse` (error), `interpolate` (fill gaps of
    /// up to --max-fill samples linearly, refuse longer ones) or `longest` (analyse the longest
    /// gap-free stretch).
    #[arg(long, default_value = "refuse", value_parser = ["refuse", "interpolate", "longest"])]
    gaps: String,
    /// Longest gap (missing samples) that `--gaps interpolate` fills.
    #[arg(long, default_value_t = 16)]
    max_fill: usize,
    /// Output table `column,tau,m,n,deviation,lo,hi`.
    #[arg(short, long)]
    out: PathBuf,
    /// Table IV summary per column (JSON).
    #[arg(long)]
    summary: Option<PathBuf>,
    /// Log-log plot (PNG or SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Plot title.
    #[arg(long, default_value = "Allan deviation")]
    title: String,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

const DEFAULT_COLUMNS: [&str; 6] = ["gx", "gy", "gz", "ax", "ay", "az"];

/// Unit of a column's rate samples, from its name (SI, docs/FORMATS.md).
fn unit_of(column: &str) -> &'static str {
    match column {
        "gx" | "gy" | "gz" | "wx_ref" | "wy_ref" | "wz_ref" => "rad/s",
        "ax" | "ay" | "az" => "m/s^2",
        "mx" | "my" | "mz" => "uT",
        "temp" | "temp_gyro" => "degC",
        _ => "u",
    }
}

/// Samples of the selected columns plus what was learnt about the time axis.
struct Loaded {
    columns: Vec<String>,
    data: Vec<RateCollector>,
    rate_hz: f64,
    rate_source: String,
    first_row: u64,
    rows_total: u64,
    gaps: Vec<String>,
}

fn pick_columns(requested: &Option<Vec<String>>, available: &[String]) -> Result<Vec<String>> {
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

fn positive_rate(v: f64, what: &str) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        bail!("{what}: sample rate {v} Hz must be positive and finite")
    }
}

/// Rows buffered to estimate the rate from the median Δt when it is not given.
const RATE_PROBE_ROWS: usize = 2001;

/// Streams the selected columns of a CSV file.
fn load_csv(path: &Path, a: &Args, quiet: bool) -> Result<Loaded> {
    let opts = ReadOptions::default();
    let probe = CsvStream::open(path, &opts, &[])?;
    let available = probe.file_columns().to_vec();
    let meta_rate = probe.meta("rate_hz").map(str::to_string);
    drop(probe);
    let columns = pick_columns(&a.columns, &available)?;
    let has_t = available.iter().any(|c| c == "t");
    let mut names: Vec<&str> = columns.iter().map(String::as_str).collect();
    if has_t {
        names.push("t");
    }
    let mut stream = CsvStream::open(path, &opts, &names)?;
    let ncol = columns.len();
    let mut row = vec![0.0; names.len()];

    let (mut rate_hz, mut rate_source) = match (a.rate, meta_rate) {
        (Some(r), _) => (Some(positive_rate(r, "--rate")?), "--rate".to_string()),
        (None, Some(m)) => {
            let r: f64 = m.trim().parse().with_context(|| {
                format!("{}: metadata rate_hz={m:?} is not a number", path.display())
            })?;
            (
                Some(positive_rate(r, "metadata rate_hz")?),
                "metadata rate_hz".to_string(),
            )
        }
        (None, None) => (None, String::new()),
    };
    // Without a given rate, buffer the first rows and take the median Δt.
    let mut pending: Vec<Vec<f64>> = Vec::new();
    if rate_hz.is_none() {
        if !has_t {
            bail!(
                "{}: no `t` column and no rate_hz metadata: give --rate",
                path.display()
            );
        }
        while pending.len() < RATE_PROBE_ROWS && stream.next_row(&mut row)? {
            pending.push(row.clone());
        }
        let mut dt: Vec<f64> = pending
            .windows(2)
            .map(|w| w[1][ncol] - w[0][ncol])
            .filter(|d| d.is_finite() && *d > 0.0)
            .collect();
        if dt.is_empty() {
            bail!(
                "{}: cannot infer the sample rate from `t`: give --rate",
                path.display()
            );
        }
        let mid = dt.len() / 2;
        let (_, med, _) = dt.select_nth_unstable_by(mid, f64::total_cmp);
        rate_hz = Some(1.0 / *med);
        rate_source = format!("1/median(dt) of the first {} rows", pending.len());
    }
    let rate_hz = rate_hz.unwrap_or(1.0);
    let dt_nominal = 1.0 / rate_hz;

    let spinner = if quiet {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::new_spinner();
        pb.set_style(
            ProgressStyle::with_template("{spinner} reading {msg} {pos} rows ({per_sec})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        pb.set_message(path.display().to_string());
        pb
    };
    let longest = a.gaps == "longest";
    let mut best: Option<(u64, Vec<RateCollector>)> = None;
    let mut current: Vec<RateCollector> = (0..ncol).map(|_| RateCollector::default()).collect();
    let mut current_start: u64 = 1;
    let mut gaps = Vec::new();
    let mut last_t: Option<f64> = None;
    let mut index: u64 = 0;
    let interpolate = a.gaps == "interpolate";
    let mut last_valid: Vec<Option<f64>> = vec![None; ncol];
    let mut missing: Vec<usize> = vec![0; ncol];
    let mut filled: u64 = 0;
    let mut handle = |r: &[f64]| -> Result<()> {
        index += 1;
        if index.is_multiple_of(65_536) {
            spinner.set_position(index);
        }
        if interpolate {
            if has_t {
                let t = r[ncol];
                if let Some(prev) = last_t
                    && t - prev > 1.5 * dt_nominal
                {
                    let k = ((t - prev) / dt_nominal).round() as usize - 1;
                    missing.iter_mut().for_each(|m| *m += k);
                }
                if t.is_finite() {
                    last_t = Some(t);
                }
            }
            for c in 0..ncol {
                let v = r[c];
                if !v.is_finite() {
                    missing[c] += 1;
                    continue;
                }
                if missing[c] > 0 {
                    if missing[c] > a.max_fill {
                        bail!(
                            "{}: gap of {} samples in column {} before data row {index}, longer \
                             than --max-fill {}; raise it, or use --gaps longest",
                            path.display(),
                            missing[c],
                            columns[c],
                            a.max_fill
                        );
                    }
                    // Leading missing samples have no left neighbour: they are dropped.
                    if let Some(lv) = last_valid[c] {
                        let k = missing[c];
                        for j in 1..=k {
                            current[c].push(lv + (v - lv) * j as f64 / (k + 1) as f64);
                        }
                        filled += k as u64;
                    }
                    missing[c] = 0;
                }
                current[c].push(v);
                last_valid[c] = Some(v);
            }
            return Ok(());
        }
        let mut gap: Option<String> = None;
        if let Some(c) = r[..ncol].iter().position(|v| !v.is_finite()) {
            gap = Some(format!(
                "data row {index}: column {} is empty or not finite",
                columns[c]
            ));
        }
        if has_t {
            let t = r[ncol];
            if let Some(prev) = last_t
                && t - prev > 1.5 * dt_nominal
            {
                gap = Some(format!(
                    "data row {index}: t jumps from {prev} s to {t} s (Δt {:.6} s, nominal {:.6} s)",
                    t - prev,
                    dt_nominal
                ));
            }
            if t.is_finite() {
                last_t = Some(t);
            }
        }
        let Some(g) = gap else {
            for (c, &v) in current.iter_mut().zip(&r[..ncol]) {
                c.push(v);
            }
            return Ok(());
        };
        if !longest {
            bail!(
                "{}: gap in the record at {g}; Allan variance needs evenly spaced samples \
                 (use --gaps longest to analyse the longest gap-free stretch)",
                path.display()
            );
        }
        gaps.push(g);
        let len = current[0].len();
        if best.as_ref().is_none_or(|(_, b)| len > b[0].len()) {
            let fresh = (0..ncol).map(|_| RateCollector::default()).collect();
            best = Some((current_start, std::mem::replace(&mut current, fresh)));
        } else {
            current
                .iter_mut()
                .for_each(|c| *c = RateCollector::default());
        }
        // A row with an empty cell is dropped; a row after a time jump starts the new stretch.
        if r[..ncol].iter().all(|v| v.is_finite()) {
            current_start = index;
            for (c, &v) in current.iter_mut().zip(&r[..ncol]) {
                c.push(v);
            }
        } else {
            current_start = index + 1;
        }
        Ok(())
    };
    for r in &pending {
        handle(r)?;
    }
    drop(pending);
    while stream.next_row(&mut row)? {
        handle(&row)?;
    }
    if filled > 0 {
        gaps.push(format!(
            "{filled} missing samples filled by linear interpolation"
        ));
    }
    spinner.finish_and_clear();
    let (first_row, data) = match best {
        Some((s, b)) if b[0].len() > current[0].len() => (s, b),
        _ => (current_start, current),
    };
    Ok(Loaded {
        columns,
        data,
        rate_hz,
        rate_source,
        first_row,
        rows_total: index,
        gaps,
    })
}

/// Loads a non-CSV input through the common loader (e.g. MCAP).
fn load_other(path: &Path, a: &Args) -> Result<Loaded> {
    let rec = crate::input::load(path)?;
    let columns = pick_columns(&a.columns, rec.names())?;
    let rate_hz = match a.rate {
        Some(r) => positive_rate(r, "--rate")?,
        None => rec.rate_hz().with_context(|| {
            format!(
                "{}: no rate_hz metadata and no `t`: give --rate",
                path.display()
            )
        })?,
    };
    let mut data = Vec::new();
    for c in &columns {
        let v = rec.require(c)?;
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            bail!(
                "{}: column {c} has a gap (empty cell) at data row {}",
                path.display(),
                i + 1
            );
        }
        let mut col = RateCollector::with_capacity(v.len() + 1);
        v.iter().for_each(|&x| col.push(x));
        data.push(col);
    }
    Ok(Loaded {
        columns,
        data,
        rate_hz,
        rate_source: "recording".into(),
        first_row: 1,
        rows_total: rec.len() as u64,
        gaps: Vec::new(),
    })
}

/// Per-column result.
struct ColumnResult {
    name: String,
    table: Curve,
    oadev: Curve,
    params: Option<NoiseParams>,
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
    input: String,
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

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6e}"))
}

/// Runs the analysis.
pub fn run(a: Args) -> Result<ExitCode> {
    let deviation = Deviation::from_name(&a.deviation)
        .with_context(|| format!("unknown deviation {:?}", a.deviation))?;
    let grid = TauGrid::parse(&a.taus)?;
    if !(a.confidence > 0.0 && a.confidence < 1.0) {
        bail!("--confidence {} must be between 0 and 1", a.confidence);
    }
    let is_csv = a
        .input
        .extension()
        .and_then(|e| e.to_str())
        .is_none_or(|e| !e.eq_ignore_ascii_case("mcap"));
    let loaded = if is_csv {
        load_csv(&a.input, &a, a.quiet)?
    } else {
        load_other(&a.input, &a)?
    };
    let samples = loaded.data.first().map_or(0, RateCollector::len);
    if samples < 8 {
        bail!(
            "{}: only {samples} usable samples; need at least 8",
            a.input.display()
        );
    }
    if a.gaps == "interpolate" {
        for g in &loaded.gaps {
            eprintln!("note: {g}");
        }
    } else if !loaded.gaps.is_empty() {
        eprintln!(
            "warning: {} gap(s); analysing the longest gap-free stretch: {samples} samples from data row {} (first gap: {})",
            loaded.gaps.len(),
            loaded.first_row,
            loaded.gaps[0]
        );
    }
    let tau0 = 1.0 / loaded.rate_hz;
    let opts = Options {
        deviation,
        confidence: a.confidence,
        noise: NoiseModel::Identify,
    };
    let oadev_opts = Options {
        deviation: Deviation::Oadev,
        ..opts
    };
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::new(1000);
        pb.set_style(
            ProgressStyle::with_template("{msg:>6} [{bar:40}] {percent:>3}% {elapsed}/{eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb
    };
    let ncol = loaded.columns.len();
    let passes = if deviation == Deviation::Oadev { 1 } else { 2 };
    let mut results = Vec::new();
    for (ci, (name, data)) in loaded.columns.iter().zip(loaded.data).enumerate() {
        bar.set_message(name.clone());
        let phase = data.finish(tau0)?;
        let report = |pass: usize| {
            let bar = &bar;
            move |done: u64, total: u64| {
                let frac = (ci * passes + pass) as f64 + done as f64 / total.max(1) as f64;
                bar.set_position((1000.0 * frac / (ncol * passes) as f64) as u64);
            }
        };
        let table = analyse(&phase, &grid, &opts, &mut report(0));
        let oadev = if deviation == Deviation::Oadev {
            table.clone()
        } else {
            analyse(&phase, &grid, &oadev_opts, &mut report(1))
        };
        let params = params::extract(&oadev);
        results.push(ColumnResult {
            name: name.clone(),
            table,
            oadev,
            params,
        });
        drop(phase);
    }
    bar.finish_and_clear();

    write_table(&a.out, &results)?;
    if let Some(path) = &a.summary {
        let summary = Summary {
            input: a.input.display().to_string(),
            rate_hz: loaded.rate_hz,
            rate_source: &loaded.rate_source,
            samples,
            duration_s: samples as f64 * tau0,
            first_data_row: loaded.first_row,
            rows_in_file: loaded.rows_total,
            gaps_skipped: &loaded.gaps,
            table_deviation: deviation.name(),
            summary_deviation: "oadev",
            confidence: a.confidence,
            columns: results
                .iter()
                .map(|r| ColumnSummary {
                    column: &r.name,
                    unit: unit_of(&r.name),
                    params: r.params.as_ref(),
                })
                .collect(),
        };
        let text = serde_json::to_string_pretty(&summary)?;
        std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &a.plot {
        let fig = AllanFigure {
            title: a.title.clone(),
            results: &results,
        };
        save(&fig, path, (1100, 800))?;
    }
    print_table_iv(&results);
    Ok(ExitCode::SUCCESS)
}

fn write_table(path: &Path, results: &[ColumnResult]) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "column,tau,m,n,deviation,lo,hi")?;
    for r in results {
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
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn print_table_iv(results: &[ColumnResult]) {
    eprintln!(
        "{:<8} {:>13} {:>13} {:>13} {:>9} {:>13} {:>9} {:>13} {:>13}",
        "column",
        "ADEV(1s)",
        "N (-1/2)",
        "floor",
        "tau_floor",
        "min ADEV",
        "tau_min",
        "B=min/0.664",
        "K (+1/2)"
    );
    for r in results {
        let Some(p) = &r.params else { continue };
        eprintln!(
            "{:<8} {:>13} {:>13} {:>13} {:>9} {:>13.4e} {:>9.3} {:>13.4e} {:>13}",
            r.name,
            fmt_opt(p.adev_1s),
            fmt_opt(p.white.map(|l| l.value)),
            fmt_opt(p.floor.map(|l| l.value)),
            p.floor
                .map_or(String::new(), |l| format!("{:.3}", l.tau_point)),
            p.min_dev,
            p.tau_min,
            p.bias_instability,
            fmt_opt(p.random_walk.map(|l| l.value)),
        );
    }
}

/// Figs. 24–27 style: one line per column, log-log, confidence band, slope lines and read-offs.
struct AllanFigure<'a> {
    title: String,
    results: &'a [ColumnResult],
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

impl Figure for AllanFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let pts = self.results.iter().flat_map(|r| r.oadev.points.iter());
        let (mut t0, mut t1, mut d0, mut d1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in pts {
            t0 = t0.min(p.tau);
            t1 = t1.max(p.tau);
            d0 = d0.min(p.lo.unwrap_or(p.dev));
            d1 = d1.max(p.hi.unwrap_or(p.dev));
        }
        if t0 >= t1 || d0 <= 0.0 {
            bail!("nothing to plot");
        }
        let (t0, t1, d0, d1) = (t0 / 1.5, t1 * 1.5, d0 / 2.0, d1 * 2.0);
        let unit = self.results.first().map_or("u", |r| unit_of(&r.name));
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 28))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d((t0..t1).log_scale(), (d0..d1).log_scale())
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("averaging time τ (s)")
            .y_desc(format!("overlapping Allan deviation ({unit})"))
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(de)?;
        for (i, r) in self.results.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            let band: Vec<(f64, f64)> = r
                .oadev
                .points
                .iter()
                .filter_map(|p| p.hi.map(|h| (p.tau, h)))
                .chain(
                    r.oadev
                        .points
                        .iter()
                        .rev()
                        .filter_map(|p| p.lo.map(|l| (p.tau, l))),
                )
                .collect();
            if band.len() > 2 {
                chart
                    .draw_series(std::iter::once(Polygon::new(band, c.mix(0.18))))
                    .map_err(de)?;
            }
            chart
                .draw_series(LineSeries::new(
                    r.oadev.points.iter().map(|p| (p.tau, p.dev)),
                    c.stroke_width(2),
                ))
                .map_err(de)?
                .label(r.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            let Some(p) = &r.params else { continue };
            let dashed = c.mix(0.8).stroke_width(1);
            // −½ line through its touching point, read at τ = 1 s.
            if let Some(w) = p.white {
                let f = |t: f64| w.value / t.sqrt();
                let knee = p.floor.map_or(p.tau_min, |f| f.tau_point.min(p.tau_min));
                let ts = [t0, t1.min(knee * 3.0)];
                chart
                    .draw_series(DashedLineSeries::new(
                        ts.iter().map(|&t| (t, f(t))),
                        6,
                        4,
                        dashed,
                    ))
                    .map_err(de)?;
                chart
                    .draw_series(std::iter::once(Circle::new((1.0, w.value), 5, c.filled())))
                    .map_err(de)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{} N={:.2e}", r.name, w.value),
                        (
                            1.15 * 3f64.powi(i as i32),
                            w.value * 1.15 / 3f64.powi(i as i32).sqrt(),
                        ),
                        ("sans-serif", 14).into_font().color(&c),
                    )))
                    .map_err(de)?;
            }
            // +½ line read at τ = 3 s.
            if let Some(k) = p.random_walk {
                let f = |t: f64| k.value * (t / 3.0).sqrt();
                let ts = [(p.tau_min / 10.0).max(t0), t1];
                chart
                    .draw_series(DashedLineSeries::new(
                        ts.iter().map(|&t| (t, f(t))),
                        6,
                        4,
                        dashed,
                    ))
                    .map_err(de)?;
                if (t0..t1).contains(&3.0) && (d0..d1).contains(&k.value) {
                    chart
                        .draw_series(std::iter::once(Circle::new((3.0, k.value), 5, c.filled())))
                        .map_err(de)?;
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!("{} K={:.2e}", r.name, k.value),
                            (3.3, k.value / 1.3f64.powi(i as i32 + 1)),
                            ("sans-serif", 14).into_font().color(&c),
                        )))
                        .map_err(de)?;
                }
            }
            // The flat region (first local minimum), when it is not the global minimum.
            if let Some(f) = p.floor
                && (f.tau_point - p.tau_min).abs() > 1e-9
            {
                chart
                    .draw_series(std::iter::once(Cross::new(
                        (f.tau_point, f.value),
                        7,
                        c.stroke_width(2),
                    )))
                    .map_err(de)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{} floor={:.2e} @ {:.0} s", r.name, f.value, f.tau_point),
                        (f.tau_point / 12.0, f.value * 1.3f64.powi(i as i32 + 1)),
                        ("sans-serif", 14).into_font().color(&c),
                    )))
                    .map_err(de)?;
            }
            // The minimum (drift) and B = min/0.664.
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    (p.tau_min, p.min_dev),
                    7,
                    c.filled(),
                )))
                .map_err(de)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{} min={:.2e} @ {:.0} s", r.name, p.min_dev, p.tau_min),
                    (p.tau_min / 12.0, p.min_dev / 1.3f64.powi(i as i32 + 1)),
                    ("sans-serif", 14).into_font().color(&c),
                )))
                .map_err(de)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(de)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn args(extra: &[&str]) -> Args {
        let mut v = vec!["allan"];
        v.extend_from_slice(extra);
        Cli::try_parse_from(v).unwrap().args
    }

    /// White rate noise from a small LCG, written as a CSV with optional missing rows.
    fn write_csv(dir: &Path, name: &str, n: usize, skip: &[usize], meta: bool) -> PathBuf {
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

    #[test]
    fn writes_table_summary_and_plot() {
        let dir = tempfile::tempdir().unwrap();
        let input = write_csv(dir.path(), "a.csv", 5000, &[], false);
        let out = dir.path().join("t.csv");
        let summary = dir.path().join("s.json");
        let plot = dir.path().join("p.svg");
        let a = args(&[
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
            "--taus",
            "octave",
            "--quiet",
        ]);
        run(a).unwrap();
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
        assert!(std::fs::metadata(&plot).unwrap().len() > 1000);
    }

    #[test]
    fn gaps_are_refused_with_the_row_or_filled() {
        let dir = tempfile::tempdir().unwrap();
        let input = write_csv(dir.path(), "g.csv", 3000, &[1000, 1001], true);
        let out = dir.path().join("t.csv");
        let a = args(&[
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let e = format!("{:#}", run(a).unwrap_err());
        assert!(e.contains("gap") && e.contains("data row 1001"), "{e}");
        let a = args(&[
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--gaps",
            "interpolate",
        ]);
        run(a).unwrap();
        let table = std::fs::read_to_string(&out).unwrap();
        // 2998 rows + 2 filled samples = 3000 samples → 2999 terms at m = 1.
        assert!(
            table.lines().nth(1).unwrap().contains(",1,2999,"),
            "{table}"
        );
        let a = args(&[
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--gaps",
            "interpolate",
            "--max-fill",
            "1",
        ]);
        assert!(format!("{:#}", run(a).unwrap_err()).contains("--max-fill"));
        let a = args(&[
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--gaps",
            "longest",
        ]);
        run(a).unwrap();
        let table = std::fs::read_to_string(&out).unwrap();
        assert!(
            table.lines().nth(1).unwrap().contains(",1,1997,"),
            "{table}"
        );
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
        let out = dir.path().join("t.csv");
        let a = args(&[
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(format!("{:#}", run(a).unwrap_err()).contains("--rate"));
        let a = args(&[
            path.to_str().unwrap(),
            "--rate",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        run(a).unwrap();
        assert!(
            std::fs::read_to_string(&out)
                .unwrap()
                .lines()
                .nth(1)
                .unwrap()
                .starts_with("y,1.0")
        );
        let a = args(&[
            path.to_str().unwrap(),
            "--rate=-1",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(run(a).is_err());
        let a = args(&[
            path.to_str().unwrap(),
            "--rate",
            "1",
            "--taus",
            "1,zz",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(format!("{:#}", run(a).unwrap_err()).contains("zz"));
        let a = args(&[
            path.to_str().unwrap(),
            "--columns",
            "gx",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(format!("{:#}", run(a).unwrap_err()).contains("not in the file"));
    }
}
