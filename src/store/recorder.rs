//! Background sample recording for one test: [`Recorder`]. Its writer
//! thread also stores the test's events ([`Recorder::start_with_events`]).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::events::EventQueue;
use super::{DecimationRange, DigestedPart, EventWriter, PartDigest, Result, Store, StoreError};
use crate::record::Sample;

/// Rows per chunk (one chunk = one transaction) that the session uses:
/// 16 384 rather than 4096, as fewer, larger commits cost less CPU per row
/// (docs/reference/record-internals.md, "The recorder's constants";
/// figures in docs/performance.md).
pub const CHUNK_ROWS: usize = 16_384;

/// Chunks the queue to the writer holds before [`Recorder::push`] starts to
/// decimate: 8 keeps a test of up to about 10^5 samples undecimated (so
/// same-seed runs stay byte-identical), for 15.7 MB allocated once per
/// test. See docs/reference/record-internals.md, "The recorder's constants".
pub const QUEUE_CHUNKS: usize = 8;

/// How often the writer tries a chunk that found the database locked past
/// the busy timeout before it gives up (and the test is aborted).
pub const LOCKED_RETRIES: u32 = 3;

/// [`Recorder::tick_flush`] sends a partial chunk this long after the last send.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(500);

/// What a [`Recorder`] did, from [`Recorder::finish`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecorderStats {
    /// Rows committed to the database.
    pub rows_written: u64,
    /// Rows dropped after the writer failed (nothing else drops rows).
    pub rows_dropped: u64,
    /// Rows skipped by decimation because the writer fell behind; the
    /// `decimation` table says which tick ranges and by what factor.
    pub rows_skipped: u64,
    /// The largest decimation factor used (1: none).
    pub max_factor: u64,
    /// Transactions committed (one per chunk sent).
    pub commits: u64,
}

/// One chunk: rows kept, and how they were picked from the samples offered.
#[derive(Debug)]
struct Chunk {
    rows: Vec<Sample>,
    /// Every `factor`-th sample offered while this chunk was filled is in
    /// `rows` (offered samples number 0, factor, 2 factor, ...).
    factor: u64,
    /// Samples offered to this chunk (kept or skipped).
    offered: u64,
    /// Tick of the first and last sample offered.
    first_tick: u64,
    last_tick: u64,
}

impl Chunk {
    fn new(rows: Vec<Sample>, factor: u64) -> Chunk {
        Chunk {
            rows,
            factor,
            offered: 0,
            first_tick: 0,
            last_tick: 0,
        }
    }

    /// The decimation record of this chunk, if it skipped anything.
    fn decimation(&self) -> Option<DecimationRange> {
        let kept = self.rows.len() as u64;
        (self.factor > 1 && self.offered > kept).then_some(DecimationRange {
            first_tick: self.first_tick,
            last_tick: self.last_tick,
            factor: self.factor,
            rows_kept: kept,
            rows_skipped: self.offered - kept,
        })
    }

    /// Keeps every other row and doubles the factor: the rows left are the
    /// offered samples number 0, 2 factor, 4 factor, ..., so the chunk stays
    /// uniformly decimated. No allocation.
    fn halve(&mut self) {
        let mut i = 0usize;
        self.rows.retain(|_| {
            i += 1;
            i % 2 == 1
        });
        self.factor = self.factor.saturating_mul(2);
    }
}

/// What the writer thread reports when it ends normally.
struct WriterStats {
    rows: u64,
    skipped: u64,
    max_factor: u64,
    commits: u64,
    /// The seal's `samples` digest over the stored rows read back, while
    /// they arrived in tick order (none once a chunk did not).
    digest: Option<PartDigest>,
}

/// Writes the samples of one test on a background thread; the control loop
/// never waits for it. Preallocated chunks ([`Recorder::start`]) go over a
/// bounded queue of [`QUEUE_CHUNKS`] to a writer that commits each in one
/// transaction; with the queue full [`Recorder::push`] decimates and records
/// a [`DecimationRange`]; [`Recorder::tick_flush`] sends a partial chunk
/// after [`FLUSH_INTERVAL`]. How: docs/architecture.md, "The recorder never
/// waits", and docs/reference/record-internals.md.
#[derive(Debug)]
pub struct Recorder {
    chunk: Chunk,
    chunk_rows: usize,
    queue_chunks: u64,
    /// `None` once finished (or after the writer hung up).
    full_tx: Option<SyncSender<Chunk>>,
    empty_rx: Receiver<Vec<Sample>>,
    writer: Option<JoinHandle<Result<WriterStats>>>,
    /// Chunks sent, and chunks the writer has committed (its counter).
    sent: u64,
    committed: Arc<AtomicU64>,
    /// Set by the writer thread when it stops on an error ([`Recorder::failed`]).
    failed: Arc<AtomicBool>,
    dropped: u64,
    last_send: Instant,
}

