//! A running daemon: its reader threads and its processing thread, started from a
//! [`DaemonConfig`], stopped on request, joined into a [`Summary`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use crossbeam_channel::Receiver;
use recording::mcap::SessionInfo;

use crate::config::{DaemonConfig, INPUT_QUEUE_LEN, NoticeFn};
use crate::engine::Engine;
use crate::feed::{Feed, Input};
use crate::live::LiveOptions;
use crate::simsource::{self, SimOptions, SimResult};
use crate::source::SourceSpec;
use crate::station::Station;
use crate::summary::Summary;
use crate::tap::{Subscription, Tap};
use crate::{net, replay, serial};

/// A daemon run in progress.
///
/// Dropping it without [`Daemon::join`] asks it to stop and waits for it.
pub struct Daemon {
    stop: Arc<AtomicBool>,
    tap: Tap,
    thread: Option<JoinHandle<Summary>>,
}

impl Daemon {
    /// Starts the run: the recording is created, every source's reader thread and the
    /// processing thread are running when this returns. Errors (a recording that cannot be
    /// created, a calibration that cannot be inverted, a missing file source, an unknown
    /// scenario) stop the start.
    pub fn start(config: DaemonConfig) -> Result<Self> {
        Self::start_with_stop(config, Arc::new(AtomicBool::new(false)))
    }

    /// [`Daemon::start`] with a stop flag of the caller's (e.g. set by its Ctrl-C handler; the
    /// library installs no signal handler). The run sets it too when it ends.
    pub fn start_with_stop(config: DaemonConfig, stop: Arc<AtomicBool>) -> Result<Self> {
        if let Some(record) = &config.record {
            // Creating the recording truncates it: a replayed file must not be its own output.
            let replayed: Vec<&std::path::Path> = config
                .sources
                .iter()
                .filter_map(|s| match s {
                    SourceSpec::File(p) => Some(p.as_path()),
                    _ => None,
                })
                .collect();
            recording::output::check_outputs(&replayed, &[record])?;
        }
        let session = SessionInfo::now(config.software.clone(), config.label());
        let cal_meta = config
            .calibration
            .as_ref()
            .and_then(|c| c.source.as_deref().map(|s| (c.text.as_str(), s)));
        let mut station = Station::new(
            config.record.clone(),
            config.recorder.clone(),
            &session,
            config.collect_samples,
            cal_meta,
        )?
        .with_live(LiveOptions {
            calibration: config.calibration.as_ref().map(|c| c.file.clone()),
            track: config.track.clone(),
            pose_every: config.pose_every,
            keep_trajectory: config.collect_samples,
        })?
        .with_notices(config.on_notice.clone());
        let (feed, rx) = Feed::new(INPUT_QUEUE_LEN, stop.clone());
        station = station.with_tap(config.tap.clone(), Arc::new(feed.clock()));
        // Replayed files carry their original receive times: a latency against today's clock
        // would be meaningless.
        if !config
            .sources
            .iter()
            .any(|s| matches!(s, SourceSpec::File(_)))
        {
            station = station.with_latency_clock(Arc::new(feed.clock()));
        }
        // A device on the air cannot be paused: if the recording falls behind, what it cannot
        // take is dropped and counted rather than stalling decoding and tracking. Replays and
        // fast simulations wait instead, so their recordings are complete.
        if config.has_live_source() {
            station = station.dropping_when_behind();
        }
        let readers = match spawn_readers(&feed, &config) {
            Ok(r) => r,
            Err(e) => {
                // The readers already started end at the flag.
                stop.store(true, Ordering::SeqCst);
                return Err(e);
            }
        };
        let run = Run {
            feed,
            rx,
            readers,
            duration_s: config.duration_s,
            on_notice: config.on_notice.clone(),
            stop: stop.clone(),
            tap: config.tap.clone(),
            pose_every: config.pose_every,
        };
        let thread = std::thread::Builder::new()
            .name("processing".into())
            .spawn(move || run.process(station));
        let thread = match thread {
            Ok(t) => t,
            Err(e) => {
                stop.store(true, Ordering::SeqCst);
                return Err(e).context("starting the processing thread");
            }
        };
        Ok(Self {
            stop,
            tap: config.tap,
            thread: Some(thread),
        })
    }

    /// The run's live tap.
    pub fn tap(&self) -> &Tap {
        &self.tap
    }

    /// A new subscriber of the live tap ([`Tap::subscribe`]).
    pub fn subscribe(&self) -> Subscription {
        self.tap.subscribe()
    }

    /// Asks every reader and the processing thread to stop; what was read is still processed.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// Whether the run has ended (its summary is ready for [`Daemon::join`]).
    pub fn is_finished(&self) -> bool {
        self.thread.as_ref().is_none_or(JoinHandle::is_finished)
    }

