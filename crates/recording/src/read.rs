//! The CSV row reader shared by [`crate::Recording::read_csv`] and [`crate::CsvStream`].

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use crate::error::{Error, ErrorKind};
use crate::units::Units;

/// Upper bound on header cells: a guard against a binary file read as CSV.
pub const MAX_COLUMNS: usize = 4096;
/// Upper bound on one metadata or header line, bytes.
const MAX_LINE: usize = 1 << 20;

/// How to read a CSV recording.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// Units of the sensor columns in the file (`--units`); converted to SI on import.
    pub units: Units,
}

/// Name of the one column of a file without a header row.
pub const HEADERLESS_SINGLE: &str = "value";

/// Opens a file and reads metadata and header; then hands out rows with their line numbers.
pub(crate) struct RowReader {
    pub path: PathBuf,
    pub meta: Vec<(String, String)>,
    pub names: Vec<String>,
    factors: Vec<f64>,
    t_index: Option<usize>,
    last_t: f64,
    line_offset: u64,
    csv: csv::Reader<Box<dyn Read + Send>>,
    record: csv::ByteRecord,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::new(ErrorKind::Io(e.to_string())).at(path)
}

/// Reads one line, refusing to buffer more than `MAX_LINE` bytes.
fn read_bounded_line(r: &mut impl BufRead, buf: &mut Vec<u8>, path: &Path) -> Result<usize, Error> {
    buf.clear();
    let n = r
        .by_ref()
        .take(MAX_LINE as u64 + 1)
        .read_until(b'\n', buf)
        .map_err(|e| io_err(path, e))?;
    if buf.len() > MAX_LINE {
        return Err(Error::new(ErrorKind::Csv(format!(
            "a line longer than {MAX_LINE} bytes before the data: not a CSV recording"
        )))
        .at(path));
    }
    Ok(n)
}

impl RowReader {
    pub fn open(path: &Path, opts: &ReadOptions) -> Result<Self, Error> {
        let file = File::open(path).map_err(|e| io_err(path, e))?;
        Self::from_reader(Box::new(file), path, opts)
    }

