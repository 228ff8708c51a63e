//! The run's event log: preallocated, never reallocating in the loop, and
//! handed to the sink as events happen.

use crate::record::{Event, EventKind, SampleSink};

/// Most events a run records (preallocated; later ones are counted only).
pub const MAX_EVENTS: usize = 256;

/// The events of one run, in order, and how many were handed to the sink.
#[derive(Debug)]
pub(super) struct EventLog {
    events: Vec<Event>,
    dropped: u64,
    sent: usize,
}

impl EventLog {
    pub(super) fn new() -> EventLog {
        EventLog {
            events: Vec::with_capacity(MAX_EVENTS),
            dropped: 0,
            sent: 0,
        }
    }

    /// Records an event if there is room (the vector never reallocates);
    /// otherwise counts it.
    pub(super) fn note(&mut self, tick: u64, t_s: f64, kind: EventKind, detail: String) {
        if self.events.len() < self.events.capacity() {
            self.events.push(Event {
                tick,
                t_s,
                kind,
                detail,
            });
        } else {
            self.dropped += 1;
        }
    }

    /// Hands the events not yet sent to `sink`.
    pub(super) fn send<S: SampleSink>(&mut self, sink: &mut S) {
        for e in &self.events[self.sent..] {
            sink.event(e);
        }
        self.sent = self.events.len();
    }

    /// Events that did not fit.
    pub(super) fn dropped(&self) -> u64 {
        self.dropped
    }

    /// All recorded events.
    pub(super) fn into_events(self) -> Vec<Event> {
        self.events
    }
}