    /// Waits until the sources have ended, the duration has passed or [`Daemon::stop`] was
    /// called, and everything read was processed and recorded; returns the run's summary.
    pub fn join(mut self) -> Result<Summary> {
        let thread = self
            .thread
            .take()
            .ok_or_else(|| anyhow!("the daemon was already joined"))?;
        thread
            .join()
            .map_err(|_| anyhow!("the daemon's processing thread panicked"))
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(t) = self.thread.take() {
            self.stop();
            let _ = t.join();
        }
    }
}

/// Runs the daemon until its sources end, its duration passes or `stop` is set; returns its
/// summary. The blocking form of [`Daemon::start_with_stop`] + [`Daemon::join`].
pub fn run(config: DaemonConfig, stop: Arc<AtomicBool>) -> Result<Summary> {
    Daemon::start_with_stop(config, stop)?.join()
}

/// The reader threads and what simulated sources will report.
struct Readers {
    threads: Vec<JoinHandle<()>>,
    sims: Vec<Arc<Mutex<SimResult>>>,
}

/// Starts a reader thread per source.
fn spawn_readers(feed: &Feed, config: &DaemonConfig) -> Result<Readers> {
    let mut readers = Readers {
        threads: Vec::new(),
        sims: Vec::new(),
    };
    for spec in &config.sources {
        let f = feed.clone();
        let h = match spec.clone() {
            SourceSpec::Serial { path, baud } => {
                serial::check(&path, baud, config.wait_for_sources)?;
                std::thread::spawn(move || serial::run(f, path, baud))
            }
            SourceSpec::TcpConnect(addr) => {
                let first = net::connect_first(&addr, config.wait_for_sources)?;
                std::thread::spawn(move || net::connect(f, addr, first))
            }
            SourceSpec::TcpListen(addr) => {
                let listener = net::bind_tcp(addr)?;
                std::thread::spawn(move || net::listen(f, addr, listener))
            }
            SourceSpec::Udp(addr) => {
                let socket = net::bind_udp(addr)?;
                std::thread::spawn(move || net::udp(f, addr, socket))
            }
            SourceSpec::File(path) => {
                replay::check(&path)?;
                std::thread::spawn(move || replay::run(f, &path))
            }
            SourceSpec::Sim { scenario, sets } => {
                let opts = SimOptions {
                    realtime: config.realtime,
                    keep_truth: config.sim_truth,
                    progress: config.sim_progress.clone(),
                };
                let sim = simsource::spawn_with(f, &scenario, &sets, opts)?;
                readers.sims.push(sim.result);
                sim.thread
            }
        };
        readers.threads.push(h);
    }
    Ok(readers)
}

/// What the processing thread runs with.
struct Run {
    feed: Feed,
    rx: Receiver<Input>,
    readers: Readers,
    duration_s: Option<f64>,
    on_notice: Option<NoticeFn>,
    stop: Arc<AtomicBool>,
    tap: Tap,
    pose_every: u32,
}

impl Run {
    /// The processing loop over the readers' inputs, then the end of the run.
    fn process(self, station: Station) -> Summary {
        let Run {
            feed,
            rx,
            readers,
            duration_s,
            on_notice,
            stop,
            tap,
            pose_every,
        } = self;
        let clock = feed.clock();
        let dropped = feed.dropped_bytes.clone();
        // Holding a sender would keep the queue open after the readers have gone.
        drop(feed);
        let mut engine = Engine::new(station);
        engine.on_notice = on_notice;
        let stop2 = stop.clone();
        let clock2 = clock.clone();
        engine.run(&rx, clock, move || {
            if duration_s.is_some_and(|d| clock2() >= d) {
                stop2.store(true, Ordering::SeqCst);
            }
            !stop2.load(Ordering::SeqCst)
        });
        stop.store(true, Ordering::SeqCst);
        // Readers see the stop flag within their read timeouts. A replaying reader may be
        // blocked on a full queue, so keep draining (and processing: it was received) until
        // all have ended.
        let threads = readers.threads;
        while threads.iter().any(|h| !h.is_finished()) {
            if let Ok(input) = rx.recv_timeout(Duration::from_millis(20)) {
                engine.handle(input);
            }
        }
        for h in threads {
            let _ = h.join();
        }
        while let Ok(input) = rx.try_recv() {
            engine.handle(input);
        }
        let slow_inputs = engine.slow;
        let (streams, station, notices) = engine.finish();
        tap.close();
        let sims = readers
            .sims
            .iter()
            .map(|r| std::mem::take(&mut *r.lock().unwrap_or_else(PoisonError::into_inner)))
            .collect();
        Summary::build(
            streams,
            station,
            notices,
            dropped.load(Ordering::Relaxed),
            slow_inputs,
            sims,
            pose_every,
        )
    }
}
