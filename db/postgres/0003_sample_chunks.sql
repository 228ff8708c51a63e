-- db/postgres/0003_sample_chunks.sql: samples stored in chunks of
-- consecutive rows, one array per column, behind a view `samples` that
-- presents them as rows (issue 19, the speed of sync).
--
-- Why: the server's own binary COPY of 200 000 rows into the row-per-sample
-- `samples` table with its primary key (test_uuid, tick) took 2.4-4.7 s on
-- the shared 2-core test machine (load 9-15), about 45 000-85 000 rows/s,
-- half of it maintaining the key and the rest one heap tuple (24-byte
-- header) and one WAL record per sample. The same rows as 196 chunks of
-- 1024 arrive in 0.7-1.2 s (see docs/performance.md for the figures and
-- their commands). A chunk is one heap row and one key entry per 1024
-- samples; its arrays are TOASTed, lz4-compressed where the server has
-- lz4 (PostgreSQL 14+ built with it, as Debian's is), else stored
-- uncompressed (pglz, the fallback default, made the COPY three times
-- slower).
--
-- What a reader sees does not change: `samples` is a view with the columns
-- and rows of the old table (one row per sample, NULL where the frame
-- stored NULL, i.e. NaN), so `SELECT count(*) FROM samples` is the sum of
-- the frames' sample rows and every query of the old table still runs.
-- `servotest export` and `show` read the chunks directly, in tick order.
--
-- What is given up: the per-tick primary key. A test's samples are still
-- never duplicated: `sync` writes the test's `tests` row (its UUID is the
-- key) and its chunks in one transaction, so a second copy of a test's
-- samples cannot arrive; (test_uuid, first_tick) is the chunks' key, and
-- the CHECK below makes each chunk's arrays agree. A query filtering
-- samples by value unnests every chunk of the tests it reads (no index on
-- a sample's values, as before).

CREATE TABLE sample_chunks (
    test_uuid  uuid     NOT NULL,
    first_tick bigint   NOT NULL,             -- tick[1]
    tick       bigint[] NOT NULL,             -- ascending; the frame's ticks
    t_s        double precision[] NOT NULL,
    demand_v   double precision[] NOT NULL,
    model_v    double precision[] NOT NULL,
    load_v     double precision[] NOT NULL,
    load_kn    double precision[] NOT NULL,
    stroke_mm  double precision[] NOT NULL,
    strain     double precision[] NOT NULL,
    command_v  double precision[] NOT NULL,
    gain_k1    double precision[] NOT NULL,
    gain_k2    double precision[] NOT NULL,
    gain_kr    double precision[] NOT NULL,
    PRIMARY KEY (test_uuid, first_tick),
    CHECK ((tick[1] = first_tick) IS TRUE
           AND array_ndims(tick) = 1
           AND cardinality(t_s) = cardinality(tick)
           AND cardinality(demand_v) = cardinality(tick)
           AND cardinality(model_v) = cardinality(tick)
           AND cardinality(load_v) = cardinality(tick)
           AND cardinality(load_kn) = cardinality(tick)
           AND cardinality(stroke_mm) = cardinality(tick)
           AND cardinality(strain) = cardinality(tick)
           AND cardinality(command_v) = cardinality(tick)
           AND cardinality(gain_k1) = cardinality(tick)
           AND cardinality(gain_k2) = cardinality(tick)
           AND cardinality(gain_kr) = cardinality(tick))
);

DO $$
DECLARE
    c text;
    lz4 boolean := EXISTS (SELECT 1 FROM pg_settings
                           WHERE name = 'default_toast_compression'
                             AND 'lz4' = ANY (enumvals));
BEGIN
    FOREACH c IN ARRAY ARRAY['tick', 't_s', 'demand_v', 'model_v', 'load_v', 'load_kn',
                             'stroke_mm', 'strain', 'command_v', 'gain_k1', 'gain_k2',
                             'gain_kr'] LOOP
        IF lz4 THEN
            EXECUTE format('ALTER TABLE sample_chunks ALTER COLUMN %I SET COMPRESSION lz4', c);
        ELSE
            EXECUTE format('ALTER TABLE sample_chunks ALTER COLUMN %I SET STORAGE EXTERNAL', c);
        END IF;
    END LOOP;
END
$$;

-- The rows of the old table, 1024 to a chunk in tick order.
INSERT INTO sample_chunks
SELECT test_uuid, min(tick),
       array_agg(tick ORDER BY tick), array_agg(t_s ORDER BY tick),
       array_agg(demand_v ORDER BY tick), array_agg(model_v ORDER BY tick),
       array_agg(load_v ORDER BY tick), array_agg(load_kn ORDER BY tick),
       array_agg(stroke_mm ORDER BY tick), array_agg(strain ORDER BY tick),
       array_agg(command_v ORDER BY tick), array_agg(gain_k1 ORDER BY tick),
       array_agg(gain_k2 ORDER BY tick), array_agg(gain_kr ORDER BY tick)
FROM (SELECT s.*, (row_number() OVER (PARTITION BY test_uuid ORDER BY tick) - 1) / 1024 AS chunk
      FROM samples s) numbered
GROUP BY test_uuid, chunk;

DROP TABLE samples;

CREATE VIEW samples AS
SELECT c.test_uuid, u.tick, u.t_s, u.demand_v, u.model_v, u.load_v, u.load_kn,
       u.stroke_mm, u.strain, u.command_v, u.gain_k1, u.gain_k2, u.gain_kr
FROM sample_chunks c
CROSS JOIN LATERAL unnest(c.tick, c.t_s, c.demand_v, c.model_v, c.load_v, c.load_kn,
                          c.stroke_mm, c.strain, c.command_v, c.gain_k1, c.gain_k2,
                          c.gain_kr)
    AS u(tick, t_s, demand_v, model_v, load_v, load_kn, stroke_mm, strain, command_v,
         gain_k1, gain_k2, gain_kr);

-- Deleting a test deletes its chunks and cycles (migration 0002's trigger).
CREATE OR REPLACE FUNCTION servotest_delete_test_rows() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    DELETE FROM sample_chunks WHERE test_uuid = OLD.uuid;
    DELETE FROM cycles WHERE test_uuid = OLD.uuid;
    RETURN OLD;
END
$$;
