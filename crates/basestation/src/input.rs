//! Loading recordings for the offline commands: every command takes CSV or MCAP alike.

use std::path::Path;

use anyhow::{Result, bail};
use recording::{ReadOptions, Recording, Units};

/// Loads a recording in SI units, choosing the reader by extension.
pub fn load(path: &Path) -> Result<Recording> {
    load_with(path, None)
}

/// Like [`load`], converting foreign units (`--units g,deg/s,mG`) on import.
pub fn load_with(path: &Path, units: Option<&str>) -> Result<Recording> {
    let parsed = match units {
        Some(spec) => Units::parse(spec)?,
        None => Units::default(),
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        // An MCAP recording is re-decoded from its raw USB channel, so offline tools see exactly
        // what the live pipeline saw (nominal SI scales, gaps kept).
        "mcap" => {
            if units.is_some() {
                bail!(
                    "{}: --units applies to CSV files; MCAP recordings are in SI already",
                    path.display()
                );
            }
            crate::cli::export::load(path, None)
        }
        // recording::Error already names the file, line and column.
        _ => Ok(Recording::read_csv(path, &ReadOptions { units: parsed })?),
    }
}
