//! Drawing: the top bar and the views, laid out as panels around the sensor plots.

mod devices;
mod link;
mod motion;
mod sensors;
pub mod wizard;

use std::time::Instant;

use egui::{Key, RichText};

use crate::app::{DashboardApp, Settings};

/// Draws every view of `app` into `ui`.
pub fn show(app: &mut DashboardApp, ui: &mut egui::Ui, now: Instant) {
    egui::Panel::top("top").show(ui, |ui| {
        top_bar(app, ui, now);
        if app.replay.is_some() {
            replay_bar(app, ui);
        }
    });
    if app.settings.show_link {
        egui::Panel::bottom("link")
            .resizable(true)
            .default_size(190.0)
            .show(ui, |ui| link::show(app, ui, now));
    }
    if app.settings.show_devices {
        egui::Panel::left("devices")
            .resizable(true)
            .default_size(620.0)
            .show(ui, |ui| devices::show(app, ui, now));
    }
    if app.settings.show_trajectory || app.settings.show_orientation {
        egui::Panel::right("motion")
            .resizable(true)
            .default_size(360.0)
            .show(ui, |ui| motion::show(app, ui));
    }
    egui::CentralPanel::default().show(ui, |ui| {
        if app.settings.show_sensors {
            sensors::show(app, ui);
        } else {
            ui.weak("Sensor plots hidden (press 2 or the Sensors toggle).");
        }
    });
    wizard::show(app, ui);
}

/// Play/pause, the time slider (scrub) and the speed of a replay.
fn replay_bar(app: &mut DashboardApp, ui: &mut egui::Ui) {
    let Some(r) = &mut app.replay else {
        return;
    };
    ui.horizontal(|ui| {
        if ui
            .button(if r.playing { "Pause replay" } else { "Play" })
            .on_hover_text("play / pause the recording (Space)")
            .clicked()
        {
            r.toggle_playing();
        }
        let mut p = r.position_s();
        let duration = r.duration_s();
        ui.spacing_mut().slider_width = (ui.available_width() - 380.0).max(200.0);
        let slider = ui
            .add(
                egui::Slider::new(&mut p, 0.0..=duration)
                    // Clamping (and so rounding) the head every frame would move it back a
                    // little each time: a scrub back, refilling the plots at every frame.
                    .clamping(egui::SliderClamping::Edits)
                    .max_decimals(2)
                    .suffix(" s")
                    .text("time"),
            )
            .on_hover_text("drag to scrub through the recording");
        if slider.changed() {
            r.seek(p);
            ui.ctx().request_repaint();
        }
        egui::ComboBox::from_label("speed")
            .selected_text(format!("{}x", r.speed))
            .show_ui(ui, |ui| {
                for s in crate::replay::SPEEDS {
                    ui.selectable_value(&mut r.speed, s, format!("{s}x"));
                }
            });
        ui.label(format!("{} samples", r.len()));
        for w in &r.warnings {
            ui.label(RichText::new(drawable(ui, w)).color(ui.visuals().warn_fg_color));
        }
    });
}

fn top_bar(app: &mut DashboardApp, ui: &mut egui::Ui, now: Instant) {
    ui.horizontal_wrapped(|ui| {
        ui.strong("microimu");
        let (text, color) = match &app.live {
            Some(l) if l.running() => ("running", ui.visuals().selection.stroke.color),
            Some(l) if l.error.is_some() => ("failed", ui.visuals().error_fg_color),
            Some(_) => ("run ended", ui.visuals().warn_fg_color),
            None if app.state.ended => ("run ended", ui.visuals().warn_fg_color),
            None if app.replay.is_some() => ("replay", ui.visuals().selection.stroke.color),
            None => ("no daemon", ui.visuals().weak_text_color()),
        };
        ui.label(RichText::new(text).color(color));
        if !app.title.is_empty() {
            ui.label(RichText::new(&app.title).monospace());
        }
        ui.separator();
        let n = app.state.devices().len();
        let stale = app.state.stale_count(now);
        ui.label(format!("{n} devices"));
        if stale > 0 {
            ui.label(RichText::new(format!("{stale} stale")).color(ui.visuals().warn_fg_color));
        }
        let lost = app.state.tap_lost();
        let lost_text = format!("tap: {} updates, {lost} lost", app.state.updates);
        if lost > 0 {
            ui.label(RichText::new(lost_text).color(ui.visuals().warn_fg_color))
                .on_hover_text("updates this window lost because it did not take them in time; the daemon and its recording lost nothing");
        } else {
            ui.label(lost_text);
        }
        ui.separator();
        let paused = app.state.paused();
        if ui
            .button(if paused { "Resume" } else { "Pause" })
            .on_hover_text("freeze the plots and the track (Space); the table keeps going")
            .clicked()
        {
            app.state.set_paused(!paused);
        }
        if ui.button("Clear").on_hover_text("clear the plots and tracks (C)").clicked() {
            app.state.clear_histories();
        }
        ui.add(
            egui::Slider::new(&mut app.settings.window_s, Settings::WINDOW_RANGE_S)
                .logarithmic(true)
                .max_decimals(0)
                .suffix(" s")
                .text("window"),
        )
        .on_hover_text("plot window (+ / −)");
        ui.separator();
        let s = &mut app.settings;
        ui.toggle_value(&mut s.show_devices, "Devices").on_hover_text("1");
        ui.toggle_value(&mut s.show_sensors, "Sensors").on_hover_text("2");
        ui.toggle_value(&mut s.show_trajectory, "Trajectory").on_hover_text("3");
        ui.toggle_value(&mut s.show_orientation, "Orientation").on_hover_text("4");
        ui.toggle_value(&mut s.show_link, "Link").on_hover_text("5");
        ui.separator();
        if ui
            .button(if s.dark { "Light theme" } else { "Dark theme" })
            .on_hover_text("T")
            .clicked()
        {
            s.dark = !s.dark;
        }
        if let Some(live) = &app.live
            && live.running()
            && ui
                .button("Stop run")
                .on_hover_text("stop the daemon (it finishes its recording)")
                .clicked()
        {
            live.stop();
        }
        if app.replay.is_none()
            && !app.state.devices().is_empty()
            && ui
                .selectable_label(app.wizard.is_some(), "Calibrate")
                .on_hover_text("calibration wizard for the selected device (W)")
                .clicked()
        {
            wizard::toggle(app);
        }
        ui.menu_button("Keys", |ui| {
            for (k, what) in [
                ("Space", "pause / resume the plots (a replay: play / pause)"),
                ("C", "clear the plots and tracks"),
                ("+ / −", "longer / shorter window"),
                ("1 … 5", "devices, sensors, trajectory, orientation, link"),
                ("X Y Z N", "x, y, z, norm curves"),
                ("A", "select every device shown"),
                ("Esc", "clear the selection"),
                ("T", "light / dark theme"),
                ("W", "calibration wizard"),
            ] {
                ui.label(format!("{k}: {what}"));
            }
        });
    });
}

