//! The sensor plots of the selected devices: accelerometer, gyroscope, magnetometer and
//! temperature over a sliding window, each curve min/max-decimated to the plot's width.

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints};

use crate::app::DashboardApp;
use crate::decimate::{Columns, Incremental, min_max};
use crate::history::DeviceHistory;
use crate::ui::devices::device_color;

const AXES: [&str; 4] = ["x", "y", "z", "|·|"];
const SENSORS: [(&str, &str); 4] = [
    ("Accelerometer", "m/s²"),
    ("Gyroscope", "rad/s"),
    ("Magnetometer", "µT"),
    ("Temperature", "°C"),
];

/// Decimated curves of one device: per sensor, per channel.
struct Curves {
    device: u32,
    /// accel x y z n, gyro x y z n.
    imu: [Vec<[f64; 2]>; 8],
    /// mag x y z n, temp mcu, temp gyro.
    aux: [Vec<[f64; 2]>; 6],
}

/// Draws the plots.
pub fn show(app: &mut DashboardApp, ui: &mut egui::Ui) {
    let plotted = app.state.plotted();
    ui.horizontal_wrapped(|ui| {
        ui.heading("Sensors");
        let s = &mut app.settings;
        for (k, name) in AXES.iter().enumerate() {
            ui.toggle_value(&mut s.axes[k], *name)
                .on_hover_text(format!("{name} curves ({})", ["X", "Y", "Z", "N"][k]));
        }
        ui.separator();
        for (k, (name, _)) in SENSORS.iter().enumerate() {
            ui.checkbox(&mut s.sensors[k], *name);
        }
        ui.separator();
        if app.state.paused() {
            ui.label(
                egui::RichText::new("PAUSED: drag and zoom freely")
                    .color(ui.visuals().warn_fg_color),
            );
        }
    });
    let Some(newest) = app.state.newest_t() else {
        ui.weak(if plotted.is_empty() {
            "No device yet."
        } else {
            "No samples yet."
        });
        return;
    };
    let names: Vec<String> = plotted
        .iter()
        .map(|&i| {
            app.state.device(i).map_or_else(
                || format!("#{i}"),
                |d| format!("{}/{}", d.receiver, d.address),
            )
        })
        .collect();
    let missing: Vec<&str> = plotted
        .iter()
        .zip(&names)
        .filter(|(i, _)| app.state.history(**i).is_none())
        .map(|(_, n)| n.as_str())
        .collect();
    ui.weak(format!(
        "{} · raw samples are not offered by the tap: {}",
        names.join(", "),
        if app.state.devices().iter().any(|d| d.calibrated) {
            "curves are calibrated"
        } else {
            "curves at the nominal datasheet scale (no --calibration)"
        }
    ));
    if !missing.is_empty() {
        ui.label(
            egui::RichText::new(format!(
                "no history for {} (at most {} devices are plotted at once)",
                missing.join(", "),
                crate::state::MAX_HISTORIES
            ))
            .color(ui.visuals().warn_fg_color),
        );
    }
    let window = app.settings.window_s;
    // Columns of one pixel for up to four overlaid devices; beyond, 2–4 pixels wide (every
    // extreme is still drawn; a pixel each is more than an overlay of 16 curves can show, and
    // drawing them was most of the frame).
    let px_per_column = plotted.len().div_ceil(4).clamp(1, 4);
    let width = (ui.available_width().max(50.0) as usize / px_per_column).max(10);
    let cols = Columns {
        t0: newest - window,
        t1: newest + 1e-9,
        count: width,
        origin: newest,
    };
    let dt = window / width as f64;
    app.imu_curves.retain(|d, _| plotted.contains(d));
    let mut curves: Vec<Curves> = Vec::with_capacity(plotted.len());
    for &i in &plotted {
        let Some(h) = app.state.history(i) else {
            continue;
        };
        let inc = app.imu_curves.entry(i).or_default();
        curves.push(decimate(i, h, cols, dt, inc));
    }
    let shown: Vec<usize> = (0..4).filter(|&k| app.settings.sensors[k]).collect();
    if shown.is_empty() {
        ui.weak("Every plot is off.");
        return;
    }
    let spacing = ui.spacing().item_spacing.y;
    let height =
        ((ui.available_height() - spacing * shown.len() as f32) / shown.len() as f32).max(60.0);
    let paused = app.state.paused();
    let axes = app.settings.axes;
    let multi = curves.len() > 1;
    let link = egui::Id::unique("sensor-x");
    for k in shown {
        let (name, unit) = SENSORS[k];
        let mut lines = Vec::new();
        for (n, c) in curves.iter_mut().enumerate() {
            let label = &names[plotted.iter().position(|&d| d == c.device).unwrap_or(0)];
            let take = |v: &mut Vec<[f64; 2]>| std::mem::take(v);
            let series: Vec<(usize, Vec<[f64; 2]>)> = match k {
                0 | 1 => (0..4).map(|a| (a, take(&mut c.imu[4 * k + a]))).collect(),
                2 => (0..4).map(|a| (a, take(&mut c.aux[a]))).collect(),
                _ => vec![(0, take(&mut c.aux[4])), (1, take(&mut c.aux[5]))],
            };
            for (a, pts) in series {
                if k < 3 && !axes[a] {
                    continue;
                }
                let axis = if k == 3 {
                    ["MCU", "gyro die"][a]
                } else {
                    AXES[a]
                };
                let line_name = if multi {
                    format!("{label} {axis}")
                } else {
                    axis.to_string()
                };
                let color = curve_color(ui, multi, n, a);
                lines.push(
                    Line::new(line_name, PlotPoints::new(pts))
                        .color(color)
                        .width(if a == 3 { 1.8 } else { 1.2 }),
                );
            }
        }
        let mut plot = Plot::new(("sensor", k))
            .height(height)
            .y_axis_label(unit)
            .link_axis(link, [true, false])
            .link_cursor(link, [true, false])
            .allow_zoom(paused)
            .allow_drag(paused)
            .allow_scroll(paused)
            .y_axis_min_width(36.0);
        if k == shown_last(&app.settings.sensors) {
            plot = plot.x_axis_label("time, s (0 = newest sample)");
        }
        if curves.len() <= 4 {
            plot = plot.legend(Legend::default());
        }
        ui.label(egui::RichText::new(format!("{name}, {unit}")).small());
        plot.show(ui, move |p| {
            if !paused {
                p.set_plot_bounds_x(-window..=0.0);
                p.set_auto_bounds([false, true]);
            }
            for l in lines {
                p.line(l);
            }
        });
    }
}

