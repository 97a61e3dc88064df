//! `basestation simulate`: run a scenario through the device model (sensors, firmware, radio
//! channel, receiver) and write the decoded samples in SI units plus the ground truth
//! (`offline::simulate`).
//!
//! Outputs for `--out FILE.csv`: `FILE.csv` (decoded by the same pipeline as live data; time
//! reconstructed from the sample counters), `FILE.truth.csv` (true state at every sample
//! instant, true time), `FILE.params.toml` (the unit's true error parameters) and
//! `FILE.scenario.toml` (the resolved scenario, to reproduce the run); `--raw FILE.bin` adds the
//! receiver's USB byte stream for replay.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use offline::simulate::{self as lib, sibling};

/// Arguments of `basestation simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario: a built-in name (static, cube, turntable, mag-rotation, climate-chamber, walk)
    /// or a path to a scenario TOML file.
    #[arg(required_unless_present = "list")]
    pub scenario: Option<String>,
    /// Seed of every random draw (overrides the file's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override a setting, `key=value` with dotted keys (repeatable), e.g. `--set duration_s=60`,
    /// `--set rate_hz=340`, `--set channel.loss=0.01`, `--set device.gyro.noise.0.white_density=2e-4`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Decoded samples (CSV recording format); truth, params and scenario files go beside it.
    #[arg(long, required_unless_present = "list")]
    pub out: Option<PathBuf>,
    /// Also write the receiver's USB byte stream.
    #[arg(long)]
    pub raw: Option<PathBuf>,
    /// Write every N-th truth row only (1 = every sample).
    #[arg(long, default_value_t = 1)]
    pub truth_every: u64,
    /// List each scenario's keys and defaults (or only SCENARIO's) and exit.
    #[arg(long)]
    pub list: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn list(only: Option<&str>) -> Result<()> {
    for s in lib::list(only)? {
        println!("{}: {}", s.label, s.description);
        println!(
            "  (duration_s = 0 means the whole motion: {:.1} s here; rate_hz = device.rate_hz)",
            s.duration_s
        );
        for (k, v) in &s.keys {
            println!("  {k} = {v}");
        }
        println!();
    }
    Ok(())
}

/// Run `basestation simulate`.
pub fn run(a: Args) -> Result<ExitCode> {
    if a.list {
        list(a.scenario.as_deref())?;
        return Ok(ExitCode::SUCCESS);
    }
    let (Some(scenario), Some(out)) = (a.scenario.as_deref(), a.out.as_deref()) else {
        bail!("SCENARIO and --out are required (or use --list)");
    };
    if a.truth_every == 0 {
        bail!("--truth-every must be at least 1");
    }
    let sc = lib::scenario(scenario, a.seed, &a.sets)?;
    let exp = &sc.experiment;

    let truth_path = sibling(out, ".truth.csv");
    let params_path = sibling(out, ".params.toml");
    let scen_path = sibling(out, ".scenario.toml");
    let scenario_file = Path::new(scenario);
    let inputs: Vec<&Path> = scenario_file
        .is_file()
        .then_some(scenario_file)
        .into_iter()
        .collect();
    let mut outputs = vec![
        out,
        truth_path.as_path(),
        params_path.as_path(),
        scen_path.as_path(),
    ];
    outputs.extend(a.raw.as_deref());
    recording::output::check_outputs(&inputs, &outputs)?;
    let create = |p: &Path| File::create(p).with_context(|| format!("creating {}", p.display()));
    let mut truth = BufWriter::with_capacity(1 << 16, create(&truth_path)?);
    lib::write_truth_header(&mut truth, exp)?;
    let mut raw = a
        .raw
        .as_deref()
        .map(create)
        .transpose()?
        .map(|f| BufWriter::with_capacity(1 << 16, f));
    let bar = (!a.quiet).then(|| {
        let b = indicatif::ProgressBar::new(exp.duration_s.ceil() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} s ({elapsed}, eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_prefix(format!("simulate {}", exp.file.motion.name()));
        b
    });
    let mut truth_err: Option<std::io::Error> = None;
    let every = a.truth_every;
    let run = lib::run(
        &sc,
        raw.as_mut().map(|w| w as &mut dyn Write),
        &mut |k, s| {
            if k % every == 0
                && truth_err.is_none()
                && let Err(e) = lib::write_truth_row(&mut truth, k, s)
            {
                truth_err = Some(e);
            }
            if k % 640 == 0
                && let Some(b) = &bar
            {
                b.set_position(s.t as u64);
            }
        },
    );
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let sim = run?;
    if let Some(e) = truth_err {
        return Err(e).with_context(|| format!("writing {}", truth_path.display()));
    }
    truth
        .flush()
        .with_context(|| format!("writing {}", truth_path.display()))?;
    if let Some(r) = &mut raw {
        r.flush().context("writing the raw USB stream")?;
    }
    let rec = &sim.recording;
    rec.write_csv(out)
        .with_context(|| format!("writing {}", out.display()))?;

    recording::output::write_bytes(&params_path, lib::params_toml(exp)?.as_bytes())?;
    recording::output::write_bytes(&scen_path, lib::scenario_toml(exp)?.as_bytes())?;

    let stats = sim.stats;
    eprintln!(
        "{}: {} samples, {} packets ({} lost, {} corrupted by the channel; receiver rejected {} CRC, {} format), {} rows decoded",
        sc.label,
        stats.samples,
        stats.packets,
        stats.channel.lost,
        stats.channel.corrupted,
        stats.receiver.crc_failures,
        stats.receiver.format_failures,
        rec.len()
    );
    eprintln!(
        "wrote {}, {}, {}, {}",
        out.display(),
        truth_path.display(),
        params_path.display(),
        scen_path.display()
    );
    Ok(ExitCode::SUCCESS)
}
