//! The dashboard application: its state, the user's settings, and the daemon it watches.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::time::{Duration, Instant};

use anyhow::Result;
use daemon::{
    Daemon, DaemonConfig, Notice, NoticeKind, RecvError, Subscription, Summary, Tap, TapOptions,
};

use crate::replay::Replay;
use crate::state::{DashboardState, Sort};
use crate::wizard::Wizard;

/// Tap updates the dashboard's queue holds: 1 s at the default interval. A window that stalls
/// longer loses updates (counted and shown), never slows the daemon.
pub const TAP_QUEUE_LEN: usize = 25;
/// Most samples one tap update carries per device for the dashboard: 0.8 s at 640 Hz. Simulated
/// sources and replays hand over about 0.4 s of bytes under one host time, so the daemon's
/// default bound (0.2 s) would cut half of their samples from the plots and the calibration
/// wizard. Live receivers deliver ~26 samples per update, far below it. What a stalled window
/// holds is bounded by [`TAP_QUEUE_LEN`] updates: about 50 MB at a thousand live devices
/// (26 samples of 80 bytes each per update), at most 41 KB per device and update.
pub const TAP_MAX_SAMPLES_PER_DEVICE: u32 = 512;
/// Notices waiting for the next frame; more are dropped (the summary keeps them all).
const NOTICE_QUEUE_LEN: usize = 1024;
/// Frames asked for while the daemon runs, per second (updates come 25 times a second).
const FRAMES_PER_S: f64 = 30.0;

/// What the user chose: kept between runs.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Plot window, s (1–60).
    pub window_s: f64,
    /// Curves shown: x, y, z, norm.
    pub axes: [bool; 4],
    /// Plots shown: accelerometer, gyroscope, magnetometer, temperature.
    pub sensors: [bool; 4],
    /// Devices table shown.
    pub show_devices: bool,
    /// Sensor plots shown.
    pub show_sensors: bool,
    /// Trajectory shown.
    pub show_trajectory: bool,
    /// Orientation shown.
    pub show_orientation: bool,
    /// Link and recording shown.
    pub show_link: bool,
    /// Dark theme (else light).
    pub dark: bool,
    /// The table's order.
    pub sort: Sort,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            window_s: 10.0,
            axes: [true; 4],
            sensors: [true; 4],
            show_devices: true,
            show_sensors: true,
            show_trajectory: true,
            show_orientation: true,
            show_link: true,
            dark: true,
            sort: Sort::default(),
        }
    }
}

impl Settings {
    /// Plot window bounds, s.
    pub const WINDOW_RANGE_S: std::ops::RangeInclusive<f64> = 1.0..=60.0;
}

/// The tap the dashboard's daemon publishes on (give it to [`DaemonConfig::with_tap`]): the
/// default interval, [`TAP_MAX_SAMPLES_PER_DEVICE`].
pub fn tap() -> Tap {
    Tap::new(TapOptions {
        max_samples_per_device: TAP_MAX_SAMPLES_PER_DEVICE,
        ..TapOptions::default()
    })
}

/// A daemon run the dashboard watches through its own tap subscription.
pub struct Live {
    daemon: Option<Daemon>,
    sub: Subscription,
    notices: Receiver<Notice>,
    notices_dropped: Arc<std::sync::atomic::AtomicU64>,
    /// The sources, as given.
    pub sources: Vec<String>,
    /// The recording's file.
    pub record: Option<PathBuf>,
    /// The run's summary, once it has ended.
    pub summary: Option<Summary>,
    /// Why the run failed, if it did.
    pub error: Option<String>,
    record_size: Option<(Instant, u64)>,
}

impl Live {
    /// Starts the daemon of `config`, subscribed before its first byte.
    pub fn start(config: DaemonConfig) -> Result<Self> {
        Self::start_with_queue(config, TAP_QUEUE_LEN)
    }

    /// As [`Live::start`], with a tap queue of `queue_len` updates (tests that run a simulation
    /// faster than real time and must not lose any; a window uses [`TAP_QUEUE_LEN`]).
    pub fn start_with_queue(mut config: DaemonConfig, queue_len: usize) -> Result<Self> {
        let (tx, notices) = sync_channel(NOTICE_QUEUE_LEN);
        let dropped = Arc::new(std::sync::atomic::AtomicU64::new(0));
        config.on_notice = Some(notice_sender(tx, dropped.clone()));
        let sub = config.tap.subscribe_with_queue(queue_len);
        let sources = config.sources.iter().map(ToString::to_string).collect();
        let record = config.record.clone();
        let daemon = Daemon::start(config)?;
        Ok(Self {
            daemon: Some(daemon),
            sub,
            notices,
            notices_dropped: dropped,
            sources,
            record,
            summary: None,
            error: None,
            record_size: None,
        })
    }

    /// Whether the daemon still runs.
    pub fn running(&self) -> bool {
        self.daemon.is_some()
    }

