//! The central samples layout (migration 0003): a test's samples in
//! chunks of [`CHUNK_ROWS`] consecutive rows, one array per column, in
//! `sample_chunks`; the view `samples` presents them as rows. This module
//! owns writing them (a binary `COPY` encoded into one reused buffer) and
//! reading them back in tick order.

use std::io::Write;

use postgres::Transaction;
use rusqlite::types::ValueRef;

use super::CentralError;
use crate::record::Sample;
use crate::store::{CSV_HEADER, Store, StoreError};

/// Samples per chunk row. 1024: a chunk's arrays (8 KiB each) are TOASTed
/// and compressed as a whole, and the chunk costs one heap row and one key
/// entry; the COPY of 200 000 samples took 0.7-1.2 s at 1024 (load 12-15)
/// against 2.4-4.7 s for one row per sample (docs/performance.md).
/// Migration 0003 groups existing rows by the same number.
pub const CHUNK_ROWS: usize = 1024;

/// The type oids of the arrays' elements (`pg_type`: int8 20, float8 701),
/// which the binary array format names and the server checks.
const INT8_OID: i32 = 20;
const FLOAT8_OID: i32 = 701;

/// The signature, flags (none) and header-extension length (0) that open
/// a binary COPY stream (PostgreSQL manual, COPY, "Binary Format").
pub const COPY_HEADER: &[u8; 19] = b"PGCOPY\n\xff\r\n\0\0\0\0\0\0\0\0\0";

/// Bytes encoded before they go to the connection.
pub const FLUSH_BYTES: usize = 64 * 1024;

/// The local query of a test's samples, in tick order, columns as
/// [`CSV_HEADER`] (tick first, then the 11 doubles).
pub const LOCAL_SAMPLES_SQL: &str = "SELECT tick, t_s, demand_v, model_v, load_v, load_kn, \
     stroke_mm, strain, command_v, gain_k1, gain_k2, gain_kr FROM samples WHERE test_id = ?1 \
     ORDER BY tick";

/// One column of the chunk being built: its elements as the binary array
/// format has them (length i32, then 8 bytes; -1 for NULL).
#[derive(Default)]
struct Column {
    elements: Vec<u8>,
    has_null: bool,
}

/// Appends one field of a binary COPY row: its length, then its bytes.
pub fn field(buf: &mut Vec<u8>, bytes: &[u8]) {
    buf.extend_from_slice(&(bytes.len() as i32).to_be_bytes());
    buf.extend_from_slice(bytes);
}

/// Appends one chunk row (test_uuid, first_tick, then the 12 arrays of
/// `len` elements) and empties the columns. An array field is: ndim (1),
/// has-null flag, element oid, then the dimension's length and lower
/// bound (1), then the elements (PostgreSQL `array_send`).
fn emit_chunk(
    buf: &mut Vec<u8>,
    uuid: &uuid::Uuid,
    first_tick: i64,
    cols: &mut [Column; 12],
    len: usize,
) {
    buf.extend_from_slice(&14i16.to_be_bytes());
    field(buf, uuid.as_bytes());
    field(buf, &first_tick.to_be_bytes());
    for (i, c) in cols.iter_mut().enumerate() {
        let oid = if i == 0 { INT8_OID } else { FLOAT8_OID };
        buf.extend_from_slice(&((20 + c.elements.len()) as i32).to_be_bytes());
        buf.extend_from_slice(&1i32.to_be_bytes());
        buf.extend_from_slice(&i32::from(c.has_null).to_be_bytes());
        buf.extend_from_slice(&oid.to_be_bytes());
        buf.extend_from_slice(&(len as i32).to_be_bytes());
        buf.extend_from_slice(&1i32.to_be_bytes());
        buf.extend_from_slice(&c.elements);
        c.elements.clear();
        c.has_null = false;
    }
}