impl Recorder {
    /// Opens the database at `path` on a new connection (without marking
    /// `running` tests interrupted: `test_id` is one), checks that test
    /// `test_id` exists, and starts the writer thread. `chunk_rows` (at
    /// least 1; [`CHUNK_ROWS`] is a good size) rows are written per
    /// transaction, with a queue of [`QUEUE_CHUNKS`] chunks.
    pub fn start(path: &Path, test_id: i64, chunk_rows: usize) -> Result<Recorder> {
        Recorder::start_with_queue(path, test_id, chunk_rows, QUEUE_CHUNKS)
    }

    /// [`Recorder::start`] with a queue of `queue_chunks` (at least 1)
    /// chunks instead of [`QUEUE_CHUNKS`].
    pub fn start_with_queue(
        path: &Path,
        test_id: i64,
        chunk_rows: usize,
        queue_chunks: usize,
    ) -> Result<Recorder> {
        Recorder::spawn(path, test_id, chunk_rows, queue_chunks, None)
    }

    /// [`Recorder::start`], and the [`EventWriter`] whose events the same
    /// writer thread and connection store while the test runs (between
    /// chunks, and at least every [`FLUSH_INTERVAL`]).
    pub fn start_with_events(
        path: &Path,
        test_id: i64,
        chunk_rows: usize,
    ) -> Result<(Recorder, EventWriter)> {
        let (events, queue) = EventWriter::channel();
        let rec = Recorder::spawn(path, test_id, chunk_rows, QUEUE_CHUNKS, Some(queue))?;
        Ok((rec, events))
    }

    fn spawn(
        path: &Path,
        test_id: i64,
        chunk_rows: usize,
        queue_chunks: usize,
        events: Option<EventQueue>,
    ) -> Result<Recorder> {
        let store = Store::open_rw(path, false)?;
        store.require_test(test_id)?;
        store.tune_for_bulk_insert()?;
        let chunk_rows = chunk_rows.max(1);
        let queue_chunks = queue_chunks.max(1);
        let pool = queue_chunks + 2;
        let (full_tx, full_rx) = sync_channel::<Chunk>(queue_chunks);
        let (empty_tx, empty_rx) = sync_channel::<Vec<Sample>>(pool);
        for _ in 1..pool {
            // Cannot fail: the channel has room for the whole pool and
            // `empty_rx` is alive.
            let _ = empty_tx.try_send(Vec::with_capacity(chunk_rows));
        }
        let committed = Arc::new(AtomicU64::new(0));
        let failed = Arc::new(AtomicBool::new(false));
        let writer = {
            let (done, failed) = (Arc::clone(&committed), Arc::clone(&failed));
            let file = FileIdentity::of(path);
            let path = path.to_path_buf();
            std::thread::Builder::new()
                .name(format!("recorder-{test_id}"))
                .spawn(move || {
                    let queues = Queues {
                        full_rx,
                        empty_tx,
                        events,
                    };
                    let r = write_chunks(store, test_id, queues, &done, &file, &path);
                    if r.is_err() {
                        // Seen by the control loop at its next tick.
                        failed.store(true, Ordering::Release);
                    }
                    r
                })
        }
        .map_err(StoreError::Spawn)?;
        Ok(Recorder {
            chunk: Chunk::new(Vec::with_capacity(chunk_rows), 1),
            chunk_rows,
            queue_chunks: queue_chunks as u64,
            full_tx: Some(full_tx),
            empty_rx,
            writer: Some(writer),
            sent: 0,
            committed,
            failed,
            dropped: 0,
            last_send: Instant::now(),
        })
    }

    /// True once the writer has stopped on an error (database full, locked
    /// past the retries, deleted): nothing more will be stored. One atomic
    /// load, for the control loop to check every tick.
    #[inline]
    pub fn failed(&self) -> bool {
        self.full_tx.is_none() || self.failed.load(Ordering::Acquire)
    }

    /// Records `s` (or skips it, by decimation). Never blocks and never
    /// allocates: see the type's documentation.
    pub fn push(&mut self, s: Sample) {
        if self.full_tx.is_none() {
            self.dropped += 1;
            return;
        }
        if self.is_kept() && self.chunk.rows.len() >= self.chunk_rows && !self.send(false) {
            if self.full_tx.is_none() {
                self.dropped += 1;
                return;
            }
            // Queue full: thin the chunk out until `s` is skipped or fits.
            // Ends: with one row left, a factor above `offered` skips `s`.
            while self.is_kept() && self.chunk.rows.len() >= self.chunk_rows {
                self.chunk.halve();
            }
        } else if self.chunk.factor > 1
            && self.is_kept()
            && self.sent == self.committed.load(Ordering::Acquire)
        {
            // Decimating, and the writer has committed everything: send the
            // partial chunk now so that the next one starts at factor 1
            // (one atomic load per kept sample, only while decimating).
            if !self.send(false) && self.full_tx.is_none() {
                self.dropped += 1;
                return;
            }
        }
        self.offer(s);
    }

