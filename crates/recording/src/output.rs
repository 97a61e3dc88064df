//! Output files that never destroy data: an output is refused when it is one of the command's
//! inputs (by file identity, so hard links, symlinks and `./x` spellings count), and a regular
//! file is replaced only whole, through a temporary file in its directory and a rename.
//!
//! A path that names something other than a regular file (a device such as `/dev/null`, a FIFO)
//! is written to in place, never replaced: renaming over it would turn a device node into a
//! regular file. A symlink is followed and its target replaced, so the link stays a link.

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, ErrorKind};

/// Whether `a` and `b` name the same existing file (same device and inode on Unix; the same
/// canonical path elsewhere). Missing files are never the same.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (fs::metadata(a), fs::metadata(b)) {
        (Ok(ma), Ok(mb)) => identical(a, &ma, b, &mb),
        _ => false,
    }
}

#[cfg(unix)]
fn identical(_: &Path, ma: &fs::Metadata, _: &Path, mb: &fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    ma.dev() == mb.dev() && ma.ino() == mb.ino()
}

#[cfg(not(unix))]
fn identical(a: &Path, _: &fs::Metadata, b: &Path, _: &fs::Metadata) -> bool {
    matches!((fs::canonicalize(a), fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y)
}

/// Refuses `output` when it is the same file as any of `inputs`, before any work is done.
///
/// The error names both paths and what to do instead.
pub fn ensure_not_input(output: &Path, inputs: &[&Path]) -> Result<(), Error> {
    for input in inputs {
        if same_file(output, input) {
            return Err(Error::new(ErrorKind::Io(format!(
                "is the same file as the input {}; writing it would destroy the input (choose another output path)",
                input.display()
            )))
            .at(output));
        }
    }
    Ok(())
}

/// Everything a command checks about its outputs before any work: each can be written
/// ([`ensure_writable`]), none is one of the `inputs` ([`ensure_not_input`]), and no two name the
/// same file (`--out x --plot x` would leave only the last one written).
pub fn check_outputs(inputs: &[&Path], outputs: &[&Path]) -> Result<(), Error> {
    for (k, out) in outputs.iter().enumerate() {
        ensure_writable(out)?;
        ensure_not_input(out, inputs)?;
        for other in &outputs[..k] {
            if other == out || same_file(other, out) {
                return Err(Error::new(ErrorKind::Io(format!(
                    "is given for two outputs (also as {}); give each output its own path",
                    other.display()
                )))
                .at(out));
            }
        }
    }
    Ok(())
}

/// Checks, before the work, that `path` can be written: its directory exists and it is not a
/// directory. Commands call it for every output (plots and reports too) so that a bad path fails
/// at once instead of after the main output was written.
pub fn ensure_writable(path: &Path) -> Result<(), Error> {
    let io = |m: String| Err(Error::new(ErrorKind::Io(m)).at(path));
    if path.as_os_str().is_empty() {
        return Err(Error::new(ErrorKind::Io("the output path is empty".into())));
    }
    match fs::metadata(path) {
        Ok(m) if m.is_dir() => return io("is a directory (give a file name)".into()),
        Ok(_) => return Ok(()),
        Err(_) => {}
    }
    let dir = parent_dir(path);
    match fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => io(format!("{} is not a directory", dir.display())),
        Err(_) => io(format!(
            "the directory {} does not exist (create it first)",
            dir.display()
        )),
    }
}

fn parent_dir(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Where the bytes for `path` must go, decided before anything is written.
enum Target {
    /// A regular file (existing or new) at this path: replaced through a temporary file.
    Replace(PathBuf),
    /// A device, FIFO or socket: written to in place.
    InPlace(PathBuf),
}

fn target(path: &Path) -> Result<Target, Error> {
    let io = |m: String| Error::new(ErrorKind::Io(m)).at(path);
    let resolved = match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => fs::canonicalize(path).map_err(|e| {
            io(format!(
                "is a symbolic link whose target cannot be resolved ({e}); remove the link or name the target"
            ))
        })?,
        _ => path.to_path_buf(),
    };
    match fs::metadata(&resolved) {
        Ok(m) if m.is_file() => Ok(Target::Replace(resolved)),
        Ok(m) if m.is_dir() => Err(io("is a directory (give a file name)".into())),
        Ok(_) => Ok(Target::InPlace(resolved)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Target::Replace(resolved)),
        Err(e) => Err(io(e.to_string())),
    }
}