    /// Notices dropped because the window did not take them in time.
    pub fn notices_dropped(&self) -> u64 {
        self.notices_dropped
            .load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The recording's size on disk, bytes (read at most once a second).
    pub fn record_size(&mut self, now: Instant) -> Option<u64> {
        let path = self.record.as_ref()?;
        match self.record_size {
            Some((at, size)) if now.duration_since(at) < Duration::from_secs(1) => Some(size),
            _ => {
                let size = std::fs::metadata(path).ok()?.len();
                self.record_size = Some((now, size));
                Some(size)
            }
        }
    }

    /// Asks the daemon to stop (it finishes its recording).
    pub fn stop(&self) {
        if let Some(d) = &self.daemon {
            d.stop();
        }
    }

    /// Hands what came since the last frame to `state`: at most a queue's worth of updates, so
    /// a frame never chases a daemon that publishes faster than it draws.
    fn drain(&mut self, state: &mut DashboardState, mut wizard: Option<&mut Wizard>, now: Instant) {
        for _ in 0..TAP_QUEUE_LEN {
            match self.sub.try_recv() {
                Ok(u) => {
                    if let Some(w) = wizard.as_deref_mut() {
                        w.ingest(&u);
                    }
                    state.ingest(&u, now);
                }
                Err(RecvError::Empty) => break,
                Err(RecvError::Ended) => {
                    self.finish();
                    break;
                }
            }
        }
        state.set_tap_lost(self.sub.lost());
        while let Ok(n) = self.notices.try_recv() {
            state.notice(n.kind, n.text);
        }
        if self.daemon.as_ref().is_some_and(Daemon::is_finished) {
            self.finish();
        }
    }

    fn finish(&mut self) {
        let Some(d) = self.daemon.take() else {
            return;
        };
        match d.join() {
            Ok(s) => self.summary = Some(s),
            Err(e) => self.error = Some(format!("{e:#}")),
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        self.stop();
    }
}

fn notice_sender(
    tx: SyncSender<Notice>,
    dropped: Arc<std::sync::atomic::AtomicU64>,
) -> daemon::NoticeFn {
    Arc::new(move |n: &Notice| {
        // The daemon's processing thread must never wait for the window.
        if let Err(TrySendError::Full(_)) = tx.try_send(n.clone()) {
            dropped.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
    })
}

/// The dashboard: what it knows, what the user chose, what it watches.
pub struct DashboardApp {
    /// Devices, histories, selection, table order.
    pub state: DashboardState,
    /// The user's settings.
    pub settings: Settings,
    /// The daemon it watches (none: fed by [`DashboardApp::ingest`] alone).
    pub live: Option<Live>,
    /// The calibration wizard, while open.
    pub wizard: Option<Wizard>,
    /// The recording replayed instead of a daemon (`--open`).
    pub replay: Option<Replay>,
    /// Where the run came from, for the title (e.g. the sources).
    pub title: String,
    /// Text typed into the table's filter.
    pub filter_text: String,
    applied_dark: Option<bool>,
    last_frame: Option<Instant>,
    /// The IMU plots' decimation, kept between frames per plotted device.
    pub(crate) imu_curves: std::collections::HashMap<u32, crate::decimate::Incremental<8>>,
}

impl DashboardApp {
    /// A dashboard watching `live` (or nothing), with `settings`.
    pub fn new(live: Option<Live>, settings: Settings) -> Self {
        let mut state = DashboardState::new();
        state.set_sort(settings.sort);
        let title = live
            .as_ref()
            .map_or_else(String::new, |l| l.sources.join(" "));
        Self {
            state,
            settings,
            live,
            replay: None,
            wizard: None,
            title,
            filter_text: String::new(),
            applied_dark: None,
            last_frame: None,
            imu_curves: std::collections::HashMap::new(),
        }
    }

    /// A dashboard replaying `replay` (paused at its start), with `settings`.
    pub fn replaying(replay: Replay, settings: Settings) -> Self {
        let mut app = Self::new(None, settings);
        app.title = format!("replay {}", replay.path.display());
        app.replay = Some(replay);
        app
    }

    /// Feeds one update directly (tests, benchmarks).
    pub fn ingest(&mut self, update: &Arc<daemon::TapUpdate>, now: Instant) {
        self.state.ingest(update, now);
    }

    /// Takes a notice directly (tests).
    pub fn notice(&mut self, kind: NoticeKind, text: &str) {
        self.state.notice(kind, text.to_string());
    }

    /// One frame: drain the tap, handle the keys, draw every view.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        self.show_at(ui, Instant::now());
    }

    /// One frame as of `now` (tests pass their own clock for stale devices).
    pub fn show_at(&mut self, ui: &mut egui::Ui, now: Instant) {
        if let Some(live) = &mut self.live {
            live.drain(&mut self.state, self.wizard.as_mut(), now);
        }
        if let Some(w) = &mut self.wizard {
            w.analyse_if_due();
        }
        if let Some(r) = &mut self.replay {
            if let Some(prev) = self.last_frame {
                r.advance(now.saturating_duration_since(prev));
            }
            if let Some((u, refill)) = r.take_update() {
                if refill {
                    self.state.rewind();
                }
                self.state.ingest(&u, now);
            }
        }
        self.last_frame = Some(now);
        if self.applied_dark != Some(self.settings.dark) {
            self.applied_dark = Some(self.settings.dark);
            ui.ctx().set_theme(if self.settings.dark {
                egui::Theme::Dark
            } else {
                egui::Theme::Light
            });
        }
        crate::ui::keys(self, ui);
        crate::ui::show(self, ui, now);
        self.settings.sort = self.state.sort();
        let playing = self.replay.as_ref().is_some_and(|r| r.playing);
        if playing || self.live.as_ref().is_some_and(Live::running) {
            ui.ctx()
                .request_repaint_after(Duration::from_secs_f64(1.0 / FRAMES_PER_S));
        } else if !self.state.devices().is_empty() {
            // Stale markers still change after the run: once a second is enough.
            ui.ctx().request_repaint_after(Duration::from_secs(1));
        }
    }
}
