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

/// The temporary file beside `path` that an atomic write goes through.
fn temporary(path: &Path) -> std::path::PathBuf {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    dir.join(format!(".{name}.tmp{}", std::process::id()))
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename, so a
/// failure never leaves a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temporary(path);
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// Writes `rec` as CSV to `path` through a temporary file and a rename (so the output may be
/// the input itself).
pub fn write_csv_atomic(rec: &recording::Recording, path: &Path) -> Result<()> {
    let tmp = temporary(path);
    rec.write_csv(&tmp)?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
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
