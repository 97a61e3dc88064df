//! `basestation allan INPUT --out TABLE.csv [--summary S.json] [--plot P.png|svg]`: Allan
//! deviation of static recordings and the paper's Table IV noise figures (docs/allan.md). The
//! analysis is `offline::allan`, the figure `plots::allan`; here only the console.

use std::path::PathBuf;
use std::process::ExitCode;

use allan::{Deviation, TauGrid, edf};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use offline::allan::{AllanOptions, AllanResult, Progress};
use offline::series::{GapOptions, GapPolicy};

/// Allan deviation and IEEE 952 noise parameters (N, B, K) of a static recording.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Recording (CSV; MCAP through the common loader). Any single numeric column works too.
    input: PathBuf,
    /// Foreign units of a CSV input, converted to SI on import: e.g. `g,deg/s,mG,ms` or
    /// `accel=g,gyro=deg/s,mag=gauss,t=ms` (docs/FORMATS.md).
    #[arg(long)]
    units: Option<String>,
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

/// Progress on the terminal: a spinner while reading, a bar while analysing.
struct Bars {
    quiet: bool,
    spinner: Option<ProgressBar>,
    bar: Option<ProgressBar>,
}

impl Bars {
    fn new(quiet: bool, input: &str) -> Self {
        let spinner = (!quiet).then(|| {
            let pb = ProgressBar::new_spinner();
            pb.set_style(
                ProgressStyle::with_template("{spinner} reading {msg} {pos} rows ({per_sec})")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            pb.set_message(input.to_string());
            pb
        });
        Self {
            quiet,
            spinner,
            bar: None,
        }
    }

    fn bar(&mut self) -> Option<&ProgressBar> {
        if self.bar.is_none() && !self.quiet {
            let pb = ProgressBar::new(1000);
            pb.set_style(
                ProgressStyle::with_template("{msg:>6} [{bar:40}] {percent:>3}% {elapsed}/{eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            self.bar = Some(pb);
        }
        self.bar.as_ref()
    }
}

impl Progress for Bars {
    fn rows_read(&mut self, rows: u64) {
        if let Some(s) = &self.spinner {
            s.set_position(rows);
        }
    }

    fn read_done(&mut self) {
        if let Some(s) = self.spinner.take() {
            s.finish_and_clear();
        }
    }

    fn column(&mut self, column: &str) {
        if let Some(b) = self.bar() {
            b.set_message(column.to_string());
        }
    }

    fn analysed(&mut self, fraction: f64) {
        if let Some(b) = self.bar() {
            b.set_position((1000.0 * fraction) as u64);
        }
    }

    fn analysis_done(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

/// Runs the analysis.
pub fn run(a: Args) -> Result<ExitCode> {
    let deviation = Deviation::from_name(&a.deviation)
        .with_context(|| format!("unknown deviation {:?}", a.deviation))?;
    let taus = TauGrid::parse(&a.taus)?;
    let policy: GapPolicy = a.gaps.parse()?;
    let opts = AllanOptions {
        columns: a.columns.clone(),
        rate_hz: a.rate,
        taus,
        deviation,
        confidence: a.confidence,
        gaps: GapOptions {
            policy,
            max_fill: a.max_fill,
        },
        input: offline::input::InputOptions {
            units: a.units.clone(),
            ..Default::default()
        },
    };
    let outputs: Vec<&std::path::Path> = [Some(&a.out), a.summary.as_ref(), a.plot.as_ref()]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    recording::output::check_outputs(&[&a.input], &outputs)?;
    let mut bars = Bars::new(a.quiet, &a.input.display().to_string());
    let series = offline::allan::load(&a.input, &opts, &mut bars, &mut |n| eprintln!("{n}"))?;
    bars.read_done();
    let samples = series.samples();
    if policy == GapPolicy::Interpolate {
        for g in &series.gaps {
            eprintln!("note: {g}");
        }
    } else if !series.gaps.is_empty() {
        eprintln!(
            "warning: {} gap(s); analysing the longest gap-free stretch: {samples} samples from data row {} (first gap: {})",
            series.gaps.len(),
            series.first_row,
            series.gaps[0]
        );
    }
    let result = offline::allan::analyse(series, &opts, &mut bars)?;
    offline::allan::write_table(&a.out, &result)?;
    if let Some(path) = &a.summary {
        offline::allan::write_summary(path, &result)?;
    }
    if let Some(path) = &a.plot {
        plots::save_allan(path, &a.title, &result)?;
    }
    print_table_iv(&result);
    Ok(ExitCode::SUCCESS)
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6e}"))
}

fn print_table_iv(result: &AllanResult) {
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
    for r in &result.columns {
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
