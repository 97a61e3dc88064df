//! Motion: the device's attitude as a 3-D box drawn with the painter, and its live track seen
//! from above with the stance markers and, after a simulated run, the simulation's truth.

use egui::{Color32, Pos2, Stroke, Vec2};
use egui_plot::{Legend, Line, MarkerShape, Plot, PlotPoints, Points};
use nalgebra::{UnitQuaternion, Vector3};

use crate::app::DashboardApp;
use crate::ui::devices::device_color;

/// Most points of a drawn track (thinned evenly beyond: presentation only).
const MAX_DRAWN: usize = 20_000;

/// Draws the orientation (top) and the trajectory (below).
pub fn show(app: &mut DashboardApp, ui: &mut egui::Ui) {
    if app.settings.show_orientation {
        orientation(app, ui);
        ui.separator();
    }
    if app.settings.show_trajectory {
        trajectory(app, ui);
    }
}

fn orientation(app: &DashboardApp, ui: &mut egui::Ui) {
    ui.heading("Orientation");
    let focus = app.state.focus();
    let device = focus.and_then(|i| app.state.device(i));
    let Some(d) = device else {
        ui.weak("No device yet.");
        return;
    };
    let name = format!("{}/{}", d.receiver, d.address);
    let Some(pose) = d.last_pose else {
        ui.weak(format!(
            "{name}: no attitude: it comes from the live tracker (start with --track)."
        ));
        return;
    };
    let q = pose.q_nb;
    let (roll, pitch, yaw) = q.euler_angles();
    let c = q.quaternion().coords; // (x, y, z, w)
    ui.label(format!(
        "{name}: q (w, x, y, z) = ({:+.3}, {:+.3}, {:+.3}, {:+.3})",
        c.w, c.x, c.y, c.z
    ));
    ui.label(format!(
        "roll {:+.1}°, pitch {:+.1}°, yaw {:+.1}° (tracker's, from its start; not magnetic)",
        roll.to_degrees(),
        pitch.to_degrees(),
        yaw.to_degrees()
    ));
    let side = ui.available_width().min(260.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::splat(side), egui::Sense::hover());
    draw_attitude(ui, rect, &q);
}

/// An orthographic camera looking at the navigation frame (z up) from the south-east, above.
fn project(rect: egui::Rect, p: Vector3<f64>) -> Pos2 {
    let (az, el) = (-0.9_f64, 0.45_f64);
    let right = Vector3::new(az.cos(), az.sin(), 0.0);
    let fwd = Vector3::new(-az.sin(), az.cos(), 0.0);
    let up = Vector3::new(0.0, 0.0, 1.0) * el.cos() - fwd * el.sin();
    let scale = f64::from(rect.width()) * 0.28;
    rect.center() + Vec2::new((p.dot(&right) * scale) as f32, (-p.dot(&up) * scale) as f32)
}

fn draw_attitude(ui: &egui::Ui, rect: egui::Rect, q: &UnitQuaternion<f64>) {
    let painter = ui.painter_at(rect);
    let v = ui.visuals();
    painter.rect_filled(rect, 4.0, v.extreme_bg_color);
    let grid = Stroke::new(1.0, v.weak_text_color().gamma_multiply(0.4));
    for k in -2..=2 {
        let o = f64::from(k) * 0.5;
        painter.line_segment(
            [
                project(rect, Vector3::new(o, -1.0, -1.0)),
                project(rect, Vector3::new(o, 1.0, -1.0)),
            ],
            grid,
        );
        painter.line_segment(
            [
                project(rect, Vector3::new(-1.0, o, -1.0)),
                project(rect, Vector3::new(1.0, o, -1.0)),
            ],
            grid,
        );
    }
    // The device: a box 1.6 × 1.0 × 0.4 in its own frame.
    let half = Vector3::new(0.8, 0.5, 0.2);
    let corner = |i: usize| {
        let s = |b: usize| if i & b != 0 { 1.0 } else { -1.0 };
        q * Vector3::new(half.x * s(1), half.y * s(2), half.z * s(4))
    };
    let edge = Stroke::new(1.5, v.text_color());
    for i in 0..8 {
        for b in [1, 2, 4] {
            if i & b == 0 {
                painter.line_segment(
                    [project(rect, corner(i)), project(rect, corner(i | b))],
                    edge,
                );
            }
        }
    }
    // Top face filled faintly so that up and down are told apart.
    let top: Vec<Pos2> = [4, 5, 7, 6]
        .iter()
        .map(|&i| project(rect, corner(i)))
        .collect();
    painter.add(egui::Shape::convex_polygon(
        top,
        v.selection.bg_fill.gamma_multiply(0.5),
        Stroke::NONE,
    ));
    let o = project(rect, Vector3::zeros());
    for (axis, color, name) in [
        (Vector3::x(), Color32::from_rgb(0xe0, 0x4a, 0x4a), "x"),
        (Vector3::y(), Color32::from_rgb(0x4a, 0xb8, 0x4a), "y"),
        (Vector3::z(), Color32::from_rgb(0x4a, 0x80, 0xe8), "z"),
    ] {
        let tip = project(rect, q * (axis * 1.2));
        painter.arrow(o, tip - o, Stroke::new(2.5, color));
        painter.text(
            tip,
            egui::Align2::CENTER_CENTER,
            name,
            egui::FontId::proportional(13.0),
            color,
        );
    }
    painter.text(
        rect.left_bottom() + Vec2::new(6.0, -6.0),
        egui::Align2::LEFT_BOTTOM,
        "navigation frame, z up",
        egui::FontId::proportional(11.0),
        v.weak_text_color(),
    );
}