    /// Records `s`, waiting while the queue is full; never decimates. For
    /// bulk imports and the ingest benchmark, which want every row and can
    /// wait: the control loop uses [`Recorder::push`].
    pub fn push_blocking(&mut self, s: Sample) {
        if self.full_tx.is_none() {
            self.dropped += 1;
            return;
        }
        if self.is_kept() && self.chunk.rows.len() >= self.chunk_rows && !self.send(true) {
            self.dropped += 1; // the writer is gone
            return;
        }
        self.offer(s);
    }

    /// Sends the partial chunk if more than [`FLUSH_INTERVAL`] has passed
    /// since the last send, so it is committed soon. Call it every tick (or
    /// every few ticks) with the current time; it never blocks.
    pub fn tick_flush(&mut self, now: Instant) {
        if !self.chunk.rows.is_empty()
            && now.saturating_duration_since(self.last_send) > FLUSH_INTERVAL
        {
            self.send(false);
        }
    }

    /// The decimation factor of the chunk being filled (1: every sample kept).
    pub fn factor(&self) -> u64 {
        self.chunk.factor
    }

    /// Sends what is left, waits for the writer to commit everything and
    /// returns the statistics, or the writer's error.
    pub fn finish(self) -> Result<RecorderStats> {
        self.finish_with_digest().map(|(stats, _)| stats)
    }

    /// [`Recorder::finish`], and the seal's `samples` digest of the rows
    /// the writer stored and read back, when they came in tick order
    /// (every run but one whose failure flushed the ring out of order).
    pub fn finish_with_digest(mut self) -> Result<(RecorderStats, Option<PartDigest>)> {
        let joined = self.shut_down();
        let stats = joined.ok_or(StoreError::RecorderPanicked)??;
        Ok((
            RecorderStats {
                rows_written: stats.rows,
                rows_dropped: self.dropped,
                rows_skipped: stats.skipped,
                max_factor: stats.max_factor,
                commits: stats.commits,
            },
            stats.digest,
        ))
    }

    /// Whether the next sample offered to the current chunk is one to keep.
    #[inline]
    fn is_kept(&self) -> bool {
        self.chunk.offered.is_multiple_of(self.chunk.factor)
    }

    /// Offers `s` to the current chunk, which has room if `s` is kept.
    #[inline]
    fn offer(&mut self, s: Sample) {
        let keep = self.is_kept();
        let c = &mut self.chunk;
        if c.offered == 0 {
            c.first_tick = s.tick;
        }
        c.offered += 1;
        c.last_tick = s.tick;
        if keep {
            c.rows.push(s);
        }
    }

    /// Sends the current chunk (blocking or not) and takes an empty one.
    /// Returns `false` if the chunk is still here: queue full (non-blocking)
    /// or writer gone (then its rows are counted dropped).
    fn send(&mut self, block: bool) -> bool {
        let Some(tx) = &self.full_tx else {
            return false;
        };
        let factor = self.chunk.factor;
        // Chunks ahead of this one, queued or being written (read before
        // sending: afterwards the writer may already have committed it).
        let backlog = self.sent - self.committed.load(Ordering::Acquire);
        // `Vec::new` does not allocate; the chunk comes back if refused.
        let chunk = std::mem::replace(&mut self.chunk, Chunk::new(Vec::new(), factor));
        let sent = if block {
            tx.send(chunk).map_err(|e| TrySendError::Disconnected(e.0))
        } else {
            tx.try_send(chunk)
        };
        match sent {
            Ok(()) => {
                self.sent += 1;
                // Caught up (queue at most half full): back to every sample.
                let factor = if 2 * backlog <= self.queue_chunks {
                    1
                } else {
                    factor
                };
                // Never empty (see the type's doc); allocating beats losing data.
                let rows = self
                    .empty_rx
                    .try_recv()
                    .unwrap_or_else(|_| Vec::with_capacity(self.chunk_rows));
                self.chunk = Chunk::new(rows, factor);
                self.last_send = Instant::now();
                true
            }
            Err(TrySendError::Full(chunk)) => {
                self.chunk = chunk;
                false
            }
            Err(TrySendError::Disconnected(mut chunk)) => {
                self.dropped += chunk.rows.len() as u64;
                chunk.rows.clear();
                self.chunk = chunk;
                self.full_tx = None;
                false
            }
        }
    }

