//! The processing thread: every stream through its own `pipeline::Pipeline`, events to sinks.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::Result;
use crossbeam_channel::{Receiver, RecvTimeoutError};
use pipeline::{Event, Pipeline, PipelineConfig};

use super::config::{Notice, NoticeFn, NoticeKind};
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
    /// Called after each input and idle tick with every stream's state (the live tap's
    /// publication point); `last` once at the end, after [`Sink::finish`].
    fn publish(&mut self, _streams: &BTreeMap<StreamId, StreamState>, _last: bool) {}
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
    /// Told of every notice as it comes.
    pub on_notice: Option<NoticeFn>,
    last_tick: f64,
    events: Vec<Event>,
    first_bytes_s: Option<f64>,
    /// Inputs that took the processing thread longer than [`SLOW_INPUT_S`] to handle, from
    /// [`STEADY_AFTER_S`](super::station::STEADY_AFTER_S) after the first bytes (the start sets
    /// up every device).
    pub slow: SlowInputs,
}

/// Handling time (s) above which an input counts as slow: the latency goal is a p99 of 5 ms.
pub const SLOW_INPUT_S: f64 = 0.005;

/// Inputs slow to handle: a high latency with none of them was spent waiting for the core or
/// in the queue, not in the pipeline.
#[derive(Debug, Clone, Copy, Default)]
pub struct SlowInputs {
    /// How many.
    pub count: u64,
    /// The longest handling time, s.
    pub longest_s: f64,
    /// Host time of the longest one, s since the daemon started.
    pub longest_at_s: f64,
}

impl<S: Sink> Engine<S> {
    /// An engine feeding `sink`.
    pub fn new(sink: S) -> Self {
        Self {
            streams: BTreeMap::new(),
            sink,
            alive: true,
            notices: Vec::new(),
            on_notice: None,
            last_tick: 0.0,
            events: Vec::with_capacity(256),
            first_bytes_s: None,
            slow: SlowInputs::default(),
        }
    }

    fn notice(&mut self, msg: String) {
        if let Some(f) = &self.on_notice {
            f(&Notice {
                kind: NoticeKind::Source,
                text: msg.clone(),
            });
        }
        self.notices.push(msg);
    }

    fn publish(&mut self) {
        if self.alive {
            self.sink.publish(&self.streams, false);
        }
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
                let started = Instant::now();
                let mut events = std::mem::take(&mut self.events);
                events.clear();
                st.pipeline
                    .push(&data, host_time_s, &mut |e| events.push(e));
                self.each_sink(|s| s.raw(stream, host_time_s, &data));
                self.each_sink(|s| s.events(stream, host_time_s, &events));
                self.events = events;
                self.tick(host_time_s);
                self.each_sink(|s| s.end_of_input());
                self.publish();
                let took = started.elapsed().as_secs_f64();
                let first = *self.first_bytes_s.get_or_insert(host_time_s);
                if took > SLOW_INPUT_S && host_time_s >= first + super::station::STEADY_AFTER_S {
                    let slow = &mut self.slow;
                    slow.count += 1;
                    if took > slow.longest_s {
                        slow.longest_s = took;
                        slow.longest_at_s = host_time_s;
                    }
                }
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
                    self.publish();
                }
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
        // Whatever is still queued was received: process it before finishing.
        while let Ok(input) = rx.try_recv() {
            self.handle(input);
        }
    }

    /// Finishes the sink and has it publish its last; returns streams, sink and notices.
    pub fn finish(mut self) -> (BTreeMap<StreamId, StreamState>, S, Vec<String>) {
        self.each_sink(|s| s.finish());
        // Even after a sink error: subscribers are owed the end of the run.
        self.sink.publish(&self.streams, true);
        (self.streams, self.sink, self.notices)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sleeps in `raw` for the milliseconds given with an input's host time.
    struct Sleepy {
        slow_at: Vec<(f64, u64)>,
    }

    impl Sink for Sleepy {
        fn name(&self) -> &str {
            "sleepy"
        }
        fn raw(&mut self, _: StreamId, host_time_s: f64, _: &[u8]) -> Result<()> {
            if let Some(&(_, ms)) = self.slow_at.iter().find(|(t, _)| *t == host_time_s) {
                std::thread::sleep(Duration::from_millis(ms));
            }
            Ok(())
        }
        fn event(&mut self, _: StreamId, _: f64, _: &Event) -> Result<()> {
            Ok(())
        }
    }

    fn bytes(host_time_s: f64) -> Input {
        Input::Bytes {
            stream: 0,
            host_time_s,
            data: vec![0; 8],
        }
    }

    /// Slow inputs are counted from STEADY_AFTER_S after the first bytes on, with the longest
    /// one's time; the start's are not. (The start's is the slowest of all, so counting it
    /// would show as the longest; a busy test machine can only add counts, not remove them.)
    #[test]
    fn slow_inputs_are_counted_in_steady_state_only() {
        let mut e = Engine::new(Sleepy {
            slow_at: vec![(1.0, 80), (7.0, 40), (8.0, 20)],
        });
        e.handle(Input::Opened {
            stream: 0,
            label: "test".into(),
        });
        for t in [0.5, 1.0, 3.0, 6.0, 7.0, 7.5, 8.0, 9.0] {
            e.handle(bytes(t));
        }
        let s = e.slow;
        assert!(s.count >= 2, "{s:?}");
        assert_eq!(s.longest_at_s, 7.0, "{s:?}");
        assert!((0.040..0.080).contains(&s.longest_s), "{s:?}");
    }
}
