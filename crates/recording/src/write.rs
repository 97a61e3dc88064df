//! CSV writing: shortest round-trip decimal for floats, integers without a fraction.

use std::io::Write;
use std::path::Path;

use crate::error::Error;

pub(crate) fn write_csv(
    path: &Path,
    meta: &[(String, String)],
    names: &[String],
    data: &[Vec<f64>],
    rows: usize,
) -> Result<(), Error> {
    // Replaced whole or not at all: a failed write never leaves a truncated recording.
    crate::output::write_with(path, |w| write_rows(w, meta, names, data, rows))
}

pub(crate) fn write_rows(
    mut w: impl Write,
    meta: &[(String, String)],
    names: &[String],
    data: &[Vec<f64>],
    rows: usize,
) -> std::io::Result<()> {
    for (k, v) in meta {
        writeln!(w, "# {k}={}", v.replace(['\n', '\r'], " "))?;
    }
    writeln!(w, "{}", names.join(","))?;
    let mut fmt = ryu::Buffer::new();
    for r in 0..rows {
        for (i, col) in data.iter().enumerate() {
            if i > 0 {
                w.write_all(b",")?;
            }
            let v = col[r];
            if v.is_nan() {
                continue;
            }
            if v.is_infinite() {
                // The reader rejects non-finite numbers, so writing one would make an unreadable file.
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("column '{}' row {} is infinite", names[i], r + 1),
                ));
            }
            if v.fract() == 0.0 && v.abs() < 1e15 {
                // Integral values (labels, counters) read better without ".0".
                write!(w, "{}", v as i64)?;
            } else {
                w.write_all(fmt.format_finite(v).as_bytes())?;
            }
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}
