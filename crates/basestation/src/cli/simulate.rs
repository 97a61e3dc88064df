//! `basestation simulate`: run a scenario through the device model (sensors, firmware, radio
//! channel, receiver) and write the decoded samples in SI units plus the ground truth.
//!
//! Outputs for `--out FILE.csv`: `FILE.csv` (decoded by the same pipeline as live data; time
//! reconstructed from the sample counters), `FILE.truth.csv` (true state at every sample
//! instant, true time), `FILE.params.toml` (the unit's true error parameters) and
//! `FILE.scenario.toml` (the resolved scenario, to reproduce the run); `--raw FILE.bin` adds the
//! receiver's USB byte stream for replay.

use std::cell::Cell;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::rc::Rc;

use anyhow::{Context, Result, bail};
use motion::TruthSample;
use pipeline::{Pipeline, PipelineConfig, RecordingBuilder};
use recording::Recording;
use sim::scenario::{BUILTIN, Experiment, ScenarioFile, builtin};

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

fn load(scenario: &str) -> Result<(String, String)> {
    if let Some(text) = builtin(scenario) {
        return Ok((text.to_owned(), scenario.to_owned()));
    }
    let p = Path::new(scenario);
    if p.extension().is_some_and(|e| e == "toml") || p.exists() {
        let text = std::fs::read_to_string(p)
            .with_context(|| format!("reading scenario file {}", p.display()))?;
        return Ok((text, p.display().to_string()));
    }
    let known: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
    bail!("unknown scenario `{scenario}`: not a file and not one of {known:?}")
}

fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}{suffix}"))
}

/// The USB stream as it leaves the receiver: into the decoding pipeline, and optionally to a file.
struct UsbSink {
    pipeline: Pipeline,
    builder: RecordingBuilder,
    raw: Option<BufWriter<File>>,
    time: Rc<Cell<f64>>,
}

impl Write for UsbSink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let b = &mut self.builder;
        self.pipeline
            .push(buf, self.time.get(), &mut |ev| b.push(&ev));
        if let Some(r) = &mut self.raw {
            r.write_all(buf)?;
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.raw {
            Some(r) => r.flush(),
            None => Ok(()),
        }
    }
}

/// Adds `wx_ref wy_ref wz_ref pose` to the decoded rows from the truth labels of their sample
/// index (empty where the truth has no label, e.g. during handling motion or rate ramps).
fn add_labels(
    rec: &mut Recording,
    labels: &[[f64; 4]],
    first_index: u64,
    period: f64,
) -> Result<()> {
    let t = rec.require("t")?.to_vec();
    let mut cols: [Vec<f64>; 4] = Default::default();
    for ti in t {
        let k = (ti / period).round() as u64 + first_index;
        let l = usize::try_from(k)
            .ok()
            .and_then(|k| labels.get(k))
            .copied()
            .unwrap_or([f64::NAN; 4]);
        for (c, v) in cols.iter_mut().zip(l) {
            c.push(v);
        }
    }
    for (name, c) in ["wx_ref", "wy_ref", "wz_ref", "pose"].into_iter().zip(cols) {
        rec.push_column(name, c)?;
    }
    Ok(())
}

const TRUTH_HEADER: &str = "sample,t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,fx,fy,fz,temp,wx_ref,wy_ref,wz_ref,pose,stationary";

fn write_truth_row(w: &mut impl Write, k: u64, s: &TruthSample) -> std::io::Result<()> {
    let q = s.q_nb.quaternion();
    write!(
        w,
        "{k},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},",
        s.t,
        s.pos.x,
        s.pos.y,
        s.pos.z,
        q.w,
        q.i,
        q.j,
        q.k,
        s.vel.x,
        s.vel.y,
        s.vel.z,
        s.omega_b.x,
        s.omega_b.y,
        s.omega_b.z,
        s.f_b.x,
        s.f_b.y,
        s.f_b.z,
        s.temp_c
    )?;
    match s.label.w_ref {
        Some(r) => write!(w, "{},{},{},", r.x, r.y, r.z)?,
        None => w.write_all(b",,,")?,
    }
    match s.label.pose {
        Some(p) => write!(w, "{p},")?,
        None => w.write_all(b",")?,
    }
    writeln!(w, "{}", u8::from(s.label.stationary))
}

