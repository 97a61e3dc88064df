//! CSV writing: shortest round-trip decimal for floats, integers without a fraction.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::error::{Error, ErrorKind};

pub(crate) fn write_csv(
    path: &Path,
    meta: &[(String, String)],
    names: &[String],
    data: &[Vec<f64>],
    rows: usize,
) -> Result<(), Error> {
    let io = |e: std::io::Error| Error::new(ErrorKind::Io(e.to_string())).at(path);
    let file = File::create(path).map_err(io)?;
    let mut w = BufWriter::with_capacity(1 << 16, file);
    write_rows(&mut w, meta, names, data, rows).map_err(io)?;
    w.flush().map_err(io)?;
    w.into_inner()
        .map_err(|e| io(e.into_error()))?
        .sync_all()
        .map_err(io)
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
