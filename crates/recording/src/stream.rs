//! Row-by-row reading of selected columns with bounded memory, for recordings of hours.

use std::path::Path;

use crate::error::Error;
use crate::read::{ReadOptions, RowReader};

/// Streams selected columns of a CSV recording row by row, holding one row in memory.
pub struct CsvStream {
    reader: RowReader,
    indices: Vec<usize>,
    rows: u64,
}

impl CsvStream {
    /// Opens `path` and selects `columns` (in that order); a missing column is an error.
    pub fn open(path: &Path, opts: &ReadOptions, columns: &[&str]) -> Result<Self, Error> {
        let reader = RowReader::open(path, opts)?;
        let indices = columns
            .iter()
            .map(|c| reader.index_of(c))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            reader,
            indices,
            rows: 0,
        })
    }

    /// Reads the next row's selected cells into `out` (SI units, NaN for empty cells).
    /// Returns `Ok(false)` at the end of the file. `out.len()` must equal the column count.
    pub fn next_row(&mut self, out: &mut [f64]) -> Result<bool, Error> {
        let more = self.reader.next_values(&self.indices, out)?;
        if more {
            self.rows += 1;
        }
        Ok(more)
    }

    /// All column names in the file, in file order.
    pub fn file_columns(&self) -> &[String] {
        &self.reader.names
    }

    /// Metadata value for `key`.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.reader
            .meta
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Rows read so far.
    pub fn rows_read(&self) -> u64 {
        self.rows
    }
}
