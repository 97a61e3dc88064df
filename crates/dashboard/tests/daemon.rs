//! The dashboard fed by a real daemon on a short simulated walk: what the daemon decodes,
//! tracks and records reaches the views, and the end of the run is shown with its summary.

use std::time::{Duration, Instant};

use daemon::DaemonConfig;
use dashboard::{DashboardApp, Live, Settings};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

#[test]
fn a_simulated_walk_reaches_every_view_and_its_end_is_shown() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("walk.mcap");
    let config = DaemonConfig {
        realtime: true,
        sim_truth: true,
        ..DaemonConfig::new(vec!["sim:walk,duration_s=3".parse().unwrap()])
    }
    .tracking(ekf::track::TrackConfig::default())
    .recording(&rec)
    .with_tap(dashboard::app::tap());
    let live = Live::start(config).unwrap();
    let app = DashboardApp::new(Some(live), Settings::default());
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(|ui, app: &mut DashboardApp| app.show(ui), app);
    let deadline = Instant::now() + Duration::from_secs(30);
    while h.state().live.as_ref().is_some_and(Live::running) {
        assert!(
            Instant::now() < deadline,
            "the 3 s walk did not end in 30 s"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(30));
    }
    h.run();
    let app = h.state();
    let s = &app.state;
    assert!(s.ended, "the last update came");
    assert_eq!(s.devices().len(), 1);
    let d = &s.devices()[0];
    assert!(d.tracking && !d.calibrated);
    assert_eq!(
        s.tap_lost(),
        0,
        "a window drawing at full speed loses nothing"
    );
    let hist = s.history(0).unwrap();
    // About 3 s at 640 Hz, less what the radio model lost.
    assert!(hist.imu.len() > 1_500, "{} samples", hist.imu.len());
    assert!(!hist.track.is_empty(), "poses reached the trajectory");
    let summary = app.live.as_ref().unwrap().summary.as_ref().unwrap();
    let r = summary.recording.as_ref().unwrap();
    assert!(r.messages > 0 && r.failure.is_none());
    assert!(rec.exists());
    // The window says so.
    assert!(h.query_by_label("run ended").is_some());
    assert!(h.query_by_label_contains("messages written").is_some());
    assert!(h.query_by_label_contains("path").is_some());
    assert!(h.query_by_label_contains("q (w, x, y, z)").is_some());
}

#[test]
fn a_source_that_cannot_be_reached_says_so() {
    // A port nobody listens on: the connection is refused at once.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let spec = format!("tcp:127.0.0.1:{port}");
    // Without waiting, the start fails and names the source.
    let Err(e) = Live::start(DaemonConfig::new(vec![spec.parse().unwrap()])) else {
        panic!("a refused connection started");
    };
    assert!(format!("{e:#}").contains(&spec), "{e:#}");
    // Waiting (`--wait`), the window shows the retries.
    let config = DaemonConfig {
        wait_for_sources: true,
        ..DaemonConfig::new(vec![spec.parse().unwrap()])
    };
    let live = Live::start(config).unwrap();
    let app = DashboardApp::new(Some(live), Settings::default());
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(|ui, app: &mut DashboardApp| app.show(ui), app);
    let deadline = Instant::now() + Duration::from_secs(10);
    while h
        .query_all_by_label_contains("cannot connect")
        .next()
        .is_none()
    {
        assert!(
            Instant::now() < deadline,
            "no notice of the refused connection"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(30));
    }
    assert!(
        h.query_by_label_contains(&format!("! {spec}: 0 devices, 1 disconnects/retries"))
            .is_some()
    );
}
