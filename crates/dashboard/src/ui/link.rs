//! The link and the recording: loss and CRC rejections over time, the tap's own counters, the
//! sources and their notices, the recording's file and (at the end) what it wrote.

use std::time::Instant;

use egui::RichText;
use egui_plot::{Legend, Line, Plot, PlotPoints};

use crate::app::DashboardApp;
use crate::state::{LinkPoint, is_disconnect};

/// Draws the view.
pub fn show(app: &mut DashboardApp, ui: &mut egui::Ui, now: Instant) {
    ui.columns(3, |cols| {
        rates(app, &mut cols[0]);
        counters(app, &mut cols[1], now);
        sources(app, &mut cols[2]);
    });
}

/// Per second between consecutive link points, with its time relative to the newest.
fn per_second(points: &[LinkPoint], f: impl Fn(&LinkPoint) -> u64) -> Vec<[f64; 2]> {
    let newest = points.last().map_or(0.0, |p| p.t);
    points
        .windows(2)
        .filter(|w| w[1].t > w[0].t)
        .map(|w| {
            let d = f(&w[1]).saturating_sub(f(&w[0])) as f64;
            [w[1].t - newest, d / (w[1].t - w[0].t)]
        })
        .collect()
}

fn rates(app: &DashboardApp, ui: &mut egui::Ui) {
    ui.strong("Link over the last minutes");
    let window = 120.0;
    let newest = app.state.link.last().map_or(0.0, |p| p.t);
    let pts: Vec<LinkPoint> = app.state.link.since(newest - window).copied().collect();
    let lost = per_second(&pts, |p| p.lost);
    let crc = per_second(&pts, |p| p.crc_rejected);
    let tap = per_second(&pts, |p| p.tap_lost);
    Plot::new("link-rates")
        .legend(Legend::default())
        .x_axis_label("time, s (0 = last update)")
        .y_axis_label("per s")
        .allow_zoom(false)
        .allow_drag(false)
        .allow_scroll(false)
        .include_y(0.0)
        .show(ui, move |p| {
            p.line(Line::new("packets lost", PlotPoints::new(lost)));
            p.line(Line::new("CRC rejected", PlotPoints::new(crc)));
            p.line(Line::new(
                "tap updates lost (this window)",
                PlotPoints::new(tap),
            ));
        });
}

fn counters(app: &mut DashboardApp, ui: &mut egui::Ui, now: Instant) {
    let warn = ui.visuals().warn_fg_color;
    let line = |ui: &mut egui::Ui, text: String, bad: bool| {
        if bad {
            ui.label(RichText::new(text).color(warn));
        } else {
            ui.label(text);
        }
    };
    ui.strong("Totals");
    if let Some(p) = app.state.link.last() {
        let pct = if p.packets + p.lost > 0 {
            p.lost as f64 * 100.0 / (p.packets + p.lost) as f64
        } else {
            0.0
        };
        line(
            ui,
            format!(
                "packets {} accepted, {} lost ({pct:.2} %), {} CRC-rejected",
                p.packets, p.lost, p.crc_rejected
            ),
            false,
        );
        line(
            ui,
            format!(
                "tap: {} updates received, {} lost by this window, {} samples cut (per-device bound)",
                app.state.updates,
                app.state.tap_lost(),
                p.samples_cut
            ),
            app.state.tap_lost() > 0,
        );
    } else {
        ui.weak("no update yet");
    }
    ui.add_space(4.0);
    ui.strong("Recording");
    let Some(live) = &mut app.live else {
        ui.weak("no daemon");
        return;
    };
    match live.record.clone() {
        None => {
            ui.weak("not recording (start with --record FILE.mcap)");
        }
        Some(path) => {
            let size = live.record_size(now);
            ui.label(format!(
                "{}{}",
                path.display(),
                size.map_or(String::new(), |s| format!(
                    ", {:.1} MB on disk",
                    s as f64 / 1e6
                ))
            ));
        }
    }
    match live.summary.as_ref().and_then(|s| s.recording.as_ref()) {
        Some(r) => {
            match &r.failure {
                Some(e) => line(ui, format!("STOPPED EARLY: {e}"), true),
                None => line(ui, format!("{} messages written", r.messages), false),
            }
            line(
                ui,
                format!(
                    "backlog peak {} messages ({:.0} % of the queue), {} dropped",
                    r.peak_backlog,
                    r.peak_backlog as f64 * 100.0 / r.queue_room.max(1) as f64,
                    r.dropped
                ),
                r.dropped > 0,
            );
        }
        None if live.record.is_some() => {
            ui.weak("messages, backlog and drops: the daemon reports them when the run ends (the tap does not carry them live)");
        }
        None => {}
    }
    if let Some(s) = &live.summary {
        line(
            ui,
            format!(
                "run ended: {} samples, {} bytes dropped at the input queue",
                s.samples(),
                s.dropped_bytes
            ),
            s.dropped_bytes > 0,
        );
    }
    if let Some(e) = &live.error {
        line(ui, format!("run failed: {e}"), true);
    }
}

fn sources(app: &DashboardApp, ui: &mut egui::Ui) {
    let warn = ui.visuals().warn_fg_color;
    ui.strong("Sources and notices");
    if let Some(live) = &app.live {
        for s in &live.sources {
            // A notice names its source by the part after the kind (path, address).
            let addr = s.split_once(':').map_or(s.as_str(), |(_, a)| a);
            let addr = addr.split(',').next().unwrap_or(addr);
            let related: Vec<_> = app
                .state
                .notices
                .iter()
                .filter(|n| n.text.contains(addr))
                .collect();
            let drops = related.iter().filter(|n| is_disconnect(&n.text)).count();
            let devices = app
                .state
                .devices()
                .iter()
                .filter(|d| d.stream_label.contains(addr))
                .count();
            let last_bad = related.last().filter(|n| is_disconnect(&n.text));
            let text = format!(
                "{s}: {devices} devices{}",
                if drops > 0 {
                    format!(", {drops} disconnects/retries")
                } else {
                    String::new()
                }
            );
            match last_bad {
                Some(n) => {
                    ui.label(RichText::new(format!("! {text}: {}", n.text)).color(warn));
                }
                None => {
                    ui.label(text);
                }
            }
        }
        if live.notices_dropped() > 0 {
            ui.label(
                RichText::new(format!(
                    "{} notices not shown (too many)",
                    live.notices_dropped()
                ))
                .color(warn),
            );
        }
    }
    egui::ScrollArea::vertical()
        .id_salt("notices")
        .stick_to_bottom(true)
        .show(ui, |ui| {
            if app.state.notices.is_empty() {
                ui.weak("no notices");
            }
            for n in app.state.notices.iter() {
                let t = format!("{:7.1} s  {}", n.at_s, n.text);
                if is_disconnect(&n.text) {
                    ui.label(RichText::new(t).color(warn).monospace());
                } else {
                    ui.label(RichText::new(t).monospace());
                }
            }
        });
}
