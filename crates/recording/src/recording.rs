//! An in-memory recording: named, equally long `f64` columns plus `key=value` metadata.

use std::path::Path;

use crate::error::{Error, ErrorKind};
use crate::read::{ReadOptions, RowReader};

/// A recording held in memory, column by column. Empty cells are `NaN`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    meta: Vec<(String, String)>,
    names: Vec<String>,
    data: Vec<Vec<f64>>,
    rows: usize,
    source: Option<std::path::PathBuf>,
}

impl Recording {
    /// An empty recording without columns.
    pub fn new() -> Self {
        Self::default()
    }

    /// Reads a whole CSV recording (docs/FORMATS.md), converting `opts.units` to SI.
    ///
    /// Errors name the file, line and column: a cell that is not a number, a ragged row, a
    /// decreasing `t`, a bad header. No row is ever skipped silently.
    pub fn read_csv(path: &Path, opts: &ReadOptions) -> Result<Self, Error> {
        let reader = RowReader::open(path, opts)?;
        Self::from_row_reader(reader)
    }

    /// Reads a CSV recording from any reader; `name` is used in error messages.
    pub fn read_csv_from(
        reader: impl std::io::Read + Send + 'static,
        name: &Path,
        opts: &ReadOptions,
    ) -> Result<Self, Error> {
        Self::from_row_reader(RowReader::from_reader(Box::new(reader), name, opts)?)
    }

    fn from_row_reader(mut reader: RowReader) -> Result<Self, Error> {
        let n = reader.names.len();
        let indices: Vec<usize> = (0..n).collect();
        let mut data: Vec<Vec<f64>> = vec![Vec::new(); n];
        let mut row = vec![0.0; n];
        let mut rows = 0;
        while reader.next_values(&indices, &mut row)? {
            for (col, v) in data.iter_mut().zip(&row) {
                col.push(*v);
            }
            rows += 1;
        }
        Ok(Self {
            meta: std::mem::take(&mut reader.meta),
            names: std::mem::take(&mut reader.names),
            data,
            rows,
            source: Some(reader.path.clone()),
        })
    }

    /// The file this recording was read from, if any.
    pub fn source(&self) -> Option<&Path> {
        self.source.as_deref()
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// Column names in file order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The column `name`, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.data[i].as_slice())
    }

    /// The column `name`, or an error naming the file and the missing column.
    pub fn require(&self, name: &str) -> Result<&[f64], Error> {
        self.column(name).ok_or_else(|| {
            let e = Error::new(ErrorKind::MissingColumn(name.to_string()));
            match &self.source {
                Some(p) => e.at(p),
                None => e,
            }
        })
    }

    /// Three columns at once (e.g. `columns::GYRO`).
    pub fn require3(&self, names: [&str; 3]) -> Result<[&[f64]; 3], Error> {
        Ok([
            self.require(names[0])?,
            self.require(names[1])?,
            self.require(names[2])?,
        ])
    }

    /// True when every column in `names` is present.
    pub fn has(&self, names: &[&str]) -> bool {
        names.iter().all(|n| self.column(n).is_some())
    }

    /// Metadata value for `key` (from `# key=value` lines).
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.meta
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// All metadata pairs in file order.
    pub fn meta_pairs(&self) -> &[(String, String)] {
        &self.meta
    }

    /// Sets (or replaces) a metadata value.
    pub fn set_meta(&mut self, key: &str, value: impl Into<String>) {
        let value = value.into();
        match self.meta.iter_mut().find(|(k, _)| k == key) {
            Some((_, v)) => *v = value,
            None => self.meta.push((key.to_string(), value)),
        }
    }

    /// Sample rate, Hz: the `rate_hz` metadata when present and valid, else 1 / median(Δt)
    /// over the positive time steps of `t`.
    pub fn rate_hz(&self) -> Option<f64> {
        if let Some(r) = self.meta("rate_hz").and_then(|v| v.parse::<f64>().ok())
            && r.is_finite()
            && r > 0.0
        {
            return Some(r);
        }
        let t = self.column(crate::columns::T)?;
        let mut dt: Vec<f64> = t
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .collect();
        if dt.is_empty() {
            return None;
        }
        let mid = dt.len() / 2;
        let (_, median, _) = dt.select_nth_unstable_by(mid, f64::total_cmp);
        Some(1.0 / *median)
    }

    /// Adds a column, or replaces one of the same name. The first column sets the row count;
    /// later ones must match it.
    pub fn push_column(&mut self, name: &str, values: Vec<f64>) -> Result<(), Error> {
        if !self.names.is_empty() && values.len() != self.rows {
            return Err(Error::new(ErrorKind::LengthMismatch {
                expected: self.rows,
                found: values.len(),
            })
            .column(name));
        }
        if name.is_empty() || name.contains([',', '\n', '\r', '#']) {
            return Err(Error::new(ErrorKind::BadHeader(format!(
                "{name:?} cannot be a column name"
            ))));
        }
        self.rows = values.len();
        match self.names.iter().position(|n| n == name) {
            Some(i) => self.data[i] = values,
            None => {
                self.names.push(name.to_string());
                self.data.push(values);
            }
        }
        Ok(())
    }

    /// Removes a column; returns its values.
    pub fn remove_column(&mut self, name: &str) -> Option<Vec<f64>> {
        let i = self.names.iter().position(|n| n == name)?;
        self.names.remove(i);
        Some(self.data.remove(i))
    }

    /// Writes the recording as CSV (docs/FORMATS.md); `NaN` becomes an empty cell.
    pub fn write_csv(&self, path: &Path) -> Result<(), Error> {
        crate::write::write_csv(path, &self.meta, &self.names, &self.data, self.rows)
    }

    /// Writes the recording as CSV into any writer.
    pub fn write_csv_to(&self, w: impl std::io::Write) -> std::io::Result<()> {
        crate::write::write_rows(w, &self.meta, &self.names, &self.data, self.rows)
    }
}
