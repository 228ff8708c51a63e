-- 0004_events.sql: what happened during a test, at a tick.
--
-- One row per event the executive noted: a limit trip (which limit, the
-- measured value, the threshold, the action), the action it started and its
-- end, a detected fracture and the position hold after it, a control-mode
-- switch, a segment start, specimen protect, an operator interrupt. Written
-- as they happen (store::EventWriter, so a killed test keeps them) and
-- again, complete, when the test ends; `seq` keeps their order.

CREATE TABLE events (
    test_id INTEGER NOT NULL REFERENCES tests(id) ON DELETE CASCADE,
    seq     INTEGER NOT NULL,               -- order within the test, from 0
    tick    INTEGER NOT NULL,               -- control tick
    t_s     REAL    NOT NULL,               -- time of the tick, s
    kind    TEXT    NOT NULL,               -- limit, action, fracture, mode, segment, setup, interrupt
    detail  TEXT    NOT NULL,               -- what happened, with values and units
    PRIMARY KEY (test_id, seq)
) WITHOUT ROWID;
