use std::fmt;
use std::path::{Path, PathBuf};

/// What is wrong with a recording.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file could not be opened, read or written.
    Io(String),
    /// The file has no header row.
    MissingHeader,
    /// A header cell is empty or a column name appears twice.
    BadHeader(String),
    /// A cell is neither empty nor a finite number.
    NotANumber(String),
    /// A row has a different number of cells than the header.
    Ragged {
        /// Cells in the header.
        expected: usize,
        /// Cells in this row.
        found: usize,
    },
    /// The time column decreases.
    DecreasingTime {
        /// Previous time stamp, s.
        previous: f64,
        /// This row's time stamp, s.
        current: f64,
    },
    /// A column the command needs is absent.
    MissingColumn(String),
    /// Columns given to a writer have different lengths.
    LengthMismatch {
        /// Rows expected.
        expected: usize,
        /// Rows in the offending column.
        found: usize,
    },
    /// A `--units` specification could not be understood.
    BadUnits(String),
    /// The file has more columns than this reader accepts.
    TooManyColumns(usize),
    /// Anything else the CSV layer reports (bad UTF-8, …).
    Csv(String),
}

/// An error with the place in the file where it happened.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// What went wrong.
    pub kind: ErrorKind,
    /// The file, when there is one.
    pub path: Option<PathBuf>,
    /// 1-based line number in the file.
    pub line: Option<u64>,
    /// Column name, when the error belongs to one column.
    pub column: Option<String>,
}

impl Error {
    pub(crate) fn new(kind: ErrorKind) -> Self {
        Self {
            kind,
            path: None,
            line: None,
            column: None,
        }
    }
    pub(crate) fn at(mut self, path: &Path) -> Self {
        self.path = Some(path.to_path_buf());
        self
    }
    pub(crate) fn line(mut self, line: u64) -> Self {
        self.line = Some(line);
        self
    }
    pub(crate) fn column(mut self, column: &str) -> Self {
        self.column = Some(column.to_string());
        self
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "{}", p.display())?;
            if let Some(l) = self.line {
                write!(f, ":{l}")?;
            }
            if let Some(c) = &self.column {
                write!(f, " column '{c}'")?;
            }
            write!(f, ": ")?;
        } else if let Some(c) = &self.column {
            write!(f, "column '{c}': ")?;
        }
        match &self.kind {
            ErrorKind::Io(e) => write!(f, "{e}"),
            ErrorKind::MissingHeader => write!(
                f,
                "no header row (expected column names such as t,ax,ay,az)"
            ),
            ErrorKind::BadHeader(e) => write!(f, "bad header: {e}"),
            ErrorKind::NotANumber(cell) => write!(
                f,
                "{cell:?} is not a finite number (leave the cell empty for \"no sample\")"
            ),
            ErrorKind::Ragged { expected, found } => {
                write!(f, "row has {found} cells but the header has {expected}")
            }
            ErrorKind::DecreasingTime { previous, current } => write!(
                f,
                "time decreases from {previous} s to {current} s (t must be non-decreasing)"
            ),
            ErrorKind::MissingColumn(c) => write!(f, "required column '{c}' is missing"),
            ErrorKind::LengthMismatch { expected, found } => {
                write!(f, "column has {found} rows, expected {expected}")
            }
            ErrorKind::BadUnits(e) => write!(f, "bad units specification: {e}"),
            ErrorKind::TooManyColumns(n) => {
                write!(f, "{n} columns is more than the reader accepts")
            }
            ErrorKind::Csv(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for Error {}
