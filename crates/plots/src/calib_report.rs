//! Calibration report figures: per-pose errors before/after (paper Fig. 15), gyro
//! errors before/after (Figs. 17–18), raw vs calibrated magnetometer clouds and norms (Figs. 19–20),
//! bias against temperature with the spline (Fig. 11).

use std::path::Path;

use anyhow::Result;
use offline::calibrate::Report;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figure::{Figure, de, save};

/// Draws the report `r` to `path` (PNG or SVG by extension).
pub fn save_report(path: &Path, r: &Report) -> Result<()> {
    save(r, path, (1400, 700))
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-12 + hi.abs() * 1e-6);
    (lo - pad, hi + pad)
}

/// A named, coloured point set.
type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

/// One panel of points (index or x, y) with a title.
fn points<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    xdesc: &str,
    ydesc: &str,
    series: &[Series],
    lines: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (x0, x1) = range(series.iter().flat_map(|s| s.2.iter().map(|p| p.0)));
    let (y0, y1) = range(series.iter().flat_map(|s| s.2.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc(xdesc)
        .y_desc(ydesc)
        .label_style(("sans-serif", 15))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(de)?;
    for (name, colour, pts) in series {
        let c = *colour;
        if lines {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(de)?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        } else {
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 3, c.filled())))
                .map_err(de)?
                .label(*name)
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(de)?;
    Ok(())
}

fn tick(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.1e}")
    } else {
        format!("{v:.3}")
    }
}

fn indexed(v: &[f64], scale: f64) -> Vec<(f64, f64)> {
    v.iter()
        .enumerate()
        .map(|(i, y)| ((i + 1) as f64, y * scale))
        .collect()
}

const BEFORE: RGBColor = RGBColor(200, 60, 40);
const AFTER: RGBColor = RGBColor(30, 90, 200);
const AXES: [RGBColor; 3] = [
    RGBColor(200, 40, 40),
    RGBColor(30, 140, 40),
    RGBColor(30, 60, 200),
];

impl Figure for Report {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Report::Accel { before, after } => {
                let p = root.split_evenly((1, 2));
                points(
                    &p[0],
                    "Accelerometer: ‖A‖ − g per pose, uncalibrated",
                    "static pose",
                    "m/s²",
                    &[("before", BEFORE, indexed(before, 1.0))],
                    false,
                )?;
                points(
                    &p[1],
                    "calibrated",
                    "static pose",
                    "m/s²",
                    &[("after", AFTER, indexed(after, 1.0))],
                    false,
                )?;
            }
            Report::GyroTable {
                reference,
                before,
                after,
            } => {
                let xy = |v: &[f64]| -> Vec<(f64, f64)> {
                    reference
                        .iter()
                        .zip(v)
                        .map(|(r, e)| (r.to_degrees(), e.to_degrees()))
                        .collect()
                };
                let p = root.split_evenly((1, 2));
                points(
                    &p[0],
                    "Gyroscope error per table segment, uncalibrated",
                    "|ω_ref| (°/s)",
                    "error (°/s)",
                    &[("before", BEFORE, xy(before))],
                    false,
                )?;
                points(
                    &p[1],
                    "calibrated",
                    "|ω_ref| (°/s)",
                    "error (°/s)",
                    &[("after", AFTER, xy(after))],
                    false,
                )?;
            }
            Report::GyroTransitions { before, after } => {
                let p = root.split_evenly((1, 2));
                let d = 180.0 / std::f64::consts::PI;
                points(
                    &p[0],
                    "Gravity-direction error per transition, uncalibrated",
                    "transition",
                    "error (°)",
                    &[("before", BEFORE, indexed(before, d))],
                    false,
                )?;
                points(
                    &p[1],
                    "calibrated",
                    "transition",
                    "error (°)",
                    &[("after", AFTER, indexed(after, d))],
                    false,
                )?;
            }
            Report::Mag { raw, calibrated } => {
                let p = root.split_evenly((1, 3));
                let proj = |v: &[[f64; 3]], a: usize, b: usize| -> Vec<(f64, f64)> {
                    v.iter().map(|s| (s[a], s[b])).collect()
                };
                points(
                    &p[0],
                    "Magnetometer raw (x–y, x–z)",
                    "x",
                    "y / z",
                    &[
                        ("x–y", BEFORE, proj(raw, 0, 1)),
                        ("x–z", RGBColor(230, 150, 30), proj(raw, 0, 2)),
                    ],
                    false,
                )?;
                points(
                    &p[1],
                    "calibrated (x–y, x–z)",
                    "x",
                    "y / z",
                    &[
                        ("x–y", AFTER, proj(calibrated, 0, 1)),
                        ("x–z", RGBColor(30, 160, 160), proj(calibrated, 0, 2)),
                    ],
                    false,
                )?;
                let norm = |v: &[[f64; 3]]| -> Vec<f64> {
                    v.iter()
                        .map(|s| (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt())
                        .collect()
                };
                let rel = |n: Vec<f64>| -> Vec<f64> {
                    let m = n.iter().sum::<f64>() / n.len().max(1) as f64;
                    n.iter().map(|x| x / m).collect()
                };
                points(
                    &p[2],
                    "norm / mean norm",
                    "sample",
                    "‖M‖ / mean",
                    &[
                        ("raw", BEFORE, indexed(&rel(norm(raw)), 1.0)),
                        ("calibrated", AFTER, indexed(&rel(norm(calibrated)), 1.0)),
                    ],
                    false,
                )?;
            }
            Report::Temp { fit, unit } => {
                let p = root.split_evenly((1, 3));
                for a in 0..3 {
                    let bins: Vec<(f64, f64)> = fit.bins.iter().map(|b| (b.0, b.1[a])).collect();
                    let sp = &fit.axes[a].spline;
                    let curve: Vec<(f64, f64)> = (0..=200)
                        .map(|k| {
                            let t = fit.t_min + (fit.t_max - fit.t_min) * k as f64 / 200.0;
                            (t, sp.eval(t))
                        })
                        .collect();
                    let title = format!(
                        "{} axis: offset vs temperature ({} knots)",
                        ["x", "y", "z"][a],
                        sp.interior.len()
                    );
                    let area = &p[a];
                    let (x0, x1) = range(bins.iter().map(|b| b.0));
                    let (y0, y1) = range(bins.iter().map(|b| b.1).chain(curve.iter().map(|c| c.1)));
                    let mut chart = ChartBuilder::on(area)
                        .caption(title, ("sans-serif", 20))
                        .margin(12)
                        .x_label_area_size(45)
                        .y_label_area_size(80)
                        .build_cartesian_2d(x0..x1, y0..y1)
                        .map_err(de)?;
                    chart
                        .configure_mesh()
                        .x_desc("temperature (°C)")
                        .y_desc(format!("static output ({unit})"))
                        .label_style(("sans-serif", 15))
                        .y_label_formatter(&|v| tick(*v))
                        .draw()
                        .map_err(de)?;
                    chart
                        .draw_series(
                            bins.iter()
                                .map(|p| Circle::new(*p, 2, AXES[a].mix(0.5).filled())),
                        )
                        .map_err(de)?;
                    chart
                        .draw_series(LineSeries::new(curve, BLACK.stroke_width(2)))
                        .map_err(de)?;
                }
            }
        }
        Ok(())
    }
}
