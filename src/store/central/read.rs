//! Reading the central store: the tests of every frame or of one, one
//! test with its rows, its samples as CSV (the frame's exact format) and
//! user SQL in a read-only transaction.

use postgres::{Client, Row, SimpleQueryMessage};
use uuid::Uuid;

use super::CentralError;
use super::chunks::for_each_sample;
use super::connect::{check_version, connect, redact_url};
use crate::record::{Event, ResultValue, Status};
use crate::store::{
    Calibration, Correction, DecimationRange, FrameDefinition, InForce, QueryTable, RawTest,
    SampleSpan, StoredTest, TEST_COLUMNS, TestFilter, TestSummary,
};

/// The statements that shadow, for the frame `$1`, each table and view of
/// the central schema with a `frame` column (its rows of that frame) or a
/// `test_uuid` column (the rows of that frame's tests) by a temporary view
/// of the same name. The views name the real relations by their schema.
const FRAME_VIEWS_SQL: &str = "\
    SELECT format('CREATE TEMPORARY VIEW %I AS SELECT * FROM %I.%I WHERE %s', \
                  c.relname, n.nspname, c.relname, \
                  CASE WHEN EXISTS (SELECT 1 FROM pg_attribute a WHERE a.attrelid = c.oid \
                                    AND a.attname = 'frame' AND NOT a.attisdropped) \
                       THEN format('frame = %L', $1::text) \
                       ELSE format('test_uuid IN (SELECT uuid FROM %I.tests WHERE frame = %L)', \
                                   n.nspname, $1::text) END) \
    FROM pg_class c JOIN pg_namespace n ON n.oid = c.relnamespace \
    WHERE n.nspname = current_schema() AND c.relkind IN ('r', 'v', 'm', 'p') \
      AND EXISTS (SELECT 1 FROM pg_attribute a WHERE a.attrelid = c.oid \
                  AND a.attname IN ('frame', 'test_uuid') AND NOT a.attisdropped) \
    ORDER BY c.relname";

/// A connection to the central store for reading.
pub struct Central {
    client: Client,
    url: String,
}

impl std::fmt::Debug for Central {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Central({})", self.url)
    }
}

