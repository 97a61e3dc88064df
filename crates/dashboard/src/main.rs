//! `microimu-dashboard`: parses the command line, starts the daemon, opens the window.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Parser;
use dashboard::cli::{self, Args};
use dashboard::{DashboardApp, Live, Settings};

/// Settings are stored under this key by eframe's persistence.
const SETTINGS_KEY: &str = "microimu-dashboard-settings";

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("microimu-dashboard: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// What the screenshot mode waits for and where it writes.
struct Screenshot {
    path: PathBuf,
    after: Duration,
    started: Option<Instant>,
    requested: bool,
    /// Set by the callback: written (Ok) or why not.
    done: Arc<Mutex<Option<Result<(), String>>>>,
}

enum Source {
    Live(Box<Live>),
    Replay(Box<dashboard::replay::Replay>),
}

struct Window {
    app: DashboardApp,
    screenshot: Option<Screenshot>,
    persist: bool,
}

impl eframe::App for Window {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.app.show(ui);
        if let Some(s) = &mut self.screenshot {
            let ctx = ui.ctx().clone();
            let started = *s.started.get_or_insert_with(Instant::now);
            let finished = s
                .done
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .is_some();
            if finished {
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            } else if !s.requested && started.elapsed() >= s.after {
                s.requested = true;
                let (path, done) = (s.path.clone(), s.done.clone());
                ctx.request_screenshot(move |image| {
                    let r = save_png(&path, &image);
                    *done.lock().unwrap_or_else(PoisonError::into_inner) = Some(r);
                });
            }
            ctx.request_repaint_after(Duration::from_millis(50));
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.persist {
            eframe::set_value(storage, SETTINGS_KEY, &self.app.settings);
        }
    }
}

fn save_png(path: &std::path::Path, image: &egui::ColorImage) -> Result<(), String> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let rgba = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
        .ok_or_else(|| format!("screenshot of {w}×{h} has the wrong number of pixels"))?;
    // Opaque: the window has no transparency, and RGB is a quarter smaller.
    let rgb = image::DynamicImage::ImageRgba8(rgba).into_rgb8();
    rgb.save(path)
        .map_err(|e| format!("writing {}: {e}", path.display()))
}

fn run(args: &Args) -> Result<ExitCode> {
    let source = match &args.open {
        Some(path) => Source::Replay(Box::new(dashboard::replay::Replay::open(
            path,
            args.device,
        )?)),
        None => Source::Live(Box::new(
            Live::start(cli::config(args)?).context("starting the daemon")?,
        )),
    };
    let screenshot = args.screenshot.clone().map(|path| Screenshot {
        path,
        after: Duration::from_secs_f64(args.after.max(0.0)),
        started: None,
        requested: false,
        done: Arc::new(Mutex::new(None)),
    });
    let done = screenshot.as_ref().map(|s| s.done.clone());
    // A screenshot shows the defaults, not whatever layout this machine remembers.
    let persist = screenshot.is_none();
    let reset = args.reset_layout;
    let (w, h) = args.size;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([w, h])
            .with_title("microimu dashboard"),
        persist_window: persist,
        ..Default::default()
    };
    let result = eframe::run_native(
        "microimu-dashboard",
        options,
        Box::new(move |cc| {
            let settings = cc
                .storage
                .filter(|_| persist && !reset)
                .and_then(|s| eframe::get_value::<Settings>(s, SETTINGS_KEY))
                .unwrap_or_default();
            let app = match source {
                Source::Live(live) => DashboardApp::new(Some(*live), settings),
                Source::Replay(mut r) => {
                    // A screenshot of a replay shows it playing.
                    r.playing = !persist;
                    DashboardApp::replaying(*r, settings)
                }
            };
            Ok(Box::new(Window {
                app,
                screenshot,
                persist,
            }))
        }),
    );
    if let Err(e) = result {
        anyhow::bail!(
            "cannot open a window: {e} (no display? Set DISPLAY or WAYLAND_DISPLAY, or run under `Xvfb :99 & DISPLAY=:99 microimu-dashboard …`)"
        );
    }
    if let Some(done) = done {
        return match done.lock().unwrap_or_else(PoisonError::into_inner).take() {
            Some(Ok(())) => Ok(ExitCode::SUCCESS),
            Some(Err(e)) => {
                eprintln!("microimu-dashboard: {e}");
                Ok(ExitCode::FAILURE)
            }
            None => {
                eprintln!("microimu-dashboard: the window closed before the screenshot was taken");
                Ok(ExitCode::FAILURE)
            }
        };
    }
    Ok(ExitCode::SUCCESS)
}
