//! A scenario run through the device model (sensors, firmware, radio channel, receiver) and
//! decoded by the same pipeline as live data: decoded samples in SI units (time reconstructed
//! from the sample counters), the ground truth at every sample instant (true time), the unit's
//! true error parameters and the receiver's USB byte stream.

use std::cell::Cell;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use anyhow::{Context, Result, bail};
use motion::TruthSample;
use pipeline::{Pipeline, PipelineConfig, RecordingBuilder};
use recording::Recording;
use sim::run::RunStats;
use sim::scenario::{BUILTIN, Experiment, ScenarioFile, builtin};

/// Names of the built-in scenarios.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// The text of scenario `scenario` (a built-in name or a TOML file path) and its label.
pub fn scenario_text(scenario: &str) -> Result<(String, String)> {
    if let Some(text) = builtin(scenario) {
        return Ok((text.to_owned(), scenario.to_owned()));
    }
    let p = Path::new(scenario);
    if p.extension().is_some_and(|e| e == "toml") || p.exists() {
        let text = std::fs::read_to_string(p)
            .with_context(|| format!("reading scenario file {}", p.display()))?;
        return Ok((text, p.display().to_string()));
    }
    let known = builtin_names();
    bail!("unknown scenario `{scenario}`: not a file and not one of {known:?}")
}

/// A resolved scenario, ready to run.
pub struct Scenario {
    /// The built-in name or the file path.
    pub label: String,
    /// The experiment (resolved file, motion, the unit's true parameters, duration).
    pub experiment: Experiment,
}

/// Resolves `scenario` (a built-in name or a TOML file) with `key=value` overrides (dotted
/// keys, e.g. `channel.loss=0.01`) and `seed` (which overrides the file's).
pub fn scenario(scenario: &str, seed: Option<u64>, sets: &[String]) -> Result<Scenario> {
    let (text, label) = scenario_text(scenario)?;
    let mut sets = sets.to_vec();
    if let Some(seed) = seed {
        sets.push(format!("seed={seed}"));
    }
    let file = ScenarioFile::resolve(&text, &label, &sets)?;
    let experiment = Experiment::new(file, &label)?;
    Ok(Scenario { label, experiment })
}

/// A scenario's description and settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioInfo {
    /// The built-in name or the file path.
    pub label: String,
    /// What it models.
    pub description: String,
    /// Length of its whole motion, s (what `duration_s = 0` means).
    pub duration_s: f64,
    /// Every settable key with its default, as `key = value` text.
    pub keys: Vec<(String, String)>,
}

/// The settings of every built-in scenario, or only of `only`.
pub fn list(only: Option<&str>) -> Result<Vec<ScenarioInfo>> {
    let names: Vec<String> = match only {
        Some(s) => vec![s.to_owned()],
        None => builtin_names().into_iter().map(str::to_owned).collect(),
    };
    let mut out = Vec::new();
    for name in names {
        let (text, label) = scenario_text(&name)?;
        let file = ScenarioFile::resolve(&text, &label, &[])?;
        let exp = Experiment::new(file.clone(), &label)?;
        out.push(ScenarioInfo {
            label,
            description: file.description.clone(),
            duration_s: exp.duration_s,
            keys: file.keys(),
        });
    }
    Ok(out)
}

/// The USB stream as it leaves the receiver: into the decoding pipeline, and optionally out.
struct UsbSink<'a> {
    pipeline: Pipeline,
    builder: RecordingBuilder,
    raw: Option<&'a mut dyn Write>,
    time: Rc<Cell<f64>>,
}

impl Write for UsbSink<'_> {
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

/// A finished run.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The decoded samples of the device, with metadata `scenario`, `seed` and the channel's
    /// losses; calibration scenarios (`turntable`, `cube`) also carry `wx_ref wy_ref wz_ref pose`
    /// from the truth labels.
    pub recording: Recording,
    /// What the device sent and the channel and receiver did.
    pub stats: RunStats,
    /// Sample index of the first decoded row: the row at time `t` is sample
    /// `round(t × rate_hz) + first_index` of the truth.
    pub first_index: u64,
    /// The device's nominal sample rate, Hz.
    pub rate_hz: f64,
}

impl Simulated {
    /// Truth sample index of each decoded row.
    pub fn sample_indices(&self) -> Vec<u64> {
        let period = 1.0 / self.rate_hz;
        self.recording
            .column(recording::columns::T)
            .unwrap_or_default()
            .iter()
            .map(|t| (t / period).round() as u64 + self.first_index)
            .collect()
    }
}

