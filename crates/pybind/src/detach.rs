//! Long computations without the GIL, interruptible by Ctrl-C.
//!
//! The work runs detached from the interpreter so that other Python threads go on meanwhile.
//! Between chunks it asks [`Checkpoint::stop`], which re-attaches at most every
//! [`CHECK_EVERY`] to run Python's signal handlers: a pending KeyboardInterrupt (or any
//! exception a handler raises) ends the work at the next chunk and is raised from the call.

use std::time::{Duration, Instant};

use pyo3::prelude::*;

/// How often a detached computation looks for a pending signal.
pub(crate) const CHECK_EVERY: Duration = Duration::from_millis(50);

/// Handed to detached work; see the [module docs](self).
pub(crate) struct Checkpoint {
    next: Instant,
    raised: Option<PyErr>,
}

impl Checkpoint {
    fn new() -> Self {
        Self {
            next: Instant::now() + CHECK_EVERY,
            raised: None,
        }
    }

    /// Whether the work should stop now (a signal handler raised).
    pub(crate) fn stop(&mut self) -> bool {
        if self.raised.is_some() {
            return true;
        }
        let now = Instant::now();
        if now < self.next {
            return false;
        }
        self.next = now + CHECK_EVERY;
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            self.raised = Some(e);
        }
        self.raised.is_some()
    }
}

/// Runs `work` detached; the exception a signal handler raised wins over `work`'s result.
pub(crate) fn detached<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&mut Checkpoint) -> PyResult<T> + Send,
{
    let (result, raised) = py.detach(|| {
        let mut cp = Checkpoint::new();
        let r = work(&mut cp);
        (r, cp.raised)
    });
    match raised {
        Some(e) => Err(e),
        None => result,
    }
}