/// Writes `path` with `fill`: a regular file is created or replaced whole (temporary file in the
/// same directory, synced, renamed into place; on any error the temporary file is removed and an
/// existing file is left as it was); a device or FIFO is written in place.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Error> {
    let io = |e: std::io::Error| Error::new(ErrorKind::Io(e.to_string())).at(path);
    match target(path)? {
        Target::InPlace(p) => {
            let file = OpenOptions::new().write(true).open(&p).map_err(io)?;
            let mut w = BufWriter::with_capacity(1 << 16, file);
            fill(&mut w).map_err(io)?;
            w.flush().map_err(io)
        }
        Target::Replace(p) => {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "out".into());
            let prefix = format!(".{name}.");
            let mut builder = tempfile::Builder::new();
            builder.prefix(&prefix).suffix(".tmp");
            // A new output gets the permissions any new file gets (0666 less the umask), not
            // the owner-only ones of a temporary file.
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                builder.permissions(fs::Permissions::from_mode(0o666));
            }
            let mut tmp = builder.tempfile_in(parent_dir(&p)).map_err(io)?;
            if let Ok(m) = fs::metadata(&p) {
                // Keep the permissions of the file being replaced.
                let _ = fs::set_permissions(tmp.path(), m.permissions());
            }
            {
                let mut w = BufWriter::with_capacity(1 << 16, tmp.as_file_mut());
                fill(&mut w).map_err(io)?;
                w.flush().map_err(io)?;
            }
            tmp.as_file().sync_all().map_err(io)?;
            tmp.persist(&p).map_err(|e| io(e.error))?;
            // The rename is durable only once the directory is synced.
            if let Ok(d) = File::open(parent_dir(&p)) {
                let _ = d.sync_all();
            }
            Ok(())
        }
    }
}

/// [`write_with`] for bytes already in memory.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_with(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A new output is readable by others as any new file is (with the usual umask 022), not
    /// owner-only like the temporary file it is written through.
    #[cfg(unix)]
    #[test]
    fn a_new_output_gets_the_permissions_of_a_new_file() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        fs::write(&plain, "x").unwrap();
        let out = dir.path().join("out");
        write_bytes(&out, b"x").unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&out), mode(&plain));
    }

    #[test]
    fn check_outputs_refuses_an_input_a_missing_directory_and_one_file_twice() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.csv");
        fs::write(&input, "t\n0\n").unwrap();
        let spelled = dir.path().join(".").join("in.csv");
        let e = check_outputs(&[&input], &[&spelled])
            .unwrap_err()
            .to_string();
        assert!(e.contains("same file as the input"), "{e}");
        let a = dir.path().join("a.csv");
        let e = check_outputs(&[&input], &[&a, &a]).unwrap_err().to_string();
        assert!(e.contains("two outputs"), "{e}");
        let nowhere = dir.path().join("no/such/dir/x.csv");
        let e = check_outputs(&[&input], &[&nowhere])
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not exist"), "{e}");
        check_outputs(&[&input], &[&a, &dir.path().join("b.png")]).unwrap();
        assert_eq!(fs::read_to_string(&input).unwrap(), "t\n0\n");
    }

    #[test]
    fn an_output_that_is_an_input_is_refused_under_any_spelling() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("rec.csv");
        fs::write(&input, "t\n0\n").unwrap();
        let dotted = dir.path().join(".").join("rec.csv");
        let hard = dir.path().join("hard.csv");
        fs::hard_link(&input, &hard).unwrap();
        let link = dir.path().join("link.csv");
        #[cfg(unix)]
        std::os::unix::fs::symlink(&input, &link).unwrap();
        for out in [&input, &dotted, &hard] {
            let e = ensure_not_input(out, &[&input]).unwrap_err().to_string();
            assert!(e.contains("same file as the input"), "{e}");
        }
        #[cfg(unix)]
        assert!(ensure_not_input(&link, &[&input]).is_err());
        let other = dir.path().join("other.csv");
        assert!(ensure_not_input(&other, &[&input]).is_ok());
        fs::write(&other, "x").unwrap();
        assert!(ensure_not_input(&other, &[&input]).is_ok());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.csv");
        fs::write(&out, "old").unwrap();
        let e = write_with(&out, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("disk on fire"), "{e}");
        assert_eq!(fs::read_to_string(&out).unwrap(), "old");
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "temporary left behind: {names:?}");
        write_bytes(&out, b"new").unwrap();
        assert_eq!(fs::read_to_string(&out).unwrap(), "new");
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_stays_a_link_and_a_device_stays_a_device() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.csv");
        fs::write(&real, "old").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_bytes(&link, b"new").unwrap();
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read_to_string(&real).unwrap(), "new");

        use std::os::unix::fs::FileTypeExt;
        let null = Path::new("/dev/null");
        if fs::metadata(null).is_ok_and(|m| m.file_type().is_char_device()) {
            write_bytes(null, b"discarded").unwrap();
            assert!(fs::metadata(null).unwrap().file_type().is_char_device());
        }
        let full = Path::new("/dev/full");
        if fs::metadata(full).is_ok_and(|m| m.file_type().is_char_device()) {
            assert!(write_bytes(full, &[0u8; 1 << 17]).is_err());
            assert!(fs::metadata(full).unwrap().file_type().is_char_device());
        }
    }

    #[test]
    fn paths_that_cannot_be_written_are_named_before_the_work() {
        let dir = tempfile::tempdir().unwrap();
        let e = ensure_writable(&dir.path().join("no/such/dir/out.png")).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        let e = ensure_writable(dir.path()).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        assert!(ensure_writable(&dir.path().join("fine.png")).is_ok());
    }
}