/// Copies the samples of local test `id` into `sample_chunks` for `uuid`
/// in `tx`: streamed from the SQLite cursor, encoded into the column
/// buffers and one output buffer, all reused (nothing is allocated or
/// formatted per row; the client's runtime is entered once per
/// [`FLUSH_BYTES`]). NULL stays NULL (how the frame stores NaN). Returns
/// the samples copied.
pub fn copy_samples(
    store: &Store,
    tx: &mut Transaction<'_>,
    id: i64,
    uuid: &uuid::Uuid,
) -> Result<u64, CentralError> {
    let mut w = tx
        .copy_in(&format!(
            "COPY sample_chunks (test_uuid, first_tick, {}) FROM STDIN BINARY",
            CSV_HEADER.join(", ")
        ))
        .map_err(|source| CentralError::Statement {
            op: "copy samples",
            source,
        })?;
    let ctx = |source| StoreError::classify(&store.path, "read for sync", source);
    let mut stmt = store.conn.prepare_cached(LOCAL_SAMPLES_SQL).map_err(ctx)?;
    let mut rows = stmt.query([id]).map_err(ctx)?;
    let mut cols: [Column; 12] = Default::default();
    for c in &mut cols {
        c.elements.reserve(CHUNK_ROWS * 12);
    }
    let mut buf = Vec::with_capacity(FLUSH_BYTES + CHUNK_ROWS * 12 * 12 + 4096);
    buf.extend_from_slice(COPY_HEADER);
    let (mut n, mut chunks, mut in_chunk, mut first_tick) = (0u64, 0u64, 0usize, 0i64);
    while let Some(r) = rows.next().map_err(ctx)? {
        for (i, c) in cols.iter_mut().enumerate() {
            let v = r.get_ref(i).map_err(ctx)?;
            let bytes = match (i, v) {
                (0, ValueRef::Integer(x)) => {
                    if in_chunk == 0 {
                        first_tick = x;
                    }
                    x.to_be_bytes()
                }
                (1.., ValueRef::Null) => {
                    c.elements.extend_from_slice(&(-1i32).to_be_bytes());
                    c.has_null = true;
                    continue;
                }
                (1.., ValueRef::Real(x)) => x.to_be_bytes(),
                (1.., ValueRef::Integer(x)) => (x as f64).to_be_bytes(),
                _ => {
                    return Err(CentralError::Lookup(format!(
                        "test {id}: samples.{} holds {:?}, not a number",
                        CSV_HEADER[i],
                        v.data_type()
                    )));
                }
            };
            c.elements.extend_from_slice(&8i32.to_be_bytes());
            c.elements.extend_from_slice(&bytes);
        }
        n += 1;
        in_chunk += 1;
        if in_chunk == CHUNK_ROWS {
            emit_chunk(&mut buf, uuid, first_tick, &mut cols, in_chunk);
            (chunks, in_chunk) = (chunks + 1, 0);
            if buf.len() >= FLUSH_BYTES {
                w.write_all(&buf).map_err(CentralError::Copy)?;
                buf.clear();
            }
        }
    }
    if in_chunk > 0 {
        emit_chunk(&mut buf, uuid, first_tick, &mut cols, in_chunk);
        chunks += 1;
    }
    buf.extend_from_slice(&(-1i16).to_be_bytes());
    w.write_all(&buf).map_err(CentralError::Copy)?;
    let copied = w.finish().map_err(|source| CentralError::Statement {
        op: "finish copy of samples",
        source,
    })?;
    if copied != chunks {
        return Err(CentralError::Lookup(format!(
            "test {id}: the server took {copied} of {chunks} sample chunks"
        )));
    }
    Ok(n)
}

/// Calls `each` with every sample of test `uuid`, in tick order, read
/// chunk by chunk (NULL comes back as NaN); `err` names a failed read.
/// Returns the samples read.
pub fn for_each_sample(
    client: &mut postgres::Client,
    uuid: uuid::Uuid,
    err: impl Fn(postgres::Error) -> CentralError,
    mut each: impl FnMut(&Sample) -> Result<(), CentralError>,
) -> Result<u64, CentralError> {
    use postgres::fallible_iterator::FallibleIterator;
    let sql = format!(
        "SELECT {} FROM sample_chunks WHERE test_uuid = $1 ORDER BY first_tick",
        CSV_HEADER.join(", ")
    );
    let params: [&(dyn postgres::types::ToSql + Sync); 1] = [&uuid];
    let mut rows = client.query_raw(&sql, params).map_err(&err)?;
    let mut n = 0u64;
    let mut f: [Vec<Option<f64>>; 11] = Default::default();
    while let Some(r) = rows.next().map_err(&err)? {
        let ticks: Vec<i64> = r.try_get(0).map_err(&err)?;
        for (i, col) in f.iter_mut().enumerate() {
            *col = r.try_get(i + 1).map_err(&err)?;
        }
        for (k, tick) in ticks.iter().enumerate() {
            let v = |i: usize| f[i].get(k).copied().flatten().unwrap_or(f64::NAN);
            let s = Sample {
                tick: *tick as u64,
                t_s: v(0),
                demand_v: v(1),
                model_v: v(2),
                load_v: v(3),
                load_kn: v(4),
                stroke_mm: v(5),
                strain: v(6),
                command_v: v(7),
                gain_k1: v(8),
                gain_k2: v(9),
                gain_kr: v(10),
            };
            each(&s)?;
            n += 1;
        }
    }
    Ok(n)
}