fn thinned(points: impl ExactSizeIterator<Item = [f64; 2]>) -> Vec<[f64; 2]> {
    let step = points.len().div_ceil(MAX_DRAWN).max(1);
    points.step_by(step).collect()
}

fn trajectory(app: &DashboardApp, ui: &mut egui::Ui) {
    ui.heading("Trajectory");
    let plotted = app.state.plotted();
    let tracking = app.state.devices().iter().any(|d| d.tracking);
    if !tracking {
        ui.weak("Tracking is off: start with --track for the live ZUPT track.");
        return;
    }
    let mut summary = Vec::new();
    let mut lines = Vec::new();
    let mut steps = Vec::new();
    for (n, &i) in plotted.iter().enumerate() {
        let (Some(d), Some(h)) = (app.state.device(i), app.state.history(i)) else {
            continue;
        };
        let name = format!("{}/{}", d.receiver, d.address);
        summary.push(format!(
            "{name}: path {:.1} m, {} steps",
            h.path_xy_m,
            h.steps.len()
        ));
        let color = device_color(n);
        let pts = thinned(h.track.iter().map(|p| [p.x, p.y]));
        lines.push(Line::new(name.clone(), PlotPoints::new(pts)).color(color));
        let st: Vec<[f64; 2]> = h.steps.iter().map(|p| [p.x, p.y]).collect();
        steps.push(
            Points::new(format!("{name} stance"), PlotPoints::new(st))
                .shape(MarkerShape::Circle)
                .radius(2.0)
                .color(color.gamma_multiply(0.7)),
        );
        if let Some(last) = h.track.last() {
            steps.push(
                Points::new(
                    format!("{name} now"),
                    PlotPoints::new(vec![[last.x, last.y]]),
                )
                .shape(MarkerShape::Diamond)
                .radius(5.0)
                .color(color),
            );
        }
    }
    let reference = app.reference(&plotted);
    for s in &summary {
        ui.label(s);
    }
    match &reference {
        Some(_) => ui.weak("dashed: the simulation's truth (given at the end of the run)"),
        None if app.live.as_ref().is_some_and(|l| l.running()) => ui.weak(
            "reference: the tap gives none live; a simulation's truth is shown when its run ends",
        ),
        None => ui.weak("reference: none for this source"),
    };
    Plot::new("trajectory")
        .data_aspect(1.0)
        .x_axis_label("east, m")
        .y_axis_label("north, m")
        .legend(Legend::default())
        .show(ui, move |p| {
            if let Some(r) = reference {
                p.line(
                    Line::new("truth", PlotPoints::new(r))
                        .style(egui_plot::LineStyle::dashed_loose())
                        .color(Color32::GRAY),
                );
            }
            for l in lines {
                p.line(l);
            }
            for s in steps {
                p.points(s);
            }
        });
}

impl DashboardApp {
    /// The simulation's true path of the first plotted device that has one (known once its
    /// run has ended), thinned for drawing.
    fn reference(&self, plotted: &[u32]) -> Option<Vec<[f64; 2]>> {
        let live = self.live.as_ref()?;
        let summary = live.summary.as_ref()?;
        let sim_labels: Vec<&String> = live
            .sources
            .iter()
            .filter(|s| s.starts_with("sim:"))
            .collect();
        plotted.iter().find_map(|&i| {
            let d = self.state.device(i)?;
            let k = sim_labels.iter().position(|l| **l == *d.stream_label)?;
            let truth = &summary.sims.get(k)?.truth;
            (!truth.is_empty()).then(|| thinned(truth.iter().map(|p| [p.pos.x, p.pos.y])))
        })
    }
}
