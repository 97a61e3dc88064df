//! Reading and writing the calibration file (`calib::file`, docs/calibration-format.md) on disk.

use std::path::Path;

use anyhow::{Context, Result};
use calib::file::CalibrationFile;

/// Reads and parses a calibration file; errors name the file.
pub fn read(path: &Path) -> Result<CalibrationFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    CalibrationFile::parse(&text).with_context(|| format!("{}", path.display()))
}

/// The calibration file at `path` to update, or an empty one when there is none yet. A file
/// that exists but is not a readable calibration is an error (and is never overwritten).
pub fn read_or_new(path: &Path) -> Result<CalibrationFile> {
    match std::fs::read_to_string(path) {
        Ok(text) => CalibrationFile::parse(&text).with_context(|| {
            format!(
                "{}: existing calibration file is not readable; not touching it",
                path.display()
            )
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(CalibrationFile::default()),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

/// Validates `cal` and replaces the file at `path` atomically.
pub fn write(path: &Path, cal: &CalibrationFile) -> Result<()> {
    let text = cal.to_toml().context("refusing to write the calibration")?;
    write_atomic(path, text.as_bytes())
}

/// Writes `bytes` to `path` whole (`recording::output::write_bytes`: a regular file through a
/// synced temporary file and a rename, a device or FIFO in place), so a failure never leaves a
/// half-written file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(recording::output::write_bytes(path, bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_that_is_not_a_calibration_is_refused_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.toml");
        assert_eq!(read_or_new(&p).unwrap(), CalibrationFile::default());
        std::fs::write(&p, "hello = 1\n").unwrap();
        let e = read_or_new(&p).unwrap_err();
        assert!(format!("{e:#}").contains("not touching it"), "{e:#}");
        assert!(read(&p).is_err());
        write_atomic(&p, b"x").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"x");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