/// Runs `sc`, writing the receiver's USB bytes to `raw` when given (not flushed: that is the
/// caller's) and handing the truth at every sample instant, in order, to `on_truth(k, truth)`.
pub fn run(
    sc: &Scenario,
    raw: Option<&mut dyn Write>,
    on_truth: &mut dyn FnMut(u64, &TruthSample),
) -> Result<Simulated> {
    let exp = &sc.experiment;
    let time = Rc::new(Cell::new(0.0));
    let sink = UsbSink {
        pipeline: Pipeline::new(PipelineConfig::default()),
        builder: RecordingBuilder::new(Some(exp.file.device.address)),
        raw,
        time: time.clone(),
    };
    // Calibration scenarios carry their labels (commanded rate, pose) into the decoded CSV, so
    // they can be calibrated directly; they are short, so keeping them is cheap.
    let labelled = matches!(exp.file.motion.name(), "turntable" | "cube");
    let mut labels: Vec<[f64; 4]> = Vec::new();
    let (stats, sink) = exp
        .run(sink, |k, s| {
            time.set(s.t);
            if labelled {
                let w = s.label.w_ref.map_or([f64::NAN; 3], |w| [w.x, w.y, w.z]);
                let pose = s.label.pose.map_or(f64::NAN, f64::from);
                labels.push([w[0], w[1], w[2], pose]);
            }
            on_truth(k, s);
        })
        .with_context(|| format!("simulating {}", sc.label))?;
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
    Ok(Simulated {
        recording: rec,
        stats,
        first_index,
        rate_hz: f64::from(exp.file.device.rate_hz),
    })
}

/// Everything a run gives, in memory.
#[derive(Debug, Clone)]
pub struct SimulatedAll {
    /// Decoded samples and statistics.
    pub simulated: Simulated,
    /// The truth at every sample instant (true time).
    pub truth: Vec<TruthSample>,
    /// The receiver's USB byte stream.
    pub raw: Vec<u8>,
}

impl SimulatedAll {
    /// The true position (m, navigation frame) at each decoded row's sample instant.
    pub fn truth_positions(&self) -> Vec<[f64; 3]> {
        self.simulated
            .sample_indices()
            .iter()
            .map(|&k| {
                usize::try_from(k)
                    .ok()
                    .and_then(|k| self.truth.get(k))
                    .map_or([f64::NAN; 3], |s| s.pos.into())
            })
            .collect()
    }
}

/// [`run`] keeping the truth and the raw stream in memory (short scenarios).
pub fn simulate(sc: &Scenario) -> Result<SimulatedAll> {
    let mut raw = Vec::new();
    let mut truth = Vec::new();
    let simulated = run(sc, Some(&mut raw), &mut |_, s| truth.push(*s))?;
    Ok(SimulatedAll {
        simulated,
        truth,
        raw,
    })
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

/// The truth CSV's header row.
pub const TRUTH_HEADER: &str = "sample,t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz,fx,fy,fz,temp,wx_ref,wy_ref,wz_ref,pose,stationary";

/// Writes the truth CSV's metadata lines and header for `exp`.
pub fn write_truth_header(w: &mut impl Write, exp: &Experiment) -> std::io::Result<()> {
    writeln!(w, "# scenario={}", exp.file.motion.name())?;
    writeln!(w, "# seed={}", exp.file.seed)?;
    writeln!(w, "# rate_hz={}", exp.file.device.rate_hz)?;
    writeln!(
        w,
        "# time=true time, s; frames: nav x east, y north, z up; q_nb body->nav; w, f body frame"
    )?;
    writeln!(w, "{TRUTH_HEADER}")
}

/// Writes one truth CSV row: sample `k` with truth `s`.
pub fn write_truth_row(w: &mut impl Write, k: u64, s: &TruthSample) -> std::io::Result<()> {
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

/// The unit's true error parameters as TOML text, with a comment line saying what they are.
pub fn params_toml(exp: &Experiment) -> Result<String> {
    let params = toml::to_string(&exp.params).context("serialising the unit parameters")?;
    Ok(format!(
        "# true error parameters of the simulated unit (SI units; see crates/sim/README.md)\n{params}"
    ))
}

/// The resolved scenario as TOML text (reproduces the run).
pub fn scenario_toml(exp: &Experiment) -> Result<String> {
    toml::to_string(&exp.file).context("serialising the scenario")
}

/// `out` with its extension replaced by `suffix` (`walk.csv` → `walk.truth.csv`).
pub fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}{suffix}"))
}