    pub fn from_reader(
        reader: Box<dyn Read + Send>,
        path: &Path,
        opts: &ReadOptions,
    ) -> Result<Self, Error> {
        let mut r = BufReader::with_capacity(1 << 16, reader);
        let mut meta = Vec::new();
        let mut line_no = 0u64;
        let mut buf = Vec::new();
        let header = loop {
            let n = read_bounded_line(&mut r, &mut buf, path)?;
            if n == 0 {
                return Err(Error::new(ErrorKind::MissingHeader).at(path));
            }
            line_no += 1;
            let text = std::str::from_utf8(&buf).map_err(|_| {
                Error::new(ErrorKind::Csv("line is not valid UTF-8".into()))
                    .at(path)
                    .line(line_no)
            })?;
            let text = text
                .trim_end_matches(['\n', '\r'])
                .trim_start_matches('\u{feff}');
            if let Some(comment) = text.strip_prefix('#') {
                if let Some((k, v)) = comment.split_once('=') {
                    meta.push((k.trim().to_string(), v.trim().to_string()));
                }
                continue;
            }
            if text.trim().is_empty() {
                continue;
            }
            break text.to_string();
        };
        // A first line of numbers is data, not a header: reference data sets (NBS14, Stable32
        // files) are published as one value per line. Such columns are named `value` (one
        // column) or `c1`, `c2`, … (docs/FORMATS.md).
        let cells: Vec<&str> = header.split(',').map(str::trim).collect();
        let headerless = cells
            .iter()
            .all(|c| !c.is_empty() && c.parse::<f64>().is_ok_and(f64::is_finite));
        let names: Vec<String> = if headerless {
            match cells.len() {
                1 => vec![HEADERLESS_SINGLE.to_string()],
                n => (1..=n).map(|i| format!("c{i}")).collect(),
            }
        } else {
            cells.iter().map(|s| s.to_string()).collect()
        };
        if names.len() > MAX_COLUMNS {
            return Err(Error::new(ErrorKind::TooManyColumns(names.len()))
                .at(path)
                .line(line_no));
        }
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(Error::new(ErrorKind::BadHeader(format!(
                    "column {} has no name",
                    i + 1
                )))
                .at(path)
                .line(line_no));
            }
            if names[..i].contains(n) {
                return Err(Error::new(ErrorKind::BadHeader(format!(
                    "column '{n}' appears twice"
                )))
                .at(path)
                .line(line_no));
            }
        }
        let factors = names.iter().map(|n| opts.units.factor(n)).collect();
        let t_index = names.iter().position(|n| n == crate::columns::T);
        let csv = csv::ReaderBuilder::new()
            .has_headers(false)
            .quoting(false)
            .flexible(true)
            // Cells are trimmed where they are parsed: csv's own trimming rebuilds every record
            // (an allocation per row, ~30 % of the read time on large files).
            .trim(csv::Trim::None)
            .buffer_capacity(1 << 16)
            .from_reader(if headerless {
                // The first line goes back in front of the data.
                Box::new(std::io::Cursor::new(format!("{header}\n")).chain(r))
                    as Box<dyn Read + Send>
            } else {
                Box::new(r) as Box<dyn Read + Send>
            });
        Ok(Self {
            path: path.to_path_buf(),
            meta,
            names,
            factors,
            t_index,
            last_t: f64::NEG_INFINITY,
            line_offset: if headerless { line_no - 1 } else { line_no },
            csv,
            record: csv::ByteRecord::new(),
        })
    }

    fn line(&self) -> u64 {
        self.line_offset + self.record.position().map_or(0, |p| p.line())
    }

    /// Reads the next data row into `self.record`; `Ok(false)` at the end of the file.
    /// Skips blank lines. Checks row length and the time column.
    fn next_record(&mut self) -> Result<bool, Error> {
        loop {
            let more = self.csv.read_byte_record(&mut self.record).map_err(|e| {
                let line = e.position().map_or(0, |p| p.line()) + self.line_offset;
                Error::new(ErrorKind::Csv(e.to_string()))
                    .at(&self.path)
                    .line(line)
            })?;
            if !more {
                return Ok(false);
            }
            if self.record.len() == 1
                && self
                    .record
                    .get(0)
                    .is_some_and(|f| f.trim_ascii().is_empty())
            {
                continue;
            }
            // Comment lines may appear anywhere; handled here rather than by the csv crate so
            // that line numbers in errors count them.
            if self
                .record
                .get(0)
                .is_some_and(|f| f.trim_ascii_start().starts_with(b"#"))
            {
                continue;
            }
            if self.record.len() != self.names.len() {
                return Err(Error::new(ErrorKind::Ragged {
                    expected: self.names.len(),
                    found: self.record.len(),
                })
                .at(&self.path)
                .line(self.line()));
            }
            if let Some(ti) = self.t_index {
                let t = self.cell(ti)?;
                if t.is_nan() {
                    return Err(Error::new(ErrorKind::NotANumber(String::new()))
                        .at(&self.path)
                        .line(self.line())
                        .column(crate::columns::T));
                }
                if t < self.last_t {
                    return Err(Error::new(ErrorKind::DecreasingTime {
                        previous: self.last_t,
                        current: t,
                    })
                    .at(&self.path)
                    .line(self.line())
                    .column(crate::columns::T));
                }
                self.last_t = t;
            }
            return Ok(true);
        }
    }

    /// The value of cell `i` of the current row in SI units; NaN for an empty cell.
    fn cell(&self, i: usize) -> Result<f64, Error> {
        let raw = self.record.get(i).unwrap_or_default().trim_ascii();
        if raw.is_empty() {
            return Ok(f64::NAN);
        }
        let parsed = std::str::from_utf8(raw)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|v| v.is_finite());
        match parsed {
            Some(v) => Ok(v * self.factors[i]),
            None => Err(Error::new(ErrorKind::NotANumber(
                String::from_utf8_lossy(&raw[..raw.len().min(40)]).into_owned(),
            ))
            .at(&self.path)
            .line(self.line())
            .column(&self.names[i])),
        }
    }

    /// Reads the next row's cells at `indices` into `out`. `Ok(false)` at the end.
    pub fn next_values(&mut self, indices: &[usize], out: &mut [f64]) -> Result<bool, Error> {
        if !self.next_record()? {
            return Ok(false);
        }
        for (o, &i) in out.iter_mut().zip(indices) {
            *o = self.cell(i)?;
        }
        Ok(true)
    }

    /// Index of column `name`, or a `MissingColumn` error naming the file.
    pub fn index_of(&self, name: &str) -> Result<usize, Error> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| Error::new(ErrorKind::MissingColumn(name.to_string())).at(&self.path))
    }
}
