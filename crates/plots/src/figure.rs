//! Plotters plumbing shared by every figure: the embedded font, the [`Figure`] trait, saving.
//!
//! Text is drawn with an embedded DejaVu Sans so that plots render the same on any machine,
//! without fontconfig.

use std::path::Path;
use std::sync::Once;

use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static INIT: Once = Once::new();

/// Registers the embedded font under the family names plotters uses by default.
pub fn init_fonts() {
    INIT.call_once(|| {
        for family in ["sans-serif", "serif", "monospace"] {
            for style in [
                FontStyle::Normal,
                FontStyle::Bold,
                FontStyle::Italic,
                FontStyle::Oblique,
            ] {
                // The font is compiled in and known to be valid; a failure only drops text.
                let _ = plotters::style::register_font(family, style, FONT);
            }
        }
    });
}

/// A figure that can be drawn onto any plotters backend.
pub trait Figure {
    /// Draws the whole figure onto `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Converts a plotters error (generic over the backend) into an `anyhow::Error`.
pub fn de<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plot drawing failed: {e:?}")
}

/// Writes `fig` to `path`; the extension chooses the format (`.png` or `.svg`).
pub fn save(fig: &impl Figure, path: &Path, size: (u32, u32)) -> Result<()> {
    init_fonts();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "png" => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            root.fill(&WHITE).map_err(de)?;
            fig.draw(&root)?;
            root.present()
                .map_err(de)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        "svg" => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            root.fill(&WHITE).map_err(de)?;
            fig.draw(&root)?;
            root.present()
                .map_err(de)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        other => bail!(
            "cannot write plot {}: unknown extension {other:?} (use .png or .svg)",
            path.display()
        ),
    }
    Ok(())
}
