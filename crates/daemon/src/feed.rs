//! The bounded hand-over from reader threads to the processing thread.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};

/// Identifies one byte stream (a serial port, a TCP connection, a UDP sender, a file, a
/// simulated device group).
pub type StreamId = u32;

/// What reader threads hand to the processing thread.
#[derive(Debug)]
pub enum Input {
    /// A stream started; `label` says what it is.
    Opened {
        /// The stream.
        stream: StreamId,
        /// Human-readable origin (`serial:/dev/ttyACM0`, `tcp 127.0.0.1:50312`, …).
        label: String,
    },
    /// Bytes as read.
    Bytes {
        /// The stream.
        stream: StreamId,
        /// Host receive time, s since the daemon started.
        host_time_s: f64,
        /// The bytes.
        data: Vec<u8>,
    },
    /// A stream ended (`reason` when it failed).
    Closed {
        /// The stream.
        stream: StreamId,
        /// Why, when it was not a normal end of stream.
        reason: Option<String>,
    },
    /// Something the user should know (a port retried, a permission problem).
    Notice(String),
}

/// The sending side shared by all readers: a bounded queue, counters of what a full queue
/// cost, the daemon's clock and its stop flag.
#[derive(Clone)]
pub struct Feed {
    tx: Sender<Input>,
    next_stream: Arc<AtomicU64>,
    /// Bytes dropped because the processing thread fell behind (live sources only).
    pub dropped_bytes: Arc<AtomicU64>,
    /// Chunks dropped for the same reason.
    pub dropped_chunks: Arc<AtomicU64>,
    start: Instant,
    stop: Arc<AtomicBool>,
}

impl Feed {
    /// A feed with room for `capacity` queued inputs.
    pub fn new(capacity: usize, stop: Arc<AtomicBool>) -> (Self, Receiver<Input>) {
        let (tx, rx) = bounded(capacity);
        (
            Self {
                tx,
                next_stream: Arc::new(AtomicU64::new(0)),
                dropped_bytes: Arc::new(AtomicU64::new(0)),
                dropped_chunks: Arc::new(AtomicU64::new(0)),
                start: Instant::now(),
                stop,
            },
            rx,
        )
    }

    /// The daemon's clock without the sending side (holding a `Feed` keeps the queue open).
    pub fn clock(&self) -> impl Fn() -> f64 + Clone + Send + 'static {
        let start = self.start;
        move || start.elapsed().as_secs_f64()
    }

    /// Seconds since the daemon started.
    pub fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// True once Ctrl-C/SIGTERM or the end of the run asked readers to stop.
    pub fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Registers a new stream and announces it.
    pub fn open(&self, label: String) -> StreamId {
        let id = self.next_stream.fetch_add(1, Ordering::Relaxed) as StreamId;
        let _ = self.tx.send(Input::Opened { stream: id, label });
        id
    }

    /// Hands over bytes from a live source: never blocks; a full queue drops the chunk and
    /// counts it, so a slow consumer cannot make the port's kernel buffer overflow unseen.
    pub fn live(&self, stream: StreamId, data: Vec<u8>) {
        let n = data.len() as u64;
        let input = Input::Bytes {
            stream,
            host_time_s: self.now_s(),
            data,
        };
        match self.tx.try_send(input) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                self.dropped_bytes.fetch_add(n, Ordering::Relaxed);
                self.dropped_chunks.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    /// Hands over bytes from a replayed or simulated source: waits for room (back-pressure
    /// instead of loss). Returns false when the processing side has gone.
    pub fn replay(&self, stream: StreamId, host_time_s: f64, data: Vec<u8>) -> bool {
        self.tx
            .send(Input::Bytes {
                stream,
                host_time_s,
                data,
            })
            .is_ok()
    }

    /// Announces the end of a stream.
    pub fn close(&self, stream: StreamId, reason: Option<String>) {
        let _ = self.tx.send(Input::Closed { stream, reason });
    }

    /// Passes a notice to the user.
    pub fn notice(&self, msg: String) {
        let _ = self.tx.send(Input::Notice(msg));
    }
}
