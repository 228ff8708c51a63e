//! Opening a database: refusing files that are not servotest databases or
//! cannot be written, the connection settings, and the recovery a writable
//! open (or a reader, [`Store::open_for_reading`]) does for dead runs.

use std::os::unix::fs::PermissionsExt as _;

use super::*;

/// Why `path` must not be written, judged by its permission bits (the
/// file's, or its folder's, which must hold the `-wal` and `-shm` files):
/// a lab that makes an archive read-only means it, even for root.
pub fn read_only_reason(path: &Path) -> Option<String> {
    let no_write = |p: &Path| {
        std::fs::metadata(p)
            .map(|m| m.permissions().mode() & 0o222 == 0)
            .unwrap_or(false)
    };
    if path.exists() && no_write(path) {
        return Some("the file is read-only".into());
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if dir.exists() && no_write(dir) {
        return Some(format!("its folder {} is read-only", dir.display()));
    }
    None
}

/// Refuses a database "path" that is not a file: SQLite's `:memory:` (a
/// record that vanishes with the process), a URI name (`file:...`, which a
/// plain open would take as a file of that odd name), and an existing path
/// that is not a regular file (`/dev/null`, where SQLite would then create
/// `/dev/null-journal`; a folder).
fn refuse_non_file(path: &Path) -> Result<()> {
    let text = path.to_string_lossy();
    let detail = if text == ":memory:" || text.is_empty() {
        Some(
            "`:memory:` or an empty name is no file: the record would vanish with the process"
                .to_string(),
        )
    } else if text.starts_with("file:") {
        Some("a URI name (`file:...`) is not accepted: give the database file's path".to_string())
    } else {
        match std::fs::metadata(path) {
            Ok(m) if !m.is_file() => Some(format!(
                "it is not a regular file ({}): a database is a file",
                if m.is_dir() {
                    "a folder"
                } else {
                    "a device or other special file"
                }
            )),
            _ => None,
        }
    };
    match detail {
        Some(detail) => Err(StoreError::Foreign {
            path: path.into(),
            detail,
        }),
        None => Ok(()),
    }
}

/// Refuses a file that is not a servotest database: not SQLite at all,
/// damaged, another application's SQLite file, or made by a newer
/// servotest. An empty or new file passes.
fn check_servotest(conn: &Connection, path: &Path) -> Result<i64> {
    let classify = |source| StoreError::classify(path, "read the header", source);
    let app: i64 = conn
        .pragma_query_value(None, "application_id", |r| r.get(0))
        .map_err(classify)?;
    let version = check_version(conn, path)?;
    if app != 0 && app != APPLICATION_ID {
        return Err(StoreError::Foreign {
            path: path.into(),
            detail: format!("its application_id is {app:#x}, another application's"),
        });
    }
    if version == 0 {
        let tables: Vec<String> = conn
            .prepare("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
            .and_then(|mut s| {
                s.query_map([], |r| r.get(0))?
                    .collect::<rusqlite::Result<Vec<String>>>()
            })
            .map_err(classify)?;
        if !tables.is_empty() {
            let mut list = tables
                .iter()
                .take(5)
                .cloned()
                .collect::<Vec<_>>()
                .join(", ");
            if tables.len() > 5 {
                list.push_str(", ...");
            }
            return Err(StoreError::Foreign {
                path: path.into(),
                detail: format!("another application's SQLite file (tables {list})"),
            });
        }
    } else if app == 0 {
        // Made by servotest before migration 0006: it must have our table.
        let ours: i64 = conn
            .query_row(
                "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'tests'",
                [],
                |r| r.get(0),
            )
            .map_err(classify)?;
        if ours == 0 {
            return Err(StoreError::Foreign {
                path: path.into(),
                detail: format!("user_version {version} but no `tests` table"),
            });
        }
    }
    Ok(version)
}

impl Store {
    fn from_conn(conn: Connection, path: &Path) -> Store {
        Store {
            conn,
            path: path.into(),
            interrupted: 0,
            locks: RefCell::new(Vec::new()),
            judged_dead: Vec::new(),
        }
    }

    /// Opens (creating it and its parent directories if needed) the database
    /// at `path` for reading and writing, applies pending migrations, marks
    /// tests left `running` by a process that is gone as `interrupted`
    /// ([`Store::interrupted_on_open`]; a test whose writer still holds its
    /// lock is left alone) and seals ended tests that are not sealed yet.
    pub fn open(path: &Path) -> Result<Store> {
        Store::open_rw(path, true)
    }

    /// Opens an existing database read-only (`SQLITE_OPEN_READ_ONLY`, plus
    /// `PRAGMA query_only`). Does not migrate and does not mark interrupted
    /// tests: the readers use [`Store::open_for_reading`].
    pub fn open_readonly(path: &Path) -> Result<Store> {
        refuse_non_file(path)?;
        if !path.exists() {
            return Err(StoreError::NotFound { path: path.into() });
        }
        let open_err = |source| StoreError::classify_open(path, source);
        let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn = Connection::open_with_flags(path, flags).map_err(open_err)?;
        conn.busy_timeout(busy_timeout()).map_err(open_err)?;
        conn.pragma_update(None, "query_only", true)
            .map_err(open_err)?;
        check_servotest(&conn, path)?;
        Ok(Store::from_conn(conn, path))
    }

    /// Opens an existing database for the reading commands (`results`,
    /// `show`, `export`, `sql`, `verify`), which must see a dead run as
    /// dead: a short writable open first marks, seals or migrates (as any `run`
    /// would) a `running` test whose lock is free, an unsealed ended test or an
    /// older schema. A database that cannot be written reads its dead tests as
    /// `interrupted` without storing it ([`JUDGED_DEAD_REASON`]).
    pub fn open_for_reading(path: &Path) -> Result<Store> {
        let ro = Store::open_readonly(path)?;
        let version = check_version(&ro.conn, path)?;
        let current = version == SCHEMA_VERSION;
        // A new, empty file (version 0) has no tables yet.
        let dead = if version > 0 {
            ro.dead_running()?
        } else {
            Vec::new()
        };
        let unsealed = if current {
            ro.unsealed_ended()?
        } else {
            Vec::new()
        };
        if current && dead.is_empty() && unsealed.is_empty() {
            return Ok(ro);
        }
        drop(ro);
        let repaired = match read_only_reason(path) {
            Some(why) => Err(StoreError::ReadOnly {
                path: path.into(),
                why,
            }),
            None => Store::open_rw(path, true).map(drop),
        };
        match repaired {
            Ok(()) => Store::open_readonly(path),
            Err(e) if !current => Err(StoreError::NeedsUpgrade {
                path: path.into(),
                found: version,
                why: e.to_string(),
            }),
            Err(_) => {
                let mut ro = Store::open_readonly(path)?;
                ro.judged_dead = ro.dead_running()?;
                Ok(ro)
            }
        }
    }

    /// Read-write open; `recover` marks dead `running` tests `interrupted`
    /// and seals unsealed ended tests. The recorder opens with `recover =
    /// false`.
    pub(super) fn open_rw(path: &Path, recover: bool) -> Result<Store> {
        refuse_non_file(path)?;
        if let Some(why) = read_only_reason(path) {
            return Err(StoreError::ReadOnly {
                path: path.into(),
                why,
            });
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| StoreError::CreateDir {
                path: dir.into(),
                source,
            })?;
        }
        let setup = liveness::open_lock(path, busy_timeout())?;
        let open_err = |source| StoreError::classify_open(path, source);
        let mut conn = Connection::open(path).map_err(open_err)?;
        conn.busy_timeout(busy_timeout()).map_err(open_err)?;
        // Refuse a foreign or newer database before touching it (even its journal mode).
        check_servotest(&conn, path)?;
        if conn
            .is_readonly(rusqlite::DatabaseName::Main)
            .unwrap_or(false)
        {
            return Err(StoreError::ReadOnly {
                path: path.into(),
                why: "SQLite could only open it read-only".into(),
            });
        }
        // Only takes effect on a new, empty file (see `PAGE_SIZE`).
        conn.pragma_update(None, "page_size", PAGE_SIZE)
            .map_err(open_err)?;
        conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get::<_, String>(0))
            .map_err(open_err)?;
        conn.pragma_update(None, "synchronous", "NORMAL")
            .map_err(open_err)?;
        conn.pragma_update(None, "foreign_keys", true)
            .map_err(open_err)?;
        // A test hook (and a quota for a lab that wants one): the largest
        // size the file may grow to, in pages; SQLITE_FULL beyond it.
        if let Some(pages) = std::env::var("SERVOTEST_MAX_PAGE_COUNT")
            .ok()
            .and_then(|v| v.trim().parse::<u64>().ok())
        {
            conn.pragma_update(None, "max_page_count", pages)
                .map_err(open_err)?;
        }
        migrate(&mut conn, path)?;
        drop(setup);
        let mut store = Store::from_conn(conn, path);
        if recover {
            store.interrupted = store.recover()?;
        }
        Ok(store)
    }

    /// Tests stored `running` whose writer no longer holds its lock.
    pub(super) fn dead_running(&self) -> Result<Vec<i64>> {
        let running: Vec<i64> = self.rows_of(
            "find running tests",
            "SELECT id FROM tests WHERE status = ?1 ORDER BY id",
            "running",
            |r| r.get(0),
        )?;
        Ok(running
            .into_iter()
            .filter(|id| !liveness::writer_alive(&self.path, *id))
            .collect())
    }

    /// Marks the dead running tests `interrupted` (ticks and duration from
    /// the samples kept) and seals every ended test without a seal;
    /// returns how many it marked.
    fn recover(&mut self) -> Result<usize> {
        let dead = self.dead_running()?;
        let mut marked = 0;
        if !dead.is_empty() {
            marked = self.write("mark dead tests interrupted", |tx, sql_err| {
                let mut n = 0;
                for id in &dead {
                    n += tx
                        .execute(
                            "UPDATE tests SET status = 'interrupted', reason = ?2, \
                             ticks = COALESCE((SELECT max(tick) + 1 FROM samples WHERE test_id = ?1), 0), \
                             duration_s = COALESCE((SELECT t_s FROM samples WHERE test_id = ?1 ORDER BY tick DESC LIMIT 1), 0) \
                             WHERE id = ?1 AND status = 'running'",
                            rusqlite::params![id, INTERRUPTED_REASON],
                        )
                        .map_err(sql_err)?;
                }
                Ok(n)
            })?;
        }
        for id in self.unsealed_ended()? {
            self.seal_test(id)?;
        }
        for id in dead {
            liveness::remove_stale(&self.path, id);
        }
        Ok(marked)
    }

    /// How many `running` tests [`Store::open`] marked `interrupted`
    /// (always 0 for [`Store::open_readonly`]).
    pub fn interrupted_on_open(&self) -> usize {
        self.interrupted
    }

    /// Tests this reader found dead but could not mark (read-only database).
    pub fn judged_dead(&self) -> &[i64] {
        &self.judged_dead
    }

    /// The database path this store was opened with.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
