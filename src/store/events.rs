//! Live event writing for one test: [`EventWriter`].

use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use super::{Result, Store};
use crate::record::Event;

/// Events queued to the writer before [`EventWriter::send`] drops (the
/// executive records at most `exec::MAX_EVENTS` per test).
pub const EVENT_QUEUE: usize = 64;

/// An event with its position in the test.
type Queued = (u64, Event);

/// Writes the events of one running test as they happen, on its own thread
/// and connection, so that a killed process keeps them (the samples go
/// through the [`super::Recorder`]). The loop never waits: a full queue
/// drops the event here, and the session stores the complete list when the
/// test ends ([`Store::insert_events`]), so only a kill can lose one, and
/// then only one that was dropped. Events are rare (limit trips, mode
/// switches): one transaction each.
pub struct EventWriter {
    tx: Option<SyncSender<Queued>>,
    handle: Option<JoinHandle<()>>,
    next_seq: u64,
    dropped: u64,
}

impl EventWriter {
    /// Starts the writer for test `id` on the database at `path`.
    pub fn start(path: &Path, id: i64) -> Result<EventWriter> {
        let mut store = Store::open_rw(path, false)?;
        let (tx, rx): (SyncSender<Queued>, Receiver<Queued>) = sync_channel(EVENT_QUEUE);
        let handle = std::thread::Builder::new()
            .name("servotest-events".into())
            .spawn(move || {
                for (seq, e) in rx {
                    // A failed write is not fatal: the end of the test
                    // stores every event again.
                    let _ = store.append_event(id, seq, &e);
                }
            })
            .map_err(super::StoreError::Spawn)?;
        Ok(EventWriter {
            tx: Some(tx),
            handle: Some(handle),
            next_seq: 0,
            dropped: 0,
        })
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

    /// Waits for the queued events to be written; returns how many were dropped.
    pub fn finish(mut self) -> u64 {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        self.dropped
    }
}

impl Drop for EventWriter {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
