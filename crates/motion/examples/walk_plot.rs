//! Draws the default walk's ground truth: top view, and foot height and pitch over three strides.
//!
//! `cargo run -p motion --example walk_plot [-- OUT.png]` (default `docs/img/walk_truth.png`).

use motion::{Motion, WalkConfig, sample_grid};
use nalgebra::Vector3;
use plotters::prelude::*;
use std::error::Error;
use std::path::PathBuf;

static FONT: &[u8] = include_bytes!("../../plots/assets/DejaVuSans.ttf");

fn main() -> Result<(), Box<dyn Error>> {
    for style in [FontStyle::Normal, FontStyle::Bold] {
        plotters::style::register_font("sans-serif", style, FONT)
            .map_err(|_| "embedded font rejected")?;
    }
    let out = std::env::args_os().nth(1).map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/img/walk_truth.png"),
        PathBuf::from,
    );
    let cfg = WalkConfig::default();
    let walk = cfg.build(1)?;
    let samples: Vec<_> = sample_grid(&walk, 200.0).collect();

    let root = BitMapBackend::new(&out, (1400, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(760);
    let (top_right, bottom_right) = right.split_vertically(310);

    let mut top = ChartBuilder::on(&left)
        .caption(
            "walk ground truth: top view (y stretched)",
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-1.0..11.0, -0.15..0.4)?;
    top.configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .draw()?;
    top.draw_series(LineSeries::new(
        samples.iter().map(|s| (s.pos.x, s.pos.y)),
        &BLUE,
    ))?
    .label("sensor path (3 round trips)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    top.draw_series(
        walk.footprints()
            .iter()
            .map(|f| Circle::new((f.pos.x, f.pos.y), 3, RED.filled())),
    )?
    .label("stances")
    .legend(|(x, y)| Circle::new((x + 10, y), 3, RED.filled()));
    top.configure_series_labels()
        .position(SeriesLabelPosition::UpperMiddle)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;

    // Three strides from the first straight leg, after the first step.
    let moves: Vec<(f64, f64)> = walk.movement_intervals().collect();
    let (t0, t1) = (moves[1].1, moves[4].1 + 0.1);
    let window: Vec<_> = samples.iter().filter(|s| s.t >= t0 && s.t <= t1).collect();
    let stances: Vec<(f64, f64)> = moves
        .windows(2)
        .map(|w| (w[0].1, w[1].0))
        .filter(|(a, b)| *b > t0 && *a < t1)
        .collect();

    let mut height = ChartBuilder::on(&top_right)
        .caption("sensor height (stance shaded)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(55)
        .build_cartesian_2d(t0..t1, -0.01..0.16)?;
    height.configure_mesh().y_desc("z (m)").draw()?;
    height.draw_series(
        stances
            .iter()
            .map(|&(a, b)| Rectangle::new([(a, -0.01), (b, 0.16)], GREEN.mix(0.15).filled())),
    )?;
    height.draw_series(LineSeries::new(
        window.iter().map(|s| (s.t, s.pos.z)),
        &BLUE,
    ))?;

    let mut pitch = ChartBuilder::on(&bottom_right)
        .caption("foot pitch, toe up positive", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(t0..t1, -50.0..30.0)?;
    pitch
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("pitch (°)")
        .draw()?;
    pitch.draw_series(
        stances
            .iter()
            .map(|&(a, b)| Rectangle::new([(a, -50.0), (b, 30.0)], GREEN.mix(0.15).filled())),
    )?;
    pitch.draw_series(LineSeries::new(
        window.iter().map(|s| {
            let x = s.q_nb * Vector3::x();
            (s.t, x.z.atan2(x.xy().norm()).to_degrees())
        }),
        &RED,
    ))?;
    root.present()?;
    println!(
        "wrote {} ({:.1} s, {} strides, {:.2} m)",
        out.display(),
        walk.duration_s(),
        walk.stride_count(),
        walk.path_length_m()
    );
    Ok(())
}
