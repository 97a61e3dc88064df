//! `sim:SCENARIO`: the firmware model, its radio channel and receiver, as a byte source.

use std::io::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result, anyhow};
use nalgebra::Vector3;
use sim::run::RunStats;
use sim::scenario::{Experiment, ScenarioFile};

use super::config::{SimProgress, SimProgressFn};
use super::feed::{Feed, StreamId};

/// Bytes handed over per chunk (about 60 USB frames, ~0.4 s of data at 640 Hz).
const CHUNK: usize = 4096;

/// One ground-truth sample kept for the summary's error figures.
#[derive(Debug, Clone, Copy)]
pub struct TruthPoint {
    /// Device sample index k.
    pub k: u64,
    /// True position, m, navigation frame.
    pub pos: Vector3<f64>,
}

/// What a finished simulated source reports.
#[derive(Debug, Clone, Default)]
pub struct SimResult {
    /// What the device sent and the channel and receiver did (injected losses, corruptions).
    pub stats: Option<RunStats>,
    /// Ground truth at every sample (up to [`MAX_TRUTH`]).
    pub truth: Vec<TruthPoint>,
    /// Error, if the model failed.
    pub error: Option<String>,
}

/// Most truth points kept (an hour and a half at 640 Hz).
pub const MAX_TRUTH: usize = 3_500_000;

/// A running simulated source.
pub struct SimHandle {
    /// Its reader thread.
    pub thread: std::thread::JoinHandle<()>,
    /// Filled in when the thread ends.
    pub result: Arc<Mutex<SimResult>>,
}

/// Resolves a scenario name (built-in) or a TOML file path, with `key=value` overrides.
pub fn experiment(scenario: &str, sets: &[String]) -> Result<Experiment> {
    let (text, name) = match sim::scenario::builtin(scenario) {
        Some(t) => (t.to_string(), scenario.to_string()),
        None if scenario.ends_with(".toml") => (
            std::fs::read_to_string(scenario)
                .with_context(|| format!("reading scenario {scenario}"))?,
            scenario.to_string(),
        ),
        None => {
            let known: Vec<&str> = sim::scenario::BUILTIN.iter().map(|(n, _)| *n).collect();
            return Err(anyhow!(
                "unknown scenario {scenario:?}; built-in: {} (or a .toml file)",
                known.join(", ")
            ));
        }
    };
    let file = ScenarioFile::resolve(&text, &name, sets)?;
    Ok(Experiment::new(file, &name)?)
}

/// Hands the receiver's USB bytes to the feed, paced to real time when asked.
struct FeedWriter {
    feed: Feed,
    stream: StreamId,
    sim_time: Arc<AtomicU64>,
    buf: Vec<u8>,
    realtime: Option<Instant>,
}

impl FeedWriter {
    fn send(&mut self) -> std::io::Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        let t = f64::from_bits(self.sim_time.load(Ordering::Relaxed));
        if let Some(start) = self.realtime {
            let ahead = t - start.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(std::time::Duration::from_secs_f64(ahead));
            }
        }
        let data = std::mem::replace(&mut self.buf, Vec::with_capacity(CHUNK + 128));
        if self.feed.stopping() || !self.feed.replay(self.stream, t, data) {
            // Not `Interrupted`: `write_all` retries on that kind, and the simulation would
            // never see the stop.
            return Err(std::io::Error::other("daemon stopping"));
        }
        Ok(())
    }
}

impl Write for FeedWriter {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(data);
        if self.buf.len() >= CHUNK {
            self.send()?;
        }
        Ok(data.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.send()
    }
}

/// Options of a simulated source.
#[derive(Clone, Default)]
pub struct SimOptions {
    /// Pace the stream to real time.
    pub realtime: bool,
    /// Keep the ground truth for error figures.
    pub keep_truth: bool,
    /// Told of the simulated time reached once per simulated second.
    pub progress: Option<SimProgressFn>,
}

/// Starts `scenario` as a byte source.
pub fn spawn_with(
    feed: Feed,
    scenario: &str,
    sets: &[String],
    opts: SimOptions,
) -> Result<SimHandle> {
    spawn_experiment(feed, experiment(scenario, sets)?, scenario, sets, opts)
}

/// Starts `exp` (the experiment of `scenario` with `sets`) as a byte source.
pub fn spawn_experiment(
    feed: Feed,
    exp: Experiment,
    scenario: &str,
    sets: &[String],
    opts: SimOptions,
) -> Result<SimHandle> {
    let result = Arc::new(Mutex::new(SimResult::default()));
    let r = result.clone();
    // The settings are part of the label: two simulated receivers of one scenario differ by
    // them, and the recording's `receiver/<k>` metadata should tell them apart.
    let label = std::iter::once(format!("sim:{scenario}"))
        .chain(sets.iter().cloned())
        .collect::<Vec<_>>()
        .join(",");
    let thread = std::thread::spawn(move || {
        let stream = feed.open(label.clone());
        let sim_time = Arc::new(AtomicU64::new(0f64.to_bits()));
        let writer = FeedWriter {
            feed: feed.clone(),
            stream,
            sim_time: sim_time.clone(),
            buf: Vec::with_capacity(CHUNK + 128),
            realtime: opts.realtime.then(Instant::now),
        };
        let duration_s = exp.duration_s;
        let mut truth = Vec::new();
        let run = exp.run(writer, |k, s| {
            sim_time.store(s.t.to_bits(), Ordering::Relaxed);
            if opts.keep_truth && truth.len() < MAX_TRUTH {
                truth.push(TruthPoint { k, pos: s.pos });
            }
            if k % 640 == 0
                && let Some(f) = &opts.progress
            {
                f(&SimProgress {
                    label: &label,
                    simulated_s: s.t,
                    duration_s,
                    finished: false,
                });
            }
        });
        if let Some(f) = &opts.progress {
            f(&SimProgress {
                label: &label,
                simulated_s: duration_s,
                duration_s,
                finished: true,
            });
        }
        let mut res = r.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        res.truth = truth;
        match run {
            Ok((stats, mut w)) => {
                let _ = w.flush();
                res.stats = Some(stats);
                feed.close(stream, None);
            }
            // Stopped on request: an end, not a failure.
            Err(_) if feed.stopping() => feed.close(stream, None),
            Err(e) => {
                res.error = Some(e.to_string());
                feed.close(stream, Some(e.to_string()));
            }
        }
    });
    Ok(SimHandle { thread, result })
}