fn list(only: Option<&str>) -> Result<()> {
    let names: Vec<String> = match only {
        Some(s) => vec![s.to_owned()],
        None => BUILTIN.iter().map(|(n, _)| (*n).to_owned()).collect(),
    };
    for name in names {
        let (text, label) = load(&name)?;
        let file = ScenarioFile::resolve(&text, &label, &[])?;
        let exp = Experiment::new(file.clone(), &label)?;
        println!("{label}: {}", file.description);
        println!(
            "  (duration_s = 0 means the whole motion: {:.1} s here; rate_hz = device.rate_hz)",
            exp.duration_s
        );
        for (k, v) in file.keys() {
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
    let (text, label) = load(scenario)?;
    let mut sets = a.sets.clone();
    if let Some(seed) = a.seed {
        sets.push(format!("seed={seed}"));
    }
    let file = ScenarioFile::resolve(&text, &label, &sets)?;
    let exp = Experiment::new(file, &label)?;

    let create = |p: &Path| File::create(p).with_context(|| format!("creating {}", p.display()));
    let truth_path = sibling(out, ".truth.csv");
    let mut truth = BufWriter::with_capacity(1 << 16, create(&truth_path)?);
    writeln!(truth, "# scenario={}", exp.file.motion.name())?;
    writeln!(truth, "# seed={}", exp.file.seed)?;
    writeln!(truth, "# rate_hz={}", exp.file.device.rate_hz)?;
    writeln!(
        truth,
        "# time=true time, s; frames: nav x east, y north, z up; q_nb body->nav; w, f body frame"
    )?;
    writeln!(truth, "{TRUTH_HEADER}")?;

    let time = Rc::new(Cell::new(0.0));
    let sink = UsbSink {
        pipeline: Pipeline::new(PipelineConfig::default()),
        builder: RecordingBuilder::new(Some(exp.file.device.address)),
        raw: a
            .raw
            .as_deref()
            .map(create)
            .transpose()?
            .map(|f| BufWriter::with_capacity(1 << 16, f)),
        time: time.clone(),
    };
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
    // Calibration scenarios carry their labels (commanded rate, pose) into the decoded CSV, so
    // `basestation calibrate` can use it directly; they are short, so keeping them is cheap.
    let labelled = matches!(exp.file.motion.name(), "turntable" | "cube");
    let mut labels: Vec<[f64; 4]> = Vec::new();
    let run = exp.run(sink, |k, s| {
        time.set(s.t);
        if labelled {
            let w = s.label.w_ref.map_or([f64::NAN; 3], |w| [w.x, w.y, w.z]);
            let pose = s.label.pose.map_or(f64::NAN, f64::from);
            labels.push([w[0], w[1], w[2], pose]);
        }
        if k % every == 0
            && truth_err.is_none()
            && let Err(e) = write_truth_row(&mut truth, k, s)
        {
            truth_err = Some(e);
        }
        if k % 640 == 0
            && let Some(b) = &bar
        {
            b.set_position(s.t as u64);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let (stats, mut sink) = run.with_context(|| format!("simulating {label}"))?;
    if let Some(e) = truth_err {
        return Err(e).with_context(|| format!("writing {}", truth_path.display()));
    }
    truth
        .flush()
        .with_context(|| format!("writing {}", truth_path.display()))?;
    sink.flush().context("writing the raw USB stream")?;

    let UsbSink {
        pipeline, builder, ..
    } = sink;
    let first_index = pipeline
        .device(exp.file.device.address)
        .and_then(|d| d.first_index)
        .unwrap_or(0);
    let period = 1.0 / f64::from(exp.file.device.rate_hz);
    let mut rec = builder.finish(&pipeline);
    if labelled {
        add_labels(&mut rec, &labels, first_index, period)?;
    }
    rec.set_meta("scenario", exp.file.motion.name());
    rec.set_meta("seed", exp.file.seed.to_string());
    rec.set_meta(
        "sim_packets_lost_by_channel",
        stats.channel.lost.to_string(),
    );
    rec.set_meta(
        "sim_packets_corrupted_by_channel",
        stats.channel.corrupted.to_string(),
    );
    rec.write_csv(out)
        .with_context(|| format!("writing {}", out.display()))?;

    let params_path = sibling(out, ".params.toml");
    let params = toml::to_string(&exp.params).context("serialising the unit parameters")?;
    std::fs::write(&params_path, format!("# true error parameters of the simulated unit (SI units; see crates/sim/README.md)\n{params}"))
        .with_context(|| format!("writing {}", params_path.display()))?;
    let scen_path = sibling(out, ".scenario.toml");
    let scen = toml::to_string(&exp.file).context("serialising the scenario")?;
    std::fs::write(&scen_path, scen).with_context(|| format!("writing {}", scen_path.display()))?;

    eprintln!(
        "{}: {} samples, {} packets ({} lost, {} corrupted by the channel; receiver rejected {} CRC, {} format), {} rows decoded",
        label,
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
