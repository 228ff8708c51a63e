//! Live cycle writing for one test: [`CycleWriter`], so a test of 10^6
//! cycles does not store its rows after the loop (about 3.7 s) and a test
//! that dies keeps them up to the last batch.
//!
//! The loop side never blocks and never allocates: rows go into one of
//! [`CYCLE_BUFFERS`] preallocated batches of [`CYCLE_BATCH`] rows, a full
//! batch is handed to the writer with `try_send`, and the writer hands the
//! emptied buffer back. With no buffer free the writer is given up, and
//! [`CycleWriter::finish`] leaves the rest to the session. After each batch
//! the writer adds the rows read back to the seal's `cycles` digest
//! ([`PartDigest`]). See docs/reference/record-internals.md, "Live cycle
//! rows".

use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use super::{DigestedPart, PartDigest, Result, Store};
use crate::record::CycleRow;

/// Rows per batch handed to the writer (one transaction each).
///
/// Why 4096: at 10 Hz a batch is about 7 minutes of test, short enough for
/// a crash to lose little, and a transaction of 4096 rows costs about 1/4096
/// of its commit per row.
pub const CYCLE_BATCH: usize = 4096;

/// Batches in flight (filling, queued, being written). Why 4: the writer
/// stores a batch in about 12 ms (3 µs a row) while the loop fills one in
/// about 80 ms at 5 M ticks/s; four buffers leave it three batches of slack.
pub const CYCLE_BUFFERS: usize = 4;

/// What the writer thread stored, from [`CycleWriter::finish`].
#[derive(Debug, Clone, Default)]
pub struct CyclesWritten {
    /// Cycles 1..=`through` are stored (0: none).
    pub through: u64,
    /// The seal's `cycles` digest over the stored rows read back, when it
    /// covers all of them (`digest.through() == through`).
    pub digest: Option<PartDigest>,
}

/// The loop's side of the live cycle writer.
pub struct CycleWriter {
    tx: Option<SyncSender<Vec<CycleRow>>>,
    free: Receiver<Vec<CycleRow>>,
    batch: Vec<CycleRow>,
    handle: Option<JoinHandle<CyclesWritten>>,
}

impl CycleWriter {
    /// Starts the writer for test `id` of the database at `path`.
    pub fn start(path: &Path, id: i64) -> Result<CycleWriter> {
        CycleWriter::start_with_buffers(path, id, CYCLE_BUFFERS)
    }

    /// [`CycleWriter::start`] with `buffers` batches in flight (tests: with
    /// one, the first full batch finds no free buffer and the writer is
    /// given up).
    pub fn start_with_buffers(path: &Path, id: i64, buffers: usize) -> Result<CycleWriter> {
        let buffers = buffers.max(1);
        let mut store = Store::open_rw(path, false)?;
        let (tx, rx): (SyncSender<Vec<CycleRow>>, Receiver<Vec<CycleRow>>) = sync_channel(buffers);
        let (back, free) = sync_channel(buffers);
        for _ in 1..buffers {
            let _ = back.try_send(Vec::with_capacity(CYCLE_BATCH));
        }
        let handle = std::thread::Builder::new()
            .name("servotest-cycles".into())
            .spawn(move || {
                let mut through = 0;
                let mut digest = Some(PartDigest::default());
                for mut rows in rx {
                    // Only contiguous rows (the loop sends them in order); a
                    // failed write ends the writer, the session stores the rest.
                    let contiguous = rows.first().is_some_and(|r| r.cycle == through + 1);
                    if !contiguous || store.append_cycles(id, &rows).is_err() {
                        break;
                    }
                    through = rows.last().map_or(through, |r| r.cycle);
                    // Read back what was stored and hash it for the seal; on
                    // an error the seal reads everything back itself.
                    if let Some(d) = &mut digest
                        && store
                            .extend_digest(DigestedPart::Cycles, id, d, through)
                            .is_err()
                    {
                        digest = None;
                    }
                    rows.clear();
                    let _ = back.try_send(rows);
                }
                CyclesWritten { through, digest }
            })
            .map_err(super::StoreError::Spawn)?;
        Ok(CycleWriter {
            tx: Some(tx),
            free,
            batch: Vec::with_capacity(CYCLE_BATCH),
            handle: Some(handle),
        })
    }

    /// Takes one closed cycle's row. Never blocks, never allocates.
    #[inline]
    pub fn push(&mut self, row: &CycleRow) {
        if self.tx.is_none() {
            return;
        }
        self.batch.push(*row);
        if self.batch.len() == CYCLE_BATCH {
            self.hand_over();
        }
    }

    /// Sends the full batch and takes a free buffer; with none free the
    /// writer is given up (module doc).
    #[cold]
    fn hand_over(&mut self) {
        match self.free.try_recv() {
            Ok(next) => {
                let full = std::mem::replace(&mut self.batch, next);
                if let Some(tx) = &self.tx
                    && tx.try_send(full).is_err()
                {
                    self.tx = None;
                }
            }
            Err(_) => self.tx = None,
        }
    }

    /// Sends what is left and waits for the writer: the cycles it stored.
    pub fn finish(mut self) -> CyclesWritten {
        if let Some(tx) = self.tx.take()
            && !self.batch.is_empty()
        {
            let _ = tx.send(std::mem::take(&mut self.batch));
        }
        self.handle
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default()
    }
}

impl Drop for CycleWriter {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
