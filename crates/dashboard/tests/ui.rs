//! The real dashboard UI driven headlessly (egui_kittest, no GPU): what a user clicks and types
//! changes what the state says and what the window shows.

use std::time::{Duration, Instant};

use dashboard::state::SortKey;
use dashboard::synthetic::Fleet;
use dashboard::{DashboardApp, Settings};
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

/// The app with its own clock, so that staleness does not depend on how fast the test runs.
struct Under {
    app: DashboardApp,
    now: Instant,
}

fn harness(devices: u32, updates: usize) -> (Harness<'static, Under>, Fleet) {
    let mut fleet = Fleet::new(devices, 640.0);
    let t0 = Instant::now();
    let mut app = DashboardApp::new(None, Settings::default());
    for k in 0..updates {
        app.ingest(
            &fleet.next_update(),
            t0 + Duration::from_millis(40 * k as u64),
        );
    }
    let now = t0 + Duration::from_millis(40 * updates as u64);
    let h = Harness::builder()
        .with_size([1500.0, 940.0])
        .build_ui_state(
            |ui, u: &mut Under| u.app.show_at(ui, u.now),
            Under { app, now },
        );
    (h, fleet)
}

#[test]
fn clicking_a_row_selects_the_device_and_ctrl_click_adds_one() {
    let (mut h, _) = harness(3, 10);
    h.run();
    h.get_by_label("0/2").click();
    h.run();
    assert_eq!(
        h.state()
            .app
            .state
            .selected()
            .iter()
            .copied()
            .collect::<Vec<_>>(),
        [2]
    );
    h.get_by_label("0/0")
        .click_modifiers(egui::Modifiers::COMMAND);
    h.run();
    assert_eq!(
        h.state()
            .app
            .state
            .selected()
            .iter()
            .copied()
            .collect::<Vec<_>>(),
        [0, 2]
    );
    // The orientation follows the first selected device.
    assert!(h.query_by_label_contains("0/0: q (w, x, y, z)").is_some());
    h.key_press(egui::Key::Escape);
    h.run();
    assert!(h.state().app.state.selected().is_empty());
}

#[test]
fn an_axis_toggle_hides_its_curves() {
    let (mut h, _) = harness(1, 20);
    h.run();
    assert!(h.state().app.settings.axes[0]);
    h.get_by_role_and_label(Role::Button, "x").click();
    h.run();
    assert!(!h.state().app.settings.axes[0]);
    h.key_press(egui::Key::Y);
    h.run();
    assert!(!h.state().app.settings.axes[1]);
    h.get_by_role_and_label(Role::Button, "x").click();
    h.run();
    assert!(h.state().app.settings.axes[0]);
}

#[test]
fn pause_freezes_the_plots_and_resume_goes_on() {
    let (mut h, mut fleet) = harness(2, 10);
    h.run();
    h.get_by_label("Pause").click();
    h.run();
    assert!(h.state().app.state.paused());
    assert!(h.query_by_label_contains("PAUSED").is_some());
    let n = h.state().app.state.history(0).map(|x| x.imu.len());
    let now = h.state().now;
    h.state_mut().app.ingest(&fleet.next_update(), now);
    h.run();
    assert_eq!(h.state().app.state.history(0).map(|x| x.imu.len()), n);
    h.get_by_label("Resume").click();
    h.run();
    assert!(!h.state().app.state.paused());
    h.state_mut().app.ingest(&fleet.next_update(), now);
    h.run();
    assert!(h.state().app.state.history(0).map(|x| x.imu.len()) > n);
    // Space does the same.
    h.key_press(egui::Key::Space);
    h.run();
    assert!(h.state().app.state.paused());
}

#[test]
fn clicking_a_header_sorts_the_table_and_again_reverses_it() {
    let (mut h, _) = harness(12, 5);
    h.run();
    h.get_by_label("RSSI dBm").click();
    h.run();
    let sort = h.state().app.state.sort();
    assert_eq!((sort.key, sort.descending), (SortKey::Rssi, false));
    let rssi = |h: &mut Harness<'static, Under>| {
        let s = &mut h.state_mut().app.state;
        let rows = s.rows().to_vec();
        rows.iter()
            .map(|&i| s.device(i).and_then(|d| d.rssi_dbm).unwrap_or(f64::NAN))
            .collect::<Vec<_>>()
    };
    let up = rssi(&mut h);
    assert!(up.windows(2).all(|w| w[0] <= w[1]), "{up:?}");
    h.get_by_label("RSSI dBm").click();
    h.run();
    let down = rssi(&mut h);
    assert!(down.windows(2).all(|w| w[0] >= w[1]), "{down:?}");
    assert!(
        h.query_by_label("▼").is_some(),
        "the header shows the direction"
    );
    assert_eq!(h.state().app.settings.sort.key, SortKey::Rssi);
}

#[test]
fn typing_into_the_filter_narrows_the_table() {
    let (mut h, _) = harness(12, 3);
    h.run();
    h.get_by_role(Role::TextInput).click();
    h.run();
    h.get_by_role(Role::TextInput).type_text("0/1");
    h.run();
    let s = &mut h.state_mut().app.state;
    assert_eq!(s.filter(), "0/1");
    assert_eq!(s.rows(), &[1, 10, 11]);
    // Shortcuts are off while typing: "x" went into the field, not to the axis toggle.
    h.get_by_role(Role::TextInput).type_text("x");
    h.run();
    assert!(h.state().app.settings.axes[0]);
}

#[test]
fn a_silent_device_is_shown_stale() {
    let (mut h, mut fleet) = harness(3, 10);
    fleet.silent[1] = true;
    let start = h.state().now;
    for k in 0..40 {
        let u = fleet.next_update();
        h.state_mut()
            .app
            .ingest(&u, start + Duration::from_millis(40 * k));
    }
    h.state_mut().now = start + Duration::from_millis(40 * 40);
    h.run();
    assert_eq!(h.state().app.state.stale_count(h.state().now), 1);
    assert_eq!(h.query_all_by_label_contains("STALE").count(), 1);
    assert!(h.query_by_label("1 stale").is_some());
}

#[test]
fn a_thousand_devices_build_only_the_rows_on_screen() {
    let (mut h, _) = harness(1000, 2);
    h.run();
    assert_eq!(h.state().app.state.devices().len(), 1000);
    assert!(h.query_all_by_label("0/0").next().is_some());
    // Virtualised: the last device's row is not built until it is scrolled to.
    assert!(h.query_by_label("4/199").is_none());
    assert!(h.query_by_label_contains("1000 of 1000 shown").is_some());
}

#[test]
fn view_toggles_and_theme_follow_keys_and_buttons() {
    let (mut h, _) = harness(2, 5);
    h.run();
    // The toggle and the view's heading.
    assert_eq!(h.query_all_by_label("Trajectory").count(), 2);
    h.key_press(egui::Key::Num3);
    h.key_press(egui::Key::Num4);
    h.run();
    assert!(!h.state().app.settings.show_trajectory);
    assert_eq!(h.query_all_by_label("Trajectory").count(), 1);
    assert!(h.query_by_label_contains("path").is_none());
    h.get_by_label("Light theme").click();
    h.run();
    assert!(!h.state().app.settings.dark);
    assert!(h.query_by_label("Dark theme").is_some());
}
