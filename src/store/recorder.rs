//! Background sample recording for one test: [`Recorder`].

use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::{Result, Store, StoreError};
use crate::record::Sample;

/// Chunks the queue to the writer holds before [`Recorder::push`] blocks
/// (or [`Recorder::push_nonblocking`] drops).
pub const QUEUE_CHUNKS: usize = 8;

/// [`Recorder::tick_flush`] sends a partial chunk this long after the last send.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(500);

/// What a [`Recorder`] did, from [`Recorder::finish`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecorderStats {
    /// Rows committed to the database.
    pub rows_written: u64,
    /// Rows dropped: by [`Recorder::push_nonblocking`] because the queue was
    /// full, or after the writer failed.
    pub rows_dropped: u64,
    /// Transactions committed (one per chunk sent).
    pub commits: u64,
}

/// What the writer thread reports when it ends normally.
struct WriterStats {
    rows: u64,
    commits: u64,
}

/// Writes the samples of one test on a background thread.
///
/// The control loop owns a [`Recorder`]; a writer thread owns its own
/// [`Store`] connection on the same database. Samples go into a preallocated
/// chunk (a `Vec<Sample>` with capacity `chunk_rows`); a full chunk is sent
/// over a bounded channel of [`QUEUE_CHUNKS`] chunks to the writer, which
/// inserts it in one transaction (one chunk = one commit) and sends the
/// emptied `Vec` back for reuse. All `QUEUE_CHUNKS + 2` chunks are allocated
/// in [`Recorder::start`], so the loop side allocates nothing afterwards.
///
/// Why `QUEUE_CHUNKS + 2` is always enough: a chunk is in exactly one place
/// (the loop, the queue, the writer, the return channel). Right after the
/// loop has sent a chunk, at most `QUEUE_CHUNKS` are queued and one is with
/// the writer, so at least one is waiting in the return channel.
///
/// Commit cadence: the loop calls [`Recorder::tick_flush`] with the current
/// time (cheap: one comparison). If more than [`FLUSH_INTERVAL`] (0.5 s) has
/// passed since the last chunk was sent, the partial chunk is sent too. As
/// the writer commits every chunk it receives, samples flowing at any rate
/// are committed within about a second of wall time (0.5 s plus the time to
/// write the chunks queued before it).
///
/// Two ways to push: [`Recorder::push`] blocks while the queue is full
/// (simulated rigs: complete, deterministic records), and
/// [`Recorder::push_nonblocking`] drops and counts the sample instead (real
/// rigs: the loop never waits for the disk).
///
/// Memory: `(QUEUE_CHUNKS + 2) * chunk_rows` samples of 96 bytes (3.9 MB
/// for 4096-row chunks).
///
/// A writer error (for example a duplicate tick) ends the writer thread;
/// later pushes count their samples as dropped, and [`Recorder::finish`]
/// returns the error. Dropping a `Recorder` without `finish` still writes
/// what it holds and waits for the writer (so an unwinding loop keeps its
/// samples), but discards the statistics and any error.
#[derive(Debug)]
pub struct Recorder {
    chunk: Vec<Sample>,
    chunk_rows: usize,
    /// `None` once finished (or after the writer hung up).
    full_tx: Option<SyncSender<Vec<Sample>>>,
    empty_rx: Receiver<Vec<Sample>>,
    writer: Option<JoinHandle<Result<WriterStats>>>,
    dropped: u64,
    last_send: Instant,
}

impl Recorder {
    /// Opens the database at `path` on a new connection (without marking
    /// `running` tests interrupted: `test_id` is one), checks that test
    /// `test_id` exists, and starts the writer thread. `chunk_rows` (at
    /// least 1; 4096 is a good size) rows are written per transaction.
    pub fn start(path: &Path, test_id: i64, chunk_rows: usize) -> Result<Recorder> {
        let mut store = Store::open_rw(path, false)?;
        store.require_test(test_id)?;
        let chunk_rows = chunk_rows.max(1);
        let pool = QUEUE_CHUNKS + 2;
        let (full_tx, full_rx) = sync_channel::<Vec<Sample>>(QUEUE_CHUNKS);
        let (empty_tx, empty_rx) = sync_channel::<Vec<Sample>>(pool);
        for _ in 1..pool {
            // Cannot fail: the channel has room for the whole pool and
            // `empty_rx` is alive.
            let _ = empty_tx.try_send(Vec::with_capacity(chunk_rows));
        }
        let writer = std::thread::Builder::new()
            .name(format!("recorder-{test_id}"))
            .spawn(move || {
                let mut stats = WriterStats {
                    rows: 0,
                    commits: 0,
                };
                for mut chunk in full_rx {
                    store.insert_samples(test_id, &chunk)?;
                    stats.rows += chunk.len() as u64;
                    stats.commits += 1;
                    chunk.clear();
                    // Full only if the loop had to allocate extra chunks.
                    let _ = empty_tx.try_send(chunk);
                }
                Ok(stats)
            })
            .map_err(StoreError::Spawn)?;
        Ok(Recorder {
            chunk: Vec::with_capacity(chunk_rows),
            chunk_rows,
            full_tx: Some(full_tx),
            empty_rx,
            writer: Some(writer),
            dropped: 0,
            last_send: Instant::now(),
        })
    }