fn shown_last(sensors: &[bool; 4]) -> usize {
    (0..4).rev().find(|&k| sensors[k]).unwrap_or(0)
}

fn curve_color(ui: &egui::Ui, multi: bool, device: usize, axis: usize) -> Color32 {
    if multi {
        let c = device_color(device);
        let f = [1.0, 0.78, 0.56, 1.0][axis];
        let s = |v: u8| (f32::from(v) * f) as u8;
        return Color32::from_rgb(s(c.r()), s(c.g()), s(c.b()));
    }
    match axis {
        0 => Color32::from_rgb(0xe0, 0x4a, 0x4a),
        1 => Color32::from_rgb(0x4a, 0xb8, 0x4a),
        2 => Color32::from_rgb(0x4a, 0x80, 0xe8),
        _ => ui.visuals().text_color(),
    }
}

fn norm(v: [f32; 3]) -> f64 {
    let [x, y, z] = v.map(f64::from);
    (x * x + y * y + z * z).sqrt()
}

/// The eight IMU curves from the columns kept between frames (only the samples since the last
/// frame are read), one pass over the readings for the six others.
fn decimate(
    device: u32,
    h: &DeviceHistory,
    cols: Columns,
    dt: f64,
    inc: &mut Incremental<8>,
) -> Curves {
    let mut imu: [Vec<[f64; 2]>; 8] = Default::default();
    let mut aux: [Vec<[f64; 2]>; 6] = Default::default();
    let f = |v: [f32; 3]| v.map(f64::from);
    inc.update(dt, h.epoch(), cols.t0, |from| {
        h.imu.since(from).map(|p| {
            let [ax, ay, az] = f(p.accel);
            let [gx, gy, gz] = f(p.gyro);
            (p.t, [ax, ay, az, norm(p.accel), gx, gy, gz, norm(p.gyro)])
        })
    });
    inc.output(cols.t0, cols.origin, &mut imu);
    min_max(
        h.aux.since(cols.t0).map(|p| {
            let [mx, my, mz] = f(p.mag_ut);
            (
                p.t,
                [
                    mx,
                    my,
                    mz,
                    norm(p.mag_ut),
                    f64::from(p.temp_mcu_c),
                    f64::from(p.temp_gyro_c),
                ],
            )
        }),
        cols,
        &mut aux,
    );
    Curves { device, imu, aux }
}
