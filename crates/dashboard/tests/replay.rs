//! Replaying a recording (`--open`): a recording made by the daemon library opens, the time
//! slider scrubs forward and back, and playback moves at the chosen speed.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use daemon::DaemonConfig;
use dashboard::replay::Replay;
use dashboard::{DashboardApp, Settings};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

/// A 3 s simulated walk recorded by the daemon, as `basestation run --record` writes it.
fn recorded_walk(dir: &std::path::Path) -> std::path::PathBuf {
    let rec = dir.join("walk.mcap");
    let config = DaemonConfig::new(vec!["sim:walk,duration_s=3".parse().unwrap()]).recording(&rec);
    let summary = daemon::run(config, Arc::new(AtomicBool::new(false))).unwrap();
    assert!(summary.recording.unwrap().messages > 0);
    rec
}

struct Under {
    app: DashboardApp,
    now: Instant,
}

/// Newest plotted sample, s after the recording's first.
fn newest(app: &DashboardApp) -> f64 {
    let r = app.replay.as_ref().unwrap();
    app.state.newest_t().unwrap() - r.start_s()
}

#[test]
fn an_mcap_opens_and_the_time_slider_scrubs_both_ways() {
    let dir = tempfile::tempdir().unwrap();
    let path = recorded_walk(dir.path());
    let replay = Replay::open(&path, None).unwrap();
    let duration = replay.duration_s();
    assert!((2.9..3.1).contains(&duration), "{duration} s");
    let n = replay.len();
    let app = DashboardApp::replaying(replay, Settings::default());
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(
            |ui, u: &mut Under| u.app.show_at(ui, u.now),
            Under {
                app,
                now: Instant::now(),
            },
        );
    h.run();
    assert!(h.query_by_label("replay").is_some());
    assert_eq!(h.state().app.state.devices().len(), 1);
    // Paused at the start: only the first sample is shown.
    assert_eq!(h.state().app.state.history(0).unwrap().imu.len(), 1);

    h.get_by_role_and_label(Role::Slider, "time")
        .set_value_accesskit(2.0);
    h.run();
    let app = &h.state().app;
    assert!((newest(app) - 2.0).abs() < 2.0 / 640.0, "{}", newest(app));
    let shown = app.state.history(0).unwrap().imu.len();
    // Everything up to the head (the walk's radio model loses a few samples).
    assert!(
        (2.0 * 640.0 * 0.97..=2.0 * 640.0 + 1.0).contains(&(shown as f64)),
        "{shown}"
    );

    // Back to 0.5 s: the plots hold what came before the head, nothing after it.
    h.get_by_role_and_label(Role::Slider, "time")
        .set_value_accesskit(0.5);
    h.run();
    let app = &h.state().app;
    assert!((newest(app) - 0.5).abs() < 2.0 / 640.0, "{}", newest(app));
    let back = app.state.history(0).unwrap().imu.len();
    assert!(
        (0.5 * 640.0 * 0.97..=0.5 * 640.0 + 1.0).contains(&(back as f64)),
        "{back}"
    );

    // Play at 2x: 5 frames 37 ms apart move the head 0.37 s (to positions that are not round).
    h.get_by_label("speed").click();
    h.run();
    h.get_by_label("2x").click();
    h.run();
    h.get_by_label("Play").click();
    h.run();
    assert!(h.state().app.replay.as_ref().unwrap().playing);
    let before = h.state().app.replay.as_ref().unwrap().position_s();
    for _ in 0..5 {
        h.state_mut().now += Duration::from_millis(37);
        h.step();
    }
    let after = h.state().app.replay.as_ref().unwrap().position_s();
    // Playing goes on from where it was: nothing was refilled (the link history keeps every
    // frame's point since the last scrub), and every sample up to the head is shown.
    let app = &h.state().app;
    assert!(
        app.state.link.len() >= 5,
        "{} link points",
        app.state.link.len()
    );
    let shown = app.state.history(0).unwrap().imu.len();
    assert!((newest(app) - after).abs() < 2.0 / 640.0, "{}", newest(app));
    assert!(
        (after * 640.0 * 0.97..=after * 640.0 + 1.0).contains(&(shown as f64)),
        "{shown}"
    );
    // The magnetometer and temperatures follow the head (one reading a frame).
    let aux = &h.state().app.state.history(0).unwrap().aux;
    assert!(aux.len() >= 5 && aux.iter().all(|a| a.mag_ut.iter().all(|m| m.is_finite())));
    assert!((after - before - 0.37).abs() < 1e-9, "{before} → {after}");
    // Space pauses; the head stays.
    h.key_press(egui::Key::Space);
    h.run();
    let r = h.state().app.replay.as_ref().unwrap();
    assert!(!r.playing);
    let paused_at = r.position_s();
    h.state_mut().now += Duration::from_secs(1);
    h.run();
    assert_eq!(
        h.state().app.replay.as_ref().unwrap().position_s(),
        paused_at
    );
    // To the end: every sample of the recording was handed over, in a 60 s window.
    h.get_by_role_and_label(Role::Slider, "time")
        .set_value_accesskit(duration);
    h.run();
    assert_eq!(h.state().app.state.history(0).unwrap().imu.len(), n);
}

#[test]
fn a_file_that_is_not_a_recording_says_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"not an mcap file").unwrap();
    let e = format!("{:#}", Replay::open(&bad, None).unwrap_err());
    assert!(e.contains("bad.mcap"), "{e}");
    let e = format!(
        "{:#}",
        Replay::open(&dir.path().join("missing.mcap"), None).unwrap_err()
    );
    assert!(e.contains("missing.mcap"), "{e}");
}