    /// Records `s`, blocking while the writer's queue is full.
    pub fn push(&mut self, s: Sample) {
        if self.chunk.len() >= self.chunk_rows {
            self.send(true);
        }
        self.store(s);
    }

    /// Records `s` if there is room; when the chunk is full and the queue
    /// too, drops `s`, counts it and returns `false`. Never blocks.
    pub fn push_nonblocking(&mut self, s: Sample) -> bool {
        if self.chunk.len() >= self.chunk_rows && !self.send(false) {
            self.dropped += 1;
            return false;
        }
        self.store(s)
    }

    /// Sends the partial chunk if more than [`FLUSH_INTERVAL`] has passed
    /// since the last send, so it is committed soon. Call it every tick (or
    /// every few ticks) with the current time; it never blocks.
    pub fn tick_flush(&mut self, now: Instant) {
        if !self.chunk.is_empty() && now.saturating_duration_since(self.last_send) > FLUSH_INTERVAL
        {
            self.send(false);
        }
    }

    /// Rows dropped so far (see [`RecorderStats::rows_dropped`]).
    pub fn rows_dropped(&self) -> u64 {
        self.dropped
    }

    /// Sends what is left, waits for the writer to commit everything and
    /// returns the statistics, or the writer's error.
    pub fn finish(mut self) -> Result<RecorderStats> {
        let joined = self.shut_down();
        let stats = joined.ok_or(StoreError::RecorderPanicked)??;
        Ok(RecorderStats {
            rows_written: stats.rows,
            rows_dropped: self.dropped,
            commits: stats.commits,
        })
    }

    /// Puts `s` in the current chunk, or counts it dropped if the writer is gone.
    fn store(&mut self, s: Sample) -> bool {
        if self.full_tx.is_none() {
            self.dropped += 1;
            return false;
        }
        self.chunk.push(s);
        true
    }

    /// Sends the current chunk (blocking or not) and takes an empty one.
    /// Returns `false` if the chunk is still here: queue full (non-blocking)
    /// or writer gone (then its rows are counted dropped).
    fn send(&mut self, block: bool) -> bool {
        let Some(tx) = &self.full_tx else {
            return false;
        };
        // `Vec::new` does not allocate; the chunk comes back if refused.
        let chunk = std::mem::take(&mut self.chunk);
        let sent = if block {
            tx.send(chunk).map_err(|e| TrySendError::Disconnected(e.0))
        } else {
            tx.try_send(chunk)
        };
        match sent {
            Ok(()) => {
                // Never empty (see the module doc); allocating beats losing data.
                self.chunk = self
                    .empty_rx
                    .try_recv()
                    .unwrap_or_else(|_| Vec::with_capacity(self.chunk_rows));
                self.last_send = Instant::now();
                true
            }
            Err(TrySendError::Full(chunk)) => {
                self.chunk = chunk;
                false
            }
            Err(TrySendError::Disconnected(mut chunk)) => {
                self.dropped += chunk.len() as u64;
                chunk.clear();
                self.chunk = chunk;
                self.full_tx = None;
                false
            }
        }
    }

    /// Sends the partial chunk, closes the queue and joins the writer.
    /// `None` if there is no writer any more or it panicked.
    fn shut_down(&mut self) -> Option<Result<WriterStats>> {
        if !self.chunk.is_empty() {
            self.send(true);
        }
        self.full_tx = None;
        self.writer.take()?.join().ok()
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.shut_down();
    }
}