    /// Sends the partial chunk, closes the queue and joins the writer.
    /// `None` if there is no writer any more or it panicked.
    fn shut_down(&mut self) -> Option<Result<WriterStats>> {
        if self.chunk.offered > 0 {
            self.send(true);
        }
        self.full_tx = None;
        self.writer.take()?.join().ok()
    }
}

/// Which file a path names (device and inode on Unix), to notice a database
/// deleted or replaced during the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FileIdentity(Option<(u64, u64)>);

impl FileIdentity {
    fn of(path: &Path) -> FileIdentity {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            FileIdentity(std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino())))
        }
        #[cfg(not(unix))]
        {
            FileIdentity(std::fs::metadata(path).ok().map(|_| (0, 0)))
        }
    }
}

/// What the writer thread receives from the loop: full chunks (and sends
/// back emptied ones), and the test's events if it stores them.
struct Queues {
    full_rx: Receiver<Chunk>,
    empty_tx: SyncSender<Vec<Sample>>,
    events: Option<EventQueue>,
}

/// The writer thread: commits each chunk it receives (one transaction per
/// chunk, retrying a lock [`LOCKED_RETRIES`] times) and, after each commit
/// and at least every [`FLUSH_INTERVAL`], stores the events queued and
/// checks that the database file is still the one it opened.
fn write_chunks(
    mut store: Store,
    test_id: i64,
    queues: Queues,
    done: &AtomicU64,
    file: &FileIdentity,
    path: &Path,
) -> Result<WriterStats> {
    let mut stats = WriterStats {
        rows: 0,
        skipped: 0,
        max_factor: 1,
        commits: 0,
        digest: Some(PartDigest::default()),
    };
    // The decimation range the previous chunk wrote, if any (its first
    // tick is the key to merge into).
    let mut open: Option<DecimationRange> = None;
    let Queues {
        full_rx,
        empty_tx,
        events,
    } = queues;
    loop {
        let chunk = match full_rx.recv_timeout(FLUSH_INTERVAL) {
            Ok(c) => Some(c),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => None,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        };
        if let Some(q) = &events {
            q.drain(&mut store, test_id);
        }
        if FileIdentity::of(path) != *file {
            return Err(StoreError::Deleted {
                path: path.to_path_buf(),
            });
        }
        let Some(chunk) = chunk else { continue };
        let dec = chunk.decimation();
        let merge = match (&open, &dec) {
            (Some(o), Some(d)) if o.factor == d.factor => Some(o.first_tick),
            _ => None,
        };
        // Another writer holding the lock past the busy timeout: retry
        // (the loop does not wait meanwhile; the queue fills and decimation
        // takes over). Past the retries the error ends the writer and the
        // control loop stops the test.
        let mut tries = 1;
        loop {
            match store.insert_chunk(test_id, &chunk.rows, dec.as_ref(), merge) {
                Err(StoreError::Locked { .. }) if tries < LOCKED_RETRIES => tries += 1,
                r => break r?,
            }
        }
        stats.rows += chunk.rows.len() as u64;
        stats.commits += 1;
        // Read the stored rows back into the seal's digest while they come
        // in tick order; otherwise the seal reads the part back itself.
        let in_order = |d: &PartDigest| {
            chunk
                .rows
                .first()
                .is_some_and(|r| d.through().is_none_or(|t| r.tick > t))
                && chunk.rows.windows(2).all(|w| w[0].tick < w[1].tick)
        };
        if let Some(last) = chunk.rows.last() {
            stats.digest = stats.digest.take().filter(in_order).and_then(|mut d| {
                store
                    .extend_digest(DigestedPart::Samples, test_id, &mut d, last.tick)
                    .ok()
                    .map(|()| d)
            });
        }
        if let Some(d) = &dec {
            stats.skipped += d.rows_skipped;
            stats.max_factor = stats.max_factor.max(d.factor);
        }
        open = match (merge, dec) {
            (Some(first), Some(d)) => Some(DecimationRange {
                first_tick: first,
                ..d
            }),
            (None, d) => d,
            (Some(_), None) => None,
        };
        let mut rows = chunk.rows;
        rows.clear();
        // Full only if the loop had to allocate extra chunks.
        let _ = empty_tx.try_send(rows);
        done.fetch_add(1, Ordering::Release);
    }
    // The session closes the event queue before the recorder: what is
    // left in it is all that will come.
    if let Some(q) = &events {
        q.drain(&mut store, test_id);
    }
    Ok(stats)
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.shut_down();
    }
}
