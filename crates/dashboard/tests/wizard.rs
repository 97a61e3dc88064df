//! The calibration wizard on the simulated 12-position cube: the window shows the poses as they
//! are captured and the parameters still undetermined, and writes a calibration that equals
//! `basestation calibrate accel` (the library's `calibrate_file`) on the same samples.

use std::time::{Duration, Instant};

use calib::file::CalibrationFile;
use daemon::DaemonConfig;
use dashboard::synthetic::Fleet;
use dashboard::wizard::{Step, Wizard};
use dashboard::{DashboardApp, Live, Settings};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use offline::calibrate::{CalibrateOptions, Kind};

fn read(path: &std::path::Path) -> CalibrationFile {
    CalibrationFile::parse(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_wizard_on_the_simulated_cube_writes_what_calibrate_accel_fits_on_the_same_samples() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cal.toml");
    // As fast as the machine goes: then the tap publishes seldom, with many samples each, so
    // its per-device bound and the queue are made to hold the whole run (no gap in the capture).
    let tap = daemon::Tap::new(daemon::TapOptions {
        max_samples_per_device: 1 << 20,
        ..daemon::TapOptions::default()
    });
    let config = DaemonConfig::new(vec!["sim:cube".parse().unwrap()]).with_tap(tap);
    let live = Live::start_with_queue(config, 100_000).unwrap();
    let mut app = DashboardApp::new(Some(live), Settings::default());
    // Capturing from the first sample: the cube's first pose starts at once.
    let mut w = Wizard::new(0, "0/?".into(), 640.0, out.clone());
    w.start(Step::Accel);
    app.wizard = Some(w);
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(|ui, app: &mut DashboardApp| app.show(ui), app);
    let deadline = Instant::now() + Duration::from_secs(300);
    while h.state().live.as_ref().is_some_and(Live::running) || !h.state().state.ended {
        assert!(
            Instant::now() < deadline,
            "the cube run did not end in 300 s"
        );
        h.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    h.run();
    let w = h.state().wizard.as_ref().unwrap();
    assert_eq!(w.updates_lost, 0);
    assert_eq!(w.samples_cut, 0);
    assert_eq!(w.device_name, "0/1");
    assert_eq!(w.accel_progress.poses.len(), 12, "{:?}", w.accel_progress);
    assert!(w.accel_progress.unobservable.is_empty());
    // The residual fell from the nominal scale's to the noise.
    let p = &w.accel_progress;
    assert!(
        p.rms_after_mps2.unwrap() < 0.01 * p.rms_before_mps2.unwrap(),
        "{p:?}"
    );
    assert!(
        h.query_by_label_contains("12 static poses captured")
            .is_some()
    );
    assert!(
        h.query_by_label("every parameter is determined by the poses so far")
            .is_some()
    );

    h.get_by_label("Fit and write accelerometer").click();
    h.run();
    assert!(h.query_by_label_contains("wrote").is_some());
    let w = h.state().wizard.as_ref().unwrap();
    let written = w.result.clone().unwrap().unwrap();
    assert!(
        written.summary.starts_with("accel: 12 static poses"),
        "{}",
        written.summary
    );

    // The same samples through `basestation calibrate accel`'s path: a CSV file and the
    // library's calibrate_file with the command line's defaults.
    let csv = dir.path().join("captured.csv");
    w.accel_recording().write_csv(&csv).unwrap();
    let cli_out = dir.path().join("cli.toml");
    offline::calibrate::calibrate_file(
        Kind::Accel,
        &csv,
        &cli_out,
        &CalibrateOptions::default(),
        &mut offline::notice::ignore,
    )
    .unwrap();
    let a = read(&out).accel.unwrap();
    let b = read(&cli_out).accel.unwrap();
    assert_eq!(a.s, b.s);
    assert_eq!(a.b, b.b);
    assert_eq!(a.s_std, b.s_std);
    assert_eq!(a.b_std, b.b_std);
    assert_eq!(a.fixed, b.fixed);
    assert_eq!(a.observability, b.observability);
    assert_eq!(a.residuals, b.residuals);
    assert_eq!(a.table3, b.table3);
    assert_eq!(a.provenance.samples, b.provenance.samples);
    assert_eq!(a.provenance.items, 12);
    assert!(
        a.axis_scale.iter().all(|s| (s - 1.0).abs() < 0.05),
        "{:?}",
        a.axis_scale
    );

    // The same capture arriving as a live run delivers it (26 samples per update): the window
    // counts the poses up, names what the first poses leave undetermined, and the residual
    // of the fit on the poses so far ends at the noise.
    progressive(&w.accel_recording());
}

/// Feeds the samples of `rec` to a fresh wizard 26 at a time, drawing the window each second.
fn progressive(rec: &recording::Recording) {
    let t = rec.column("t").unwrap();
    let [x, y, z] = rec.require3(["ax", "ay", "az"]).unwrap();
    let mut template = (*Fleet::new(1, 640.0).next_update()).clone();
    template.devices[0].receiver = 0;
    template.devices[0].address = 1;
    let mut app = DashboardApp::new(None, Settings::default());
    app.ingest(&std::sync::Arc::new(template.clone()), Instant::now());
    let mut w = Wizard::new(0, "0/1".into(), 640.0, "unused.toml".into());
    w.start(Step::Accel);
    app.wizard = Some(w);
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(|ui, app: &mut DashboardApp| app.show(ui), app);
    let mut counts = Vec::new();
    let mut undetermined_at = None;
    let rows: Vec<usize> = (0..t.len()).collect();
    for (k, chunk) in rows.chunks(26).enumerate() {
        let mut u = template.clone();
        u.seq = k as u64 + 1;
        u.samples = chunk
            .iter()
            .map(|&i| daemon::TapSample {
                device: 0,
                index: i as u64,
                t_s: t[i],
                host_time_s: t[i],
                accel_mps2: [x[i], y[i], z[i]],
                gyro_radps: [0.0; 3],
            })
            .collect();
        h.state_mut().wizard.as_mut().unwrap().ingest(&u);
        if k % 25 == 0 {
            h.step();
            let n = h
                .state()
                .wizard
                .as_ref()
                .unwrap()
                .accel_progress
                .poses
                .len();
            counts.push(n);
            if n > 0
                && undetermined_at.is_none()
                && h.query_by_label_contains("still undetermined").is_some()
            {
                undetermined_at = Some(n);
            }
        }
    }
    h.state_mut().wizard.as_mut().unwrap().analyse_accel();
    h.run();
    let w = h.state().wizard.as_ref().unwrap();
    assert_eq!(w.updates_lost, 0);
    assert_eq!(w.accel_samples(), t.len());
    assert_eq!(w.accel_progress.poses.len(), 12);
    assert!(
        counts.iter().any(|&n| n > 0 && n < 12),
        "poses came one by one: {counts:?}"
    );
    // A few poses cannot determine nine parameters; the window said so.
    let at = undetermined_at.expect("the window named undetermined parameters");
    assert!(at < 9, "named at {at} poses");
    // The residual from the twelfth pose on: at the noise once the twelfth is complete.
    let r = &w.residual_history;
    assert!(r.len() > 3, "{r:?}");
    assert!(r.last().unwrap()[1] < 1e-3, "{:?}", r.last());
    let before = w.accel_progress.rms_before_mps2.unwrap();
    assert!(r.iter().all(|x| x[1] < 0.01 * before), "{before} {r:?}");
    assert!(
        h.query_by_label("every parameter is determined by the poses so far")
            .is_some()
    );
}

#[test]
fn the_calibrate_button_opens_the_wizard_on_the_selected_device_and_captures() {
    let mut fleet = Fleet::new(3, 640.0);
    let t0 = Instant::now();
    let mut app = DashboardApp::new(None, Settings::default());
    for k in 0..5 {
        app.ingest(&fleet.next_update(), t0 + Duration::from_millis(40 * k));
    }
    app.state.select_only(2);
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(|ui, app: &mut DashboardApp| app.show(ui), app);
    h.run();
    h.get_by_label("Calibrate").click();
    h.run();
    assert!(h.query_by_label("Calibration wizard").is_some());
    let w = h.state().wizard.as_ref().unwrap();
    assert_eq!((w.device, w.device_name.as_str()), (2, "0/2"));
    h.get_by_label("Start capture").click();
    h.run();
    assert!(h.state().wizard.as_ref().unwrap().capturing);
    // Updates reach the wizard through the same path as the daemon's (its ingest).
    for _ in 0..25 {
        let u = fleet.next_update();
        h.state_mut().wizard.as_mut().unwrap().ingest(&u);
    }
    let w = h.state().wizard.as_ref().unwrap();
    assert_eq!(w.accel_samples(), 25 * 26);
    // The synthetic motion never rests: no pose, and the write refuses with a reason.
    h.get_by_label("Stop capture").click();
    h.run();
    assert!(h.query_by_label_contains("no static pose yet").is_some());
    h.get_by_label("2 Magnetometer").click();
    h.run();
    assert!(h.query_by_label_contains("magnetometer readings").is_some());
    h.key_press(egui::Key::W);
    h.run();
    assert!(h.state().wizard.is_none(), "W closes the wizard");
}

#[test]
fn the_magnetometer_step_writes_what_calibrate_mag_fits_on_the_same_readings() {
    // The simulated rotation in a clean field, decoded by the daemon; its readings reach the
    // wizard one per tap update, as a live run delivers them (10 Hz beside 25 updates a second).
    let config = DaemonConfig::new(vec!["sim:mag-rotation".parse().unwrap()]).collecting();
    let summary = daemon::run(
        config,
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    )
    .unwrap();
    let rec = &summary.collected[0].recording;
    let [mx, my, mz] = rec.require3(["mx", "my", "mz"]).unwrap();
    let readings: Vec<[f64; 3]> = (0..mx.len())
        .filter(|&i| mx[i].is_finite())
        .map(|i| [mx[i], my[i], mz[i]])
        .collect();
    assert!(readings.len() > 200, "{} readings", readings.len());

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cal.toml");
    let template = (*Fleet::new(1, 640.0).next_update()).clone();
    let mut app = DashboardApp::new(None, Settings::default());
    app.ingest(&std::sync::Arc::new(template.clone()), Instant::now());
    app.state.select_only(0);
    let mut h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(|ui, app: &mut DashboardApp| app.show(ui), app);
    h.run();
    h.key_press(egui::Key::W);
    h.run();
    h.state_mut().wizard.as_mut().unwrap().out = out.clone();
    h.get_by_label("2 Magnetometer").click();
    h.run();
    h.get_by_label("Start capture").click();
    h.run();
    for (k, m) in readings.iter().enumerate() {
        let mut u = template.clone();
        u.seq = k as u64 + 1;
        u.samples.clear();
        u.devices[0].mag_ut = Some(*m);
        h.state_mut().wizard.as_mut().unwrap().ingest(&u);
        if k % 100 == 0 {
            h.step();
        }
    }
    h.run();
    let w = h.state().wizard.as_ref().unwrap();
    // A reading equal to the one before is taken for the same (the tap shows each device's
    // last reading per update).
    let distinct = 1 + readings.windows(2).filter(|r| r[0] != r[1]).count();
    assert_eq!(w.mag_readings(), distinct);
    // The live fit shows the field norm's residual falling.
    let (before, after) = w.mag_spread.unwrap();
    assert!(after < 0.2 * before, "{before} → {after}");
    assert!(h.query_by_label_contains("field norm residual").is_some());
    h.get_by_label("Fit and write magnetometer").click();
    h.run();
    let w = h.state().wizard.as_ref().unwrap();
    let written = w.result.clone().unwrap().unwrap();
    assert!(
        written.summary.starts_with("mag (Robust)"),
        "{}",
        written.summary
    );

    let csv = dir.path().join("readings.csv");
    w.mag_recording().write_csv(&csv).unwrap();
    let cli_out = dir.path().join("cli.toml");
    offline::calibrate::calibrate_file(
        Kind::Mag,
        &csv,
        &cli_out,
        &CalibrateOptions::default(),
        &mut offline::notice::ignore,
    )
    .unwrap();
    let a = read(&out).mag.unwrap();
    let b = read(&cli_out).mag.unwrap();
    assert_eq!(a.s, b.s);
    assert_eq!(a.b, b.b);
    assert_eq!(a.table3, b.table3);
    assert_eq!(a.provenance.samples, distinct);
    assert!(read(&out).accel.is_none(), "only [mag] was written");
}
