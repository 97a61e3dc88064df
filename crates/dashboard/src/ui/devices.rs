//! The devices table: every device, sortable, filterable, virtualised (only the rows on screen
//! are built, so a thousand rows cost what thirty do).

use std::time::Instant;

use egui::{Color32, RichText};
use egui_extras::{Column, TableBuilder};

use crate::app::DashboardApp;
use crate::state::{SortKey, lost_pct};

const ROW_HEIGHT: f32 = 18.0;
/// Ascending, descending: drawn in the monospace font (the proportional one has no arrows).
const MONOSPACE_ARROWS: [&str; 2] = ["▲", "▼"];

const COLUMNS: [(&str, SortKey, &str); 13] = [
    ("Device", SortKey::Device, "receiver/address"),
    (
        "Source",
        SortKey::Source,
        "where the receiver's bytes come from",
    ),
    ("Rate Hz", SortKey::Rate, "sample rate in use"),
    (
        "Pkt/s",
        SortKey::PacketsPerS,
        "radio packets accepted per second",
    ),
    (
        "Lost %",
        SortKey::LostPct,
        "packets missing from the sequence numbers",
    ),
    (
        "CRC rej",
        SortKey::CrcRejected,
        "packets the receiver rejected for a bad CRC (all its devices)",
    ),
    (
        "RSSI dBm",
        SortKey::Rssi,
        "signal strength of the last packet",
    ),
    (
        "LQI",
        SortKey::Lqi,
        "link quality of the last packet (0–127, lower is better)",
    ),
    ("Temp °C", SortKey::Temperature, "CC430 diode temperature"),
    (
        "Drift ppm",
        SortKey::Drift,
        "device clock against the receiver's (positive: device fast)",
    ),
    (
        "Cal",
        SortKey::Calibrated,
        "samples calibrated (--calibration)",
    ),
    ("Track", SortKey::Tracking, "ZUPT tracker running (--track)"),
    (
        "Last seen",
        SortKey::LastSeen,
        "time since its last new packet; stale after 1 s",
    ),
];