/// A NULL double (how NaN travels) as NaN.
fn nan(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

impl Central {
    /// Connects to `url` and checks its schema (refusing a newer one, or a
    /// database without a central store).
    pub fn open(url: &str) -> Result<Central, CentralError> {
        let mut client = connect(url)?;
        if check_version(&mut client, url)? == 0 {
            return Err(CentralError::Empty {
                url: redact_url(url),
            });
        }
        Ok(Central {
            client,
            url: redact_url(url),
        })
    }

    fn query(
        &mut self,
        op: &'static str,
        sql: &str,
        params: &[&(dyn postgres::types::ToSql + Sync)],
    ) -> Result<Vec<Row>, CentralError> {
        let url = self.url.clone();
        self.client
            .query(sql, params)
            .map_err(|source| CentralError::Sql { url, op, source })
    }

    /// The tests matching `filter` (and `frame`, if given), by frame then local id.
    pub fn list_tests(
        &mut self,
        filter: &TestFilter,
        frame: Option<&str>,
    ) -> Result<Vec<TestSummary>, CentralError> {
        if let Some(s) = &filter.status
            && Status::parse(s).is_none()
        {
            return Err(CentralError::Local(
                crate::store::StoreError::UnknownStatus(s.clone()),
            ));
        }
        let rows = self.query(
            "list tests",
            "SELECT local_id, created, specimen, procedure, controller, rig, seed, status, \
             reason, ticks, operator, uuid, frame FROM tests \
             WHERE ($1::text IS NULL OR frame = $1) AND ($2::text IS NULL OR specimen = $2) \
             AND ($3::text IS NULL OR procedure = $3) AND ($4::text IS NULL OR controller = $4) \
             AND ($5::text IS NULL OR status = $5) ORDER BY frame, local_id",
            &[
                &frame,
                &filter.specimen,
                &filter.procedure,
                &filter.controller,
                &filter.status,
            ],
        )?;
        let mut out = Vec::with_capacity(rows.len());
        for r in rows {
            let status: String = r.get(7);
            out.push(TestSummary {
                id: r.get(0),
                created: r.get(1),
                specimen: r.get(2),
                procedure: r.get(3),
                controller: r.get(4),
                rig: r.get(5),
                seed: r.get::<_, i64>(6) as u64,
                status: Status::parse(&status).ok_or_else(|| {
                    CentralError::Local(crate::store::StoreError::BadStatus(status.clone()))
                })?,
                reason: r.get(8),
                ticks: r.get::<_, i64>(9) as u64,
                operator: r.get(10),
                uuid: r.get::<_, Uuid>(11).to_string(),
                frame: r.get(12),
            });
        }
        Ok(out)
    }

    /// The UUID of the test with local id `id` on `frame` (any frame if
    /// `None`, which must then be unambiguous).
    pub fn find(&mut self, id: i64, frame: Option<&str>) -> Result<Uuid, CentralError> {
        let rows = self.query(
            "find test",
            "SELECT uuid, frame FROM tests WHERE local_id = $1 AND ($2::text IS NULL OR frame = $2) \
             ORDER BY frame",
            &[&id, &frame],
        )?;
        match rows.as_slice() {
            [r] => Ok(r.get(0)),
            [] => Err(CentralError::Lookup(match frame {
                Some(f) => format!("no test with id {id} of frame {f:?} in {}", self.url),
                None => format!("no test with id {id} in {}", self.url),
            })),
            many => {
                let frames: Vec<String> = many.iter().map(|r| r.get::<_, String>(1)).collect();
                Err(CentralError::Lookup(format!(
                    "test id {id} exists on {} frames ({}): name one with --frame",
                    many.len(),
                    frames.join(", ")
                )))
            }
        }
    }

    /// Test `uuid` with its results, decimation, span, calibrations, seal
    /// and corrections, as [`crate::store::Store::get_test`] gives it.
    pub fn get_test(&mut self, uuid: Uuid) -> Result<StoredTest, CentralError> {
        let columns = TEST_COLUMNS.replacen("id,", "local_id,", 1);
        let sql = format!(
            "SELECT {columns}, t.frame, f.frame, f.sha256, f.text FROM tests t \
             LEFT JOIN frames f ON f.sha256 = t.frame_sha256 WHERE uuid = $1"
        );
        let r = self
            .query("get test", &sql, &[&uuid])?
            .pop()
            .ok_or_else(|| CentralError::Lookup(format!("no test {uuid} in {}", self.url)))?;
        let status: String = r.get(14);
        let raw = RawTest {
            id: r.get(0),
            created: r.get(1),
            host: r.get(2),
            software_version: r.get(3),
            git_revision: r.get(4),
            specimen: r.get(5),
            procedure: r.get(6),
            controller: r.get(7),
            rig: r.get(8),
            seed: r.get(9),
            json: [r.get(10), r.get(11), r.get(12), r.get(13)],
            status: Status::parse(&status).ok_or_else(|| {
                CentralError::Local(crate::store::StoreError::BadStatus(status.clone()))
            })?,
            reason: r.get(15),
            ticks: r.get::<_, i64>(16) as u64,
            duration_s: nan(r.get(17)),
            finished: r.get(18),
            operator: r.get(19),
            provenance: [
                r.get(20),
                r.get(21),
                r.get(22),
                r.get(23),
                r.get(24),
                r.get(25),
            ],
        };
        let frame: String = r.get(26);
        let frame_definition = r
            .get::<_, Option<String>>(28)
            .map(|sha256| FrameDefinition {
                id: r.get(27),
                sha256,
                text: r.get(29),
            });
        let results = self
            .query(
                "get results",
                "SELECT name, value, unit FROM results WHERE test_uuid = $1 ORDER BY seq",
                &[&uuid],
            )?
            .iter()
            .map(|r| ResultValue {
                name: r.get(0),
                value: nan(r.get(1)),
                unit: r.get(2),
            })
            .collect();
        let decimation = self
            .query(
                "get decimation",
                "SELECT first_tick, last_tick, factor, rows_kept, rows_skipped FROM decimation \
                 WHERE test_uuid = $1 ORDER BY first_tick",
                &[&uuid],
            )?
            .iter()
            .map(|r| DecimationRange {
                first_tick: r.get::<_, i64>(0) as u64,
                last_tick: r.get::<_, i64>(1) as u64,
                factor: r.get::<_, i64>(2) as u64,
                rows_kept: r.get::<_, i64>(3) as u64,
                rows_skipped: r.get::<_, i64>(4) as u64,
            })
            .collect();
        let mut t = raw.into_stored(results, decimation)?;
        t.frame = frame;
        t.frame_definition = frame_definition;
        t.uuid = uuid.to_string();
        t.samples = self.sample_span(uuid)?;
        t.calibrations = self.calibrations(uuid)?;
        t.seal = self
            .query(
                "get seal",
                "SELECT seal FROM seals WHERE test_uuid = $1",
                &[&uuid],
            )?
            .first()
            .map(|r| r.get(0));
        t.corrections = self
            .query(
                "get corrections",
                "SELECT local_id, created, operator, target, old_value, new_value, reason, hash \
                 FROM corrections WHERE test_uuid = $1 ORDER BY local_id",
                &[&uuid],
            )?
            .iter()
            .map(|r| Correction {
                id: r.get(0),
                created: r.get(1),
                operator: r.get(2),
                target: r.get(3),
                old_value: r.get(4),
                new_value: r.get(5),
                reason: r.get(6),
                hash: r.get(7),
            })
            .collect();
        Ok(t)
    }

    /// The samples kept and their first and last tick and time, from the
    /// chunks (migration 0003) without unnesting them.
    fn sample_span(&mut self, uuid: Uuid) -> Result<SampleSpan, CentralError> {
        let r = self.query(
            "count samples",
            "SELECT coalesce(sum(cardinality(tick)), 0)::bigint, min(first_tick), \
             (SELECT tick[cardinality(tick)] FROM sample_chunks WHERE test_uuid = $1 \
              ORDER BY first_tick DESC LIMIT 1), \
             (SELECT t_s[1] FROM sample_chunks WHERE test_uuid = $1 ORDER BY first_tick LIMIT 1), \
             (SELECT t_s[cardinality(t_s)] FROM sample_chunks WHERE test_uuid = $1 \
              ORDER BY first_tick DESC LIMIT 1) \
             FROM sample_chunks WHERE test_uuid = $1",
            &[&uuid],
        )?;
        let r = &r[0];
        Ok(SampleSpan {
            kept: r.get::<_, i64>(0) as u64,
            first_tick: r.get::<_, Option<i64>>(1).map(|v| v as u64),
            last_tick: r.get::<_, Option<i64>>(2).map(|v| v as u64),
            t_first_s: r.get(3),
            t_last_s: r.get(4),
        })
    }

    fn calibrations(&mut self, uuid: Uuid) -> Result<Vec<InForce>, CentralError> {
        let rows = self.query(
            "get calibrations",
            "SELECT channel, state, calibration_id, class, verified, due, certificate, serial \
             FROM test_calibrations WHERE test_uuid = $1 ORDER BY channel",
            &[&uuid],
        )?;
        Ok(rows
            .iter()
            .map(|r| {
                let channel: String = r.get(0);
                let serial: String = r.get(7);
                InForce {
                    channel: channel.clone(),
                    serial: serial.clone(),
                    state: r.get(1),
                    other: None,
                    calibration: r.get::<_, Option<i64>>(2).map(|id| Calibration {
                        id,
                        channel,
                        frame: String::new(),
                        serial,
                        class: nan(r.get(3)),
                        verified: r.get::<_, Option<String>>(4).unwrap_or_default(),
                        due: r.get::<_, Option<String>>(5).unwrap_or_default(),
                        certificate: r.get::<_, Option<String>>(6).unwrap_or_default(),
                        operator: String::new(),
                        created: String::new(),
                    }),
                }
            })
            .collect())
    }

    /// The events of test `uuid`, in order.
    pub fn events(&mut self, uuid: Uuid) -> Result<Vec<Event>, CentralError> {
        let rows = self.query(
            "get events",
            "SELECT tick, t_s, kind, detail FROM events WHERE test_uuid = $1 ORDER BY seq",
            &[&uuid],
        )?;
        rows.iter()
            .map(|r| {
                let kind: String = r.get(2);
                Ok(Event {
                    tick: r.get::<_, i64>(0) as u64,
                    t_s: r.get(1),
                    kind: crate::record::EventKind::parse(&kind).ok_or_else(|| {
                        CentralError::Lookup(format!("unknown event kind {kind:?}"))
                    })?,
                    detail: r.get(3),
                })
            })
            .collect()
    }

    /// Writes the samples of test `uuid` as CSV, byte for byte as the
    /// frame's `export` writes them; returns the rows written.
    pub fn export_csv(
        &mut self,
        uuid: Uuid,
        writer: impl std::io::Write,
    ) -> Result<u64, CentralError> {
        let url = self.url.clone();
        let err = move |source| CentralError::Sql {
            url: url.clone(),
            op: "read samples",
            source,
        };
        let mut w = csv::Writer::from_writer(writer);
        w.write_record(crate::store::CSV_HEADER)
            .map_err(|e| CentralError::Local(e.into()))?;
        let mut fields: [String; 12] = Default::default();
        let n = for_each_sample(&mut self.client, uuid, err, |s| {
            Ok(crate::store::samples::write_csv_sample(
                &mut w,
                &mut fields,
                s,
            )?)
        })?;
        w.flush()
            .map_err(|e| CentralError::Local(csv::Error::from(e).into()))?;
        Ok(n)
    }

    /// Runs one SQL statement in a read-only transaction (rolled back
    /// after); a string of several statements is refused. Values come back
    /// as PostgreSQL's text form; NULL as ''. With `frame`, temporary views
    /// ([`FRAME_VIEWS_SQL`]) shadow every table with that frame's rows: a
    /// filter, not a barrier (`public.tests` still reads every frame; see
    /// docs/reference/record-internals.md, "The central store").
    pub fn query_readonly(
        &mut self,
        sql: &str,
        frame: Option<&str>,
    ) -> Result<QueryTable, CentralError> {
        let url = self.url.clone();
        let err = move |op| {
            let url = url.clone();
            move |source| CentralError::Sql {
                url: url.clone(),
                op,
                source,
            }
        };
        let mut tx = self
            .client
            .transaction()
            .map_err(err("begin transaction"))?;
        if let Some(frame) = frame {
            let views: Vec<String> = tx
                .query(FRAME_VIEWS_SQL, &[&frame])
                .map_err(err("list tables for --frame"))?
                .iter()
                .map(|r| r.get(0))
                .collect();
            for v in views {
                tx.batch_execute(&v)
                    .map_err(err("create the temporary view of --frame"))?;
            }
        }
        tx.batch_execute("SET TRANSACTION READ ONLY")
            .map_err(err("make the transaction read-only"))?;
        // One statement only: the extended protocol refuses several.
        tx.prepare(sql).map_err(err("prepare query"))?;
        let mut table = QueryTable {
            columns: Vec::new(),
            rows: Vec::new(),
        };
        for m in tx.simple_query(sql).map_err(err("run query"))? {
            match m {
                SimpleQueryMessage::RowDescription(cols) if table.columns.is_empty() => {
                    table.columns = cols.iter().map(|c| c.name().to_string()).collect();
                }
                SimpleQueryMessage::Row(r) => {
                    if table.columns.is_empty() {
                        table.columns = r.columns().iter().map(|c| c.name().to_string()).collect();
                    }
                    table.rows.push(
                        (0..r.len())
                            .map(|i| r.get(i).unwrap_or("").to_string())
                            .collect(),
                    );
                }
                _ => {}
            }
        }
        tx.rollback().map_err(err("end read-only transaction"))?;
        Ok(table)
    }
}
