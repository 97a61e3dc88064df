//! The calibration wizard's window: what to do, which poses are captured, which parameters are
//! still undetermined, the residual as it falls, and the write.

use egui::RichText;
use egui_plot::{Line, Plot, PlotPoints};

use crate::app::DashboardApp;
use crate::wizard::{Step, Wizard};

/// The calibration file the wizard offers to write, relative to the working directory.
pub const DEFAULT_OUT: &str = "calibration.toml";

/// Opens the wizard on the focused device (or closes it).
pub fn toggle(app: &mut DashboardApp) {
    if app.wizard.take().is_some() {
        return;
    }
    let Some(i) = app.state.focus() else {
        return;
    };
    let Some(d) = app.state.device(i) else {
        return;
    };
    app.wizard = Some(Wizard::new(
        i,
        format!("{}/{}", d.receiver, d.address),
        d.sample_rate_hz,
        DEFAULT_OUT.into(),
    ));
}

/// Draws the wizard's window, if open.
pub fn show(app: &mut DashboardApp, ui: &mut egui::Ui) {
    let Some(w) = &mut app.wizard else {
        return;
    };
    let mut open = true;
    egui::Window::new("Calibration wizard")
        .open(&mut open)
        .default_width(460.0)
        .default_pos([420.0, 120.0])
        .show(ui.ctx(), |ui| body(w, ui));
    if !open {
        app.wizard = None;
    }
}

fn body(w: &mut Wizard, ui: &mut egui::Ui) {
    ui.label(format!("Device {} at {:.0} Hz", w.device_name, w.rate_hz));
    if w.calibrated_live {
        ui.colored_label(
            ui.visuals().error_fg_color,
            "This device is calibrated live: run without --calibration to calibrate it.",
        );
    }
    ui.horizontal(|ui| {
        ui.selectable_value(&mut w.step, Step::Accel, "1 Accelerometer");
        ui.selectable_value(&mut w.step, Step::Mag, "2 Magnetometer");
    });
    ui.horizontal(|ui| {
        let label = ui.label("calibration file");
        let mut text = w.out.display().to_string();
        if ui
            .text_edit_singleline(&mut text)
            .labelled_by(label.id)
            .changed()
        {
            w.out = text.into();
        }
    });
    ui.separator();
    let step = w.step;
    ui.horizontal(|ui| {
        if w.capturing {
            if ui.button("Stop capture").clicked() {
                w.capturing = false;
                if step == Step::Accel {
                    w.analyse_accel();
                }
            }
        } else if ui.button("Start capture").clicked() {
            w.start(step);
        }
        if ui.button("Reset").clicked() {
            w.reset(step);
        }
    });
    if w.updates_lost > 0 || w.samples_cut > 0 {
        ui.colored_label(
            ui.visuals().warn_fg_color,
            format!(
                "{} tap updates lost and {} samples cut while capturing: the capture has gaps",
                w.updates_lost, w.samples_cut
            ),
        );
    }
    match step {
        Step::Accel => accel(w, ui),
        Step::Mag => mag(w, ui),
    }
    ui.separator();
    match &w.result {
        Some(Ok(r)) => {
            ui.label(RichText::new(format!("wrote {}", r.path.display())).strong());
            ui.label(super::drawable(ui, &r.summary));
            for n in &r.warnings {
                ui.colored_label(ui.visuals().warn_fg_color, super::drawable(ui, n));
            }
        }
        Some(Err(e)) => {
            let text = super::drawable(ui, &format!("not written: {e}"));
            ui.colored_label(ui.visuals().error_fg_color, text);
        }
        None => {}
    }
}

fn accel(w: &mut Wizard, ui: &mut egui::Ui) {
    ui.label(
        "Hold the device still in one orientation for about 10 s, move it to the next, and so \
         on: the six faces, then edges on a 45-degree block, 12 poses or more.",
    );
    let p = w.accel_progress.clone();
    let need = Wizard::poses_needed();
    ui.label(format!(
        "{:.0} s collected, {} static poses captured (the fit needs {need})",
        w.collected_s(),
        p.poses.len()
    ));
    egui::Grid::new("poses").striped(true).show(ui, |ui| {
        ui.strong("pose");
        ui.strong("up in the sensor frame (x, y, z)");
        ui.strong("|a| m/s^2");
        ui.strong("s");
        ui.end_row();
        for (k, pose) in p.poses.iter().enumerate() {
            let [x, y, z] = pose.up();
            let [ax, ay, az] = pose.mean_mps2;
            ui.label(format!("{}", k + 1));
            ui.monospace(format!("{x:+.2} {y:+.2} {z:+.2}"));
            ui.monospace(format!("{:.3}", (ax * ax + ay * ay + az * az).sqrt()));
            ui.label(format!("{:.1}", pose.duration_s));
            ui.end_row();
        }
    });
    if let Some(n) = &p.note {
        ui.weak(super::drawable(ui, n));
    }
    if !p.poses.is_empty() && p.note.is_none() {
        if p.unobservable.is_empty() {
            ui.label("every parameter is determined by the poses so far");
        } else {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                super::drawable(
                    ui,
                    &format!("still undetermined: {}", p.unobservable.join(", ")),
                ),
            );
        }
        if !p.poorly_determined.is_empty() {
            let text = format!("poorly determined: {}", p.poorly_determined.join(", "));
            ui.label(super::drawable(ui, &text));
        }
    }
    if let (Some(b), Some(a)) = (p.rms_before_mps2, p.rms_after_mps2) {
        ui.label(format!(
            "norm residual RMS: {b:.4} m/s^2 nominal, {a:.5} m/s^2 fitted"
        ));
    }
    if w.residual_history.len() > 1 {
        Plot::new("wizard residual")
            .height(110.0)
            .x_axis_label("collected s")
            .y_axis_label("RMS m/s^2")
            .allow_scroll(false)
            .show(ui, |plot| {
                plot.line(Line::new(
                    "residual",
                    PlotPoints::from(w.residual_history.clone()),
                ));
            });
    }
    let ready = p.poses.len() >= need;
    if ui
        .add_enabled(ready, egui::Button::new("Fit and write accelerometer"))
        .clicked()
    {
        w.capturing = false;
        w.result = Some(w.fit_and_write(Step::Accel).map_err(|e| format!("{e:#}")));
    }
}

fn mag(w: &mut Wizard, ui: &mut egui::Ui) {
    ui.label(
        "Turn the device slowly about all three axes, away from iron, until the readings cover \
         every direction (a minute or two).",
    );
    ui.label(format!("{} magnetometer readings", w.mag_readings()));
    if let Some((before, after)) = w.mag_spread {
        ui.label(format!(
            "field norm residual (RMS of |M|/F - 1): {:.2} % nominal, {:.2} % fitted",
            100.0 * before,
            100.0 * after
        ));
    }
    if ui
        .add_enabled(
            w.mag_readings() >= 10,
            egui::Button::new("Fit and write magnetometer"),
        )
        .clicked()
    {
        w.capturing = false;
        w.result = Some(w.fit_and_write(Step::Mag).map_err(|e| format!("{e:#}")));
    }
}
