//! UI frame-build time (CPU: egui's layout and the dashboard's own work, not the GPU) with
//! synthetic devices streaming at 640 Hz, through the same `DashboardApp::show` the window runs.
//!
//! `cargo bench -p dashboard --bench frame_time` (release). Each frame takes one tap update
//! (25 a second in a live run, so this is a frame rate of 25/s at the worst) and is built by
//! egui_kittest's harness; the figures are per frame, p50 / p99 / max over FRAMES frames after a
//! warm-up that fills the plot window.

use std::time::{Duration, Instant};

use dashboard::synthetic::Fleet;
use dashboard::{DashboardApp, Settings};
use egui_kittest::Harness;

const FRAMES: usize = 600;

struct Case {
    name: &'static str,
    devices: u32,
    window_s: f64,
    select_all: bool,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn run(case: &Case) {
    let mut fleet = Fleet::new(case.devices, 640.0);
    let t0 = Instant::now();
    let settings = Settings {
        window_s: case.window_s,
        ..Settings::default()
    };
    let mut app = DashboardApp::new(None, settings);
    let warmup = (case.window_s / fleet.interval_s).ceil() as usize;
    let started = Instant::now();
    let mut k = 0u64;
    for _ in 0..warmup {
        app.ingest(&fleet.next_update(), t0 + Duration::from_millis(40 * k));
        k += 1;
    }
    let fill_s = started.elapsed().as_secs_f64();
    if case.select_all {
        app.state.select_all_shown();
    } else {
        app.state.select_only(0);
    }
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .with_accessibility_check(false)
        .build_ui_state(|ui, app: &mut DashboardApp| app.show(ui), app);
    for _ in 0..30 {
        h.step();
    }
    let mut frame_ms = Vec::with_capacity(FRAMES);
    let mut ingest_ms = Vec::with_capacity(FRAMES);
    for _ in 0..FRAMES {
        let u = fleet.next_update();
        let a = Instant::now();
        h.state_mut().ingest(&u, t0 + Duration::from_millis(40 * k));
        let b = Instant::now();
        h.step();
        let c = Instant::now();
        k += 1;
        ingest_ms.push((b - a).as_secs_f64() * 1e3);
        frame_ms.push((c - b).as_secs_f64() * 1e3);
    }
    let points: usize = h.output().shapes.len();
    for v in [&mut frame_ms, &mut ingest_ms] {
        v.sort_by(f64::total_cmp);
    }
    println!(
        "{:<44} frame p50 {:6.2} ms  p99 {:6.2} ms  max {:6.2} ms | ingest p50 {:5.2} ms p99 {:5.2} ms | {} shapes, window filled in {:.1} s",
        case.name,
        quantile(&frame_ms, 0.5),
        quantile(&frame_ms, 0.99),
        frame_ms[FRAMES - 1],
        quantile(&ingest_ms, 0.5),
        quantile(&ingest_ms, 0.99),
        points,
        fill_s,
    );
}

/// Resident set size of this process, MiB (Linux; `None` elsewhere).
fn rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

/// Memory over a 10-minute run of 16 devices at 640 Hz, all plotted: the rings stop growing
/// once the longest window (and the link history) is full.
fn memory() {
    let mut fleet = Fleet::new(16, 640.0);
    let t0 = Instant::now();
    let mut app = DashboardApp::new(None, Settings::default());
    app.ingest(&fleet.next_update(), t0);
    app.state.select_all_shown();
    let updates_per_min = (60.0 / fleet.interval_s) as u64;
    let mut at = Vec::new();
    for k in 1..=(10 * updates_per_min) {
        app.ingest(&fleet.next_update(), t0 + Duration::from_millis(40 * k));
        if k % (2 * updates_per_min) == 0 {
            at.push(format!(
                "{} min {:.0} MiB",
                k / updates_per_min,
                rss_mib().unwrap_or(f64::NAN)
            ));
        }
    }
    println!(
        "memory, 16 devices all plotted, 10 min at 640 Hz: {}",
        at.join(", ")
    );
}

fn main() {
    // `cargo test --benches` runs this too: one short case then.
    let quick = std::env::args().any(|a| a == "--test" || a == "--list");
    if quick {
        return;
    }
    for case in [
        Case {
            name: "16 devices, 1 plotted, 60 s window",
            devices: 16,
            window_s: 60.0,
            select_all: false,
        },
        Case {
            name: "16 devices, all 16 plotted, 60 s window",
            devices: 16,
            window_s: 60.0,
            select_all: true,
        },
        Case {
            name: "1000 devices in the table, 1 plotted, 10 s",
            devices: 1000,
            window_s: 10.0,
            select_all: false,
        },
    ] {
        run(&case);
    }
    memory();
}
