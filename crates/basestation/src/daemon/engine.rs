//! The processing thread: every stream through its own `pipeline::Pipeline`, events to sinks.

use std::collections::BTreeMap;
use std::time::Duration;

use anyhow::Result;
use crossbeam_channel::{Receiver, RecvTimeoutError};
use pipeline::{Event, Pipeline, PipelineConfig};

use super::feed::{Input, StreamId};

/// A consumer of the decoded stream (recorder, tracker, live statistics).
///
/// An error disables that sink only (loudly), never the pipeline: a full disk stops the
/// recording, not the live tracking.
pub trait Sink {
    /// Name used in messages.
    fn name(&self) -> &str;
    /// Raw bytes as they arrived, before decoding (for byte-exact recording).
    fn raw(&mut self, _stream: StreamId, _host_time_s: f64, _bytes: &[u8]) -> Result<()> {
        Ok(())
    }
    /// A stream opened; `label` says where its bytes come from (`serial:/dev/ttyACM0`, …).
    fn opened(&mut self, _stream: StreamId, _label: &str) -> Result<()> {
        Ok(())
    }
    /// One decoded event of `stream`.
    fn event(&mut self, stream: StreamId, host_time_s: f64, ev: &Event) -> Result<()>;
    /// The decoded events of one input, in order (a sink that looks ahead overrides this).
    fn events(&mut self, stream: StreamId, host_time_s: f64, evs: &[Event]) -> Result<()> {
        evs.iter()
            .try_for_each(|ev| self.event(stream, host_time_s, ev))
    }
    /// Called after each input's events: hand what was produced on (batching point).
    fn end_of_input(&mut self) -> Result<()> {
        Ok(())
    }
    /// Called at least every 100 ms of host time, for timers (recording flush).
    fn tick(&mut self, _host_time_s: f64) -> Result<()> {
        Ok(())
    }
    /// End of the run: flush and close.
    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}

/// One stream's decoder state and origin.
pub struct StreamState {
    /// What the stream is.
    pub label: String,
    /// Its receive path.
    pub pipeline: Pipeline,
    /// Why it ended, if it failed.
    pub closed: Option<Option<String>>,
}

/// The processing side of the daemon, feeding one sink (which may fan out).
pub struct Engine<S: Sink> {
    /// Streams by id.
    pub streams: BTreeMap<StreamId, StreamState>,
    sink: S,
    alive: bool,
    /// Notices shown to the user, in order.
    pub notices: Vec<String>,
    /// Whether notices are printed as they come.
    pub print_notices: bool,
    last_tick: f64,
    events: Vec<Event>,
}

impl<S: Sink> Engine<S> {
    /// An engine feeding `sink`.
    pub fn new(sink: S) -> Self {
        Self {
            streams: BTreeMap::new(),
            sink,
            alive: true,
            notices: Vec::new(),
            print_notices: true,
            last_tick: 0.0,
            events: Vec::with_capacity(256),
        }
    }

    fn notice(&mut self, msg: String) {
        if self.print_notices {
            eprintln!("basestation: {msg}");
        }
        self.notices.push(msg);
    }

    fn each_sink(&mut self, mut f: impl FnMut(&mut S) -> Result<()>) {
        if self.alive
            && let Err(e) = f(&mut self.sink)
        {
            self.alive = false;
            let msg = format!("{} stopped: {e:#}", self.sink.name());
            self.notice(format!("ERROR: {msg} (the live pipeline goes on)"));
        }
    }

    /// Handles one input.
    pub fn handle(&mut self, input: Input) {
        match input {
            Input::Opened { stream, label } => {
                self.each_sink(|s| s.opened(stream, &label));
                self.streams.insert(
                    stream,
                    StreamState {
                        label,
                        pipeline: Pipeline::new(PipelineConfig::default()),
                        closed: None,
                    },
                );
            }
            Input::Bytes {
                stream,
                host_time_s,
                data,
            } => {
                let Some(st) = self.streams.get_mut(&stream) else {
                    return;
                };
                let mut events = std::mem::take(&mut self.events);
                events.clear();
                st.pipeline
                    .push(&data, host_time_s, &mut |e| events.push(e));
                self.each_sink(|s| s.raw(stream, host_time_s, &data));
                self.each_sink(|s| s.events(stream, host_time_s, &events));
                self.events = events;
                self.tick(host_time_s);
                self.each_sink(|s| s.end_of_input());
            }
            Input::Closed { stream, reason } => {
                if let Some(st) = self.streams.get_mut(&stream) {
                    st.closed = Some(reason.clone());
                    if let Some(r) = reason {
                        let label = st.label.clone();
                        self.notice(format!("{label}: closed: {r}"));
                    }
                }
            }
            Input::Notice(msg) => self.notice(msg),
        }
    }

    /// Runs timers of the sinks.
    pub fn tick(&mut self, host_time_s: f64) {
        if host_time_s - self.last_tick >= 0.1 {
            self.last_tick = host_time_s;
            self.each_sink(|s| s.tick(host_time_s));
        }
    }

    /// Processes inputs until every sender has gone or `keep_going` returns false.
    pub fn run(
        &mut self,
        rx: &Receiver<Input>,
        now_s: impl Fn() -> f64,
        keep_going: impl Fn() -> bool,
    ) {
        while keep_going() {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(input) => self.handle(input),
                Err(RecvTimeoutError::Timeout) => {
                    self.tick(now_s());
                    self.each_sink(|s| s.end_of_input());
                }
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        // Whatever is still queued was received: process it before finishing.
        while let Ok(input) = rx.try_recv() {
            self.handle(input);
        }
    }

    /// Finishes the sink; returns streams, sink and notices.
    pub fn finish(mut self) -> (BTreeMap<StreamId, StreamState>, S, Vec<String>) {
        self.each_sink(|s| s.finish());
        (self.streams, self.sink, self.notices)
    }
}
