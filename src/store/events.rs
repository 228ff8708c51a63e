//! Live event writing for one test: [`EventWriter`], the loop's side, and
//! the queue the recorder's writer thread drains.

use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError, sync_channel};

use super::Store;
use crate::record::Event;

/// Events queued to the writer before [`EventWriter::send`] drops one: as
/// many as the executive records in a test (`exec::MAX_EVENTS`), so the
/// queue never drops one while the writer lives.
pub const EVENT_QUEUE: usize = 256;

/// An event with its position in the test.
type Queued = (u64, Event);

/// Sends the events of one running test, as they happen, to the
/// recorder's writer thread (its connection; [`super::Recorder::start_with_events`]),
/// which stores each in its own transaction between sample chunks, so that
/// a killed process keeps them. The loop never waits: a full queue or a
/// writer that stopped drops the event here, and the session stores the
/// events the writer did not when the test ends
/// ([`Store::complete_events`]): every event is written once.
pub struct EventWriter {
    tx: Option<SyncSender<Queued>>,
    next_seq: u64,
    dropped: u64,
}

/// The writer thread's side of an [`EventWriter`].
pub(super) struct EventQueue(Receiver<Queued>);

impl EventWriter {
    /// A writer and the queue it fills.
    pub(super) fn channel() -> (EventWriter, EventQueue) {
        let (tx, rx) = sync_channel(EVENT_QUEUE);
        let w = EventWriter {
            tx: Some(tx),
            next_seq: 0,
            dropped: 0,
        };
        (w, EventQueue(rx))
    }

    /// Queues `e` (the next in order) without waiting.
    pub fn send(&mut self, e: &Event) {
        let seq = self.next_seq;
        self.next_seq += 1;
        if let Some(tx) = &self.tx {
            match tx.try_send((seq, e.clone())) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    self.dropped += 1
                }
            }
        }
    }

    /// Closes the queue (the writer stores what is in it before the
    /// recorder finishes); returns how many events were dropped.
    pub fn finish(mut self) -> u64 {
        self.tx.take();
        self.dropped
    }
}

impl EventQueue {
    /// Stores the events queued so far for test `id`, each in its own
    /// transaction (events are rare: limit trips, mode switches). A failed
    /// write is not fatal: the end of the test stores the events missing.
    pub(super) fn drain(&self, store: &mut Store, id: i64) {
        loop {
            match self.0.try_recv() {
                Ok((seq, e)) => {
                    let _ = store.append_event(id, seq, &e);
                }
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => return,
            }
        }
    }
}