/// Draws the table.
pub fn show(app: &mut DashboardApp, ui: &mut egui::Ui, now: Instant) {
    ui.horizontal(|ui| {
        ui.heading("Devices");
        let edit = egui::TextEdit::singleline(&mut app.filter_text)
            .hint_text("filter: receiver/address, source")
            .desired_width(200.0);
        if ui.add(edit).changed() {
            app.state.set_filter(&app.filter_text);
        }
        if ui.button("Select all").on_hover_text("A").clicked() {
            app.state.select_all_shown();
        }
        if ui.button("Select none").on_hover_text("Esc").clicked() {
            app.state.clear_selection();
        }
    });
    let total = app.state.devices().len();
    let shown = app.state.rows().len();
    let selected = app.state.selected().len();
    ui.weak(format!(
        "{shown} of {total} shown, {selected} selected (click; Ctrl-click adds)"
    ));
    if total == 0 {
        ui.label(waiting_text(app));
        return;
    }
    let sort = app.state.sort();
    let mut clicked_sort = None;
    let mut clicked_row = None;
    let rows = app.state.rows().to_vec();
    let command = ui.input(|i| i.modifiers.command);
    let warn = ui.visuals().warn_fg_color;
    let weak = ui.visuals().weak_text_color();
    let state = &app.state;
    let mut table = TableBuilder::new(ui)
        .striped(true)
        .resizable(true)
        .sense(egui::Sense::click())
        .cell_layout(egui::Layout::left_to_right(egui::Align::Center))
        .column(Column::auto().at_least(52.0))
        .column(Column::initial(110.0).at_least(40.0).clip(true));
    for _ in 2..COLUMNS.len() {
        table = table.column(Column::auto().at_least(34.0));
    }
    table
        .header(20.0, |mut header| {
            for (name, key, help) in COLUMNS {
                header.col(|ui| {
                    if ui
                        .selectable_label(sort.key == key, name)
                        .on_hover_text(help)
                        .clicked()
                    {
                        clicked_sort = Some(key);
                    }
                    if sort.key == key {
                        let arrow = MONOSPACE_ARROWS[usize::from(sort.descending)];
                        ui.label(RichText::new(arrow).monospace());
                    }
                });
            }
        })
        .body(|body| {
            body.rows(ROW_HEIGHT, rows.len(), |mut row| {
                let i = rows[row.index()];
                let Some(d) = state.device(i) else {
                    return;
                };
                row.set_selected(state.selected().contains(&i));
                let silent = state.silent_for(i, now);
                let stale = state.is_stale(i, now);
                let color = if stale { Some(weak) } else { None };
                let cell = |row: &mut egui_extras::TableRow<'_, '_>, text: String| {
                    row.col(|ui| {
                        let mut t = RichText::new(text);
                        if let Some(c) = color {
                            t = t.color(c);
                        }
                        ui.add(egui::Label::new(t).selectable(false).truncate());
                    });
                };
                cell(&mut row, format!("{}/{}", d.receiver, d.address));
                cell(&mut row, d.stream_label.to_string());
                cell(&mut row, format!("{:.0}", d.sample_rate_hz));
                cell(&mut row, opt(d.packets_per_s, 0));
                cell(&mut row, opt(lost_pct(d), 2));
                cell(
                    &mut row,
                    d.receiver_crc_rejected
                        .map_or("–".into(), |c| c.to_string()),
                );
                cell(&mut row, opt(d.rssi_dbm, 0));
                cell(&mut row, d.lqi.map_or("–".into(), |l| l.to_string()));
                cell(&mut row, opt(d.temp_mcu_c, 1));
                cell(&mut row, opt(d.drift_ppm, 1));
                cell(&mut row, yes_no(d.calibrated));
                cell(&mut row, yes_no(d.tracking));
                row.col(|ui| {
                    let s = silent.map_or(0.0, |s| s.as_secs_f64());
                    let label = if stale {
                        RichText::new(format!("STALE {s:.1} s")).color(warn)
                    } else {
                        RichText::new(format!("{s:.1} s ago"))
                    };
                    ui.add(egui::Label::new(label).selectable(false));
                });
                if row.response().clicked() {
                    clicked_row = Some(i);
                }
            });
        });
    if let Some(key) = clicked_sort {
        app.state.sort_by(key);
    }
    if let Some(i) = clicked_row {
        if command {
            app.state.toggle_selected(i);
        } else {
            app.state.select_only(i);
        }
    }
}

fn waiting_text(app: &DashboardApp) -> String {
    match &app.live {
        Some(l) if l.error.is_some() => {
            format!("The run failed: {}", l.error.as_deref().unwrap_or_default())
        }
        Some(l) if !l.running() => "The run ended before any device was heard.".into(),
        Some(l) => format!("Waiting for the first device on {} …", l.sources.join(", ")),
        None => "No device yet.".into(),
    }
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "–".into(), |x| format!("{x:.decimals$}"))
}

fn yes_no(b: bool) -> String {
    if b { "yes" } else { "no" }.into()
}

/// A distinct colour per device (index in the selection), for plots that overlay devices.
pub fn device_color(k: usize) -> Color32 {
    const PALETTE: [Color32; 8] = [
        Color32::from_rgb(0x4e, 0x9a, 0xf1),
        Color32::from_rgb(0xf1, 0x8f, 0x3b),
        Color32::from_rgb(0x5c, 0xc8, 0x6a),
        Color32::from_rgb(0xe0, 0x5a, 0x6a),
        Color32::from_rgb(0xb0, 0x7a, 0xe0),
        Color32::from_rgb(0xd4, 0xc0, 0x4a),
        Color32::from_rgb(0x4a, 0xc8, 0xc8),
        Color32::from_rgb(0xc8, 0x7a, 0xa8),
    ];
    PALETTE[k % PALETTE.len()]
}
