//! The Allan deviation figure (paper Figs. 24–27): one log-log line per column with its
//! confidence band, the −½ and +½ slope lines and the Table IV read-offs.

use std::path::Path;

use anyhow::{Result, bail};
use offline::allan::{AllanResult, ColumnResult};
use plotters::prelude::*;

use crate::figure::{Figure, de, save};

/// Draws the overlapping ADEV of every column of `result` to `path` (PNG or SVG by extension).
pub fn save_allan(path: &Path, title: &str, result: &AllanResult) -> Result<()> {
    let fig = AllanFigure {
        title: title.to_string(),
        results: &result.columns,
    };
    save(&fig, path, (1100, 800))
}

/// Figs. 24–27 style: one line per column, log-log, confidence band, slope lines and read-offs.
pub struct AllanFigure<'a> {
    /// Title above the plot.
    pub title: String,
    /// The columns, one line each.
    pub results: &'a [ColumnResult],
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

impl Figure for AllanFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let pts = self.results.iter().flat_map(|r| r.oadev.points.iter());
        let (mut t0, mut t1, mut d0, mut d1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in pts {
            t0 = t0.min(p.tau);
            t1 = t1.max(p.tau);
            d0 = d0.min(p.lo.unwrap_or(p.dev));
            d1 = d1.max(p.hi.unwrap_or(p.dev));
        }
        if t0 >= t1 || d0 <= 0.0 {
            bail!("nothing to plot");
        }
        let (t0, t1, d0, d1) = (t0 / 1.5, t1 * 1.5, d0 / 2.0, d1 * 2.0);
        let unit = self.results.first().map_or("u", |r| r.unit);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 28))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d((t0..t1).log_scale(), (d0..d1).log_scale())
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("averaging time τ (s)")
            .y_desc(format!("overlapping Allan deviation ({unit})"))
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(de)?;
        for (i, r) in self.results.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            let band: Vec<(f64, f64)> = r
                .oadev
                .points
                .iter()
                .filter_map(|p| p.hi.map(|h| (p.tau, h)))
                .chain(
                    r.oadev
                        .points
                        .iter()
                        .rev()
                        .filter_map(|p| p.lo.map(|l| (p.tau, l))),
                )
                .collect();
            if band.len() > 2 {
                chart
                    .draw_series(std::iter::once(Polygon::new(band, c.mix(0.18))))
                    .map_err(de)?;
            }
            chart
                .draw_series(LineSeries::new(
                    r.oadev.points.iter().map(|p| (p.tau, p.dev)),
                    c.stroke_width(2),
                ))
                .map_err(de)?
                .label(r.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            let Some(p) = &r.params else { continue };
            let dashed = c.mix(0.8).stroke_width(1);
            // −½ line through its touching point, read at τ = 1 s.
            if let Some(w) = p.white {
                let f = |t: f64| w.value / t.sqrt();
                let knee = p.floor.map_or(p.tau_min, |f| f.tau_point.min(p.tau_min));
                let ts = [t0, t1.min(knee * 3.0)];
                chart
                    .draw_series(DashedLineSeries::new(
                        ts.iter().map(|&t| (t, f(t))),
                        6,
                        4,
                        dashed,
                    ))
                    .map_err(de)?;
                chart
                    .draw_series(std::iter::once(Circle::new((1.0, w.value), 5, c.filled())))
                    .map_err(de)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{} N={:.2e}", r.name, w.value),
                        (
                            1.15 * 3f64.powi(i as i32),
                            w.value * 1.15 / 3f64.powi(i as i32).sqrt(),
                        ),
                        ("sans-serif", 14).into_font().color(&c),
                    )))
                    .map_err(de)?;
            }
            // +½ line read at τ = 3 s.
            if let Some(k) = p.random_walk {
                let f = |t: f64| k.value * (t / 3.0).sqrt();
                let ts = [(p.tau_min / 10.0).max(t0), t1];
                chart
                    .draw_series(DashedLineSeries::new(
                        ts.iter().map(|&t| (t, f(t))),
                        6,
                        4,
                        dashed,
                    ))
                    .map_err(de)?;
                if (t0..t1).contains(&3.0) && (d0..d1).contains(&k.value) {
                    chart
                        .draw_series(std::iter::once(Circle::new((3.0, k.value), 5, c.filled())))
                        .map_err(de)?;
                    chart
                        .draw_series(std::iter::once(Text::new(
                            format!("{} K={:.2e}", r.name, k.value),
                            (3.3, k.value / 1.3f64.powi(i as i32 + 1)),
                            ("sans-serif", 14).into_font().color(&c),
                        )))
                        .map_err(de)?;
                }
            }
            // The flat region (first local minimum), when it is not the global minimum.
            if let Some(f) = p.floor
                && (f.tau_point - p.tau_min).abs() > 1e-9
            {
                chart
                    .draw_series(std::iter::once(Cross::new(
                        (f.tau_point, f.value),
                        7,
                        c.stroke_width(2),
                    )))
                    .map_err(de)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{} floor={:.2e} @ {:.0} s", r.name, f.value, f.tau_point),
                        (f.tau_point / 12.0, f.value * 1.3f64.powi(i as i32 + 1)),
                        ("sans-serif", 14).into_font().color(&c),
                    )))
                    .map_err(de)?;
            }
            // The minimum (drift) and B = min/0.664.
            chart
                .draw_series(std::iter::once(TriangleMarker::new(
                    (p.tau_min, p.min_dev),
                    7,
                    c.filled(),
                )))
                .map_err(de)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{} min={:.2e} @ {:.0} s", r.name, p.min_dev, p.tau_min),
                    (p.tau_min / 12.0, p.min_dev / 1.3f64.powi(i as i32 + 1)),
                    ("sans-serif", 14).into_font().color(&c),
                )))
                .map_err(de)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(de)?;
        Ok(())
    }
}
