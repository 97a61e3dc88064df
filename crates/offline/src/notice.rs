//! Notes and warnings an operation gives while it runs.
//!
//! Operations never print: they hand each notice to a callback as it arises, so a console shows
//! it at the same moment (also when the operation fails afterwards) and bindings can collect it.

use std::fmt;

/// How much a notice matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Information the user may want (e.g. a section that does not apply to this input).
    Note,
    /// Something that may make the result less trustworthy (clamped drift, unobservable terms).
    Warning,
}

/// One note or warning, in words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Notice {
    /// Note or warning.
    pub level: Level,
    /// What happened, without the `note:`/`warning:` prefix.
    pub text: String,
}

impl Notice {
    /// A note.
    pub fn note(text: impl Into<String>) -> Self {
        Self {
            level: Level::Note,
            text: text.into(),
        }
    }

    /// A warning.
    pub fn warning(text: impl Into<String>) -> Self {
        Self {
            level: Level::Warning,
            text: text.into(),
        }
    }
}

/// `note: …` or `warning: …`, as a console shows it.
impl fmt::Display for Notice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.level {
            Level::Note => write!(f, "note: {}", self.text),
            Level::Warning => write!(f, "warning: {}", self.text),
        }
    }
}

/// The callback an operation hands its notices to.
pub type Notify<'a> = &'a mut dyn FnMut(Notice);

/// A callback that drops every notice.
pub fn ignore(_: Notice) {}