/// `text` (from a library, written for a terminal) with what egui's default fonts cannot draw
/// spelled in ASCII: arrows, norm bars; anything else missing becomes `?`.
pub(crate) fn drawable(ui: &egui::Ui, text: &str) -> String {
    let font = egui::TextStyle::Body.resolve(ui.style());
    ui.ctx().fonts_mut(|f| {
        let mut out = String::with_capacity(text.len());
        for c in text.chars() {
            if c.is_ascii() || f.has_glyph(&font, c) {
                out.push(c);
            } else {
                out.push_str(match c {
                    '\u{2192}' => "->",
                    '\u{2016}' => "|",
                    '\u{2212}' => "-",
                    '\u{207b}' => "^-",
                    '\u{00b9}' => "1",
                    '\u{00b2}' => "^2",
                    _ => "?",
                });
            }
        }
        out
    })
}

/// Keyboard shortcuts (not while a text field has the keyboard).
pub fn keys(app: &mut DashboardApp, ui: &mut egui::Ui) {
    let ctx = ui.ctx().clone();
    if ctx.memory(|m| m.focused().is_some()) {
        return;
    }
    let pressed = |k: Key| ctx.input(|i| i.key_pressed(k) && !i.modifiers.command);
    let s = &mut app.settings;
    if pressed(Key::Space) {
        match &mut app.replay {
            Some(r) => r.toggle_playing(),
            None => app.state.set_paused(!app.state.paused()),
        }
    }
    if pressed(Key::C) {
        app.state.clear_histories();
    }
    let (lo, hi) = (
        *Settings::WINDOW_RANGE_S.start(),
        *Settings::WINDOW_RANGE_S.end(),
    );
    if pressed(Key::Plus) || pressed(Key::Equals) {
        s.window_s = (s.window_s * 2.0).clamp(lo, hi);
    }
    if pressed(Key::Minus) {
        s.window_s = (s.window_s / 2.0).clamp(lo, hi);
    }
    for (k, v) in [
        (Key::Num1, &mut s.show_devices),
        (Key::Num2, &mut s.show_sensors),
        (Key::Num3, &mut s.show_trajectory),
        (Key::Num4, &mut s.show_orientation),
        (Key::Num5, &mut s.show_link),
    ] {
        if pressed(k) {
            *v = !*v;
        }
    }
    for (k, i) in [(Key::X, 0), (Key::Y, 1), (Key::Z, 2), (Key::N, 3)] {
        if pressed(k) {
            s.axes[i] = !s.axes[i];
        }
    }
    if pressed(Key::T) {
        s.dark = !s.dark;
    }
    if pressed(Key::W) && app.replay.is_none() {
        wizard::toggle(app);
    }
    if pressed(Key::A) {
        app.state.select_all_shown();
    }
    if pressed(Key::Escape) {
        app.state.clear_selection();
    }
}

#[cfg(test)]
mod tests {
    /// Every character outside ASCII that the views write is in egui's default fonts (a
    /// missing one is drawn as a box, and egui_kittest refuses it).
    #[test]
    fn every_glyph_the_views_write_is_in_the_default_fonts() {
        let sources = [
            include_str!("mod.rs"),
            include_str!("devices.rs"),
            include_str!("sensors.rs"),
            include_str!("motion.rs"),
            include_str!("link.rs"),
            include_str!("wizard.rs"),
        ];
        let ctx = egui::Context::default();
        let mut out = ctx.run_ui(Default::default(), |_| {});
        out.textures_delta.clear();
        let prop = egui::FontId::proportional(14.0);
        let mono = egui::FontId::monospace(14.0);
        let mut checked = 0;
        for src in sources {
            for line in src.lines().filter(|l| !l.trim_start().starts_with("//")) {
                // Characters inside string literals only.
                for (k, part) in line.split('"').enumerate() {
                    if k % 2 == 0 {
                        continue;
                    }
                    for c in part.chars().filter(|c| !c.is_ascii()) {
                        checked += 1;
                        let ok = ctx.fonts_mut(|f| {
                            f.has_glyph(&prop, c)
                                || (line.to_lowercase().contains("monospace")
                                    && f.has_glyph(&mono, c))
                        });
                        assert!(
                            ok,
                            "{c:?} (U+{:04X}) in {line:?} is in no default font",
                            c as u32
                        );
                    }
                }
            }
        }
        assert!(
            checked > 10,
            "the scan found the views' text ({checked} characters)"
        );
    }
}
