//! The trajectory figure (paper Figs. 31–33): the estimate over the reference, seen from above,
//! footfalls marked, equal scale on both axes.

use std::path::Path;

use anyhow::{Result, bail};
use offline::track::{Evaluation, Tracked};
use plotters::prelude::*;

use crate::figure::{Figure, de, save};

/// Draws `fig` to `path` (PNG or SVG by extension).
pub fn save_trajectory(path: &Path, fig: &TrackFigure) -> Result<()> {
    save(fig, path, (900, 800))
}

/// Trajectory figure like the paper's Figs. 31–33.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackFigure {
    /// Title above the plot.
    pub title: String,
    /// Estimated positions, m (x east, y north).
    pub est: Vec<[f64; 3]>,
    /// Reference positions in the same frame, m.
    pub reference: Option<Vec<[f64; 3]>>,
    /// First sample of every stance phase (footfalls).
    pub steps: Vec<usize>,
}

impl TrackFigure {
    /// The figure of a tracked recording: with an evaluation, the estimate aligned onto the
    /// reference; without, the estimate as tracked.
    pub fn new(title: String, tracked: &Tracked, evaluation: Option<&Evaluation>) -> Self {
        let (est, reference) = match evaluation {
            Some(e) => (
                e.aligned_estimate.clone(),
                Some(e.aligned_reference.clone()),
            ),
            None => (tracked.positions(), None),
        };
        Self {
            title,
            est,
            reference,
            steps: tracked.footfalls(),
        }
    }
}

impl Figure for TrackFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let all = self.est.iter().chain(self.reference.iter().flatten());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in all {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        if !(x0 < x1 || y0 < y1) {
            bail!("nothing to plot: the trajectory does not move");
        }
        // Equal scale on both axes, with a margin.
        let (w, h) = root.dim_in_pixel();
        let span = ((x1 - x0) / f64::from(w.max(1))).max((y1 - y0) / f64::from(h.max(1))) * 1.15;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hw, hh) = (0.5 * span * f64::from(w), 0.5 * span * f64::from(h));
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(cx - hw..cx + hw, cy - hh..cy + hh)
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(de)?;
        if let Some(r) = &self.reference {
            chart
                .draw_series(LineSeries::new(
                    r.iter().map(|p| (p[0], p[1])),
                    BLACK.stroke_width(2),
                ))
                .map_err(de)?
                .label("reference")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
        let blue = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(
                self.est.iter().map(|p| (p[0], p[1])),
                blue.stroke_width(2),
            ))
            .map_err(de)?
            .label("estimate")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2))
            });
        let red = RGBColor(214, 39, 40);
        chart
            .draw_series(
                self.steps
                    .iter()
                    .map(|&k| Circle::new((self.est[k][0], self.est[k][1]), 3, red.filled())),
            )
            .map_err(de)?
            .label("stance (footfall)")
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, red.filled()));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(de)?;
        Ok(())
    }
}
