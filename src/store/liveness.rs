//! Is the process that records a `running` test still alive? An OS lock
//! answers it.
//!
//! The recording process holds an exclusive `flock` on
//! `<db>.running/<id>.lock`, taken inside the transaction that creates the
//! test; the kernel releases it when the process ends in any way, so a
//! reader that can take it (or finds no file) reads the test as
//! `interrupted`. No heartbeat, no clock. Same machine only; no network
//! file systems (docs/guide/records.md; details in
//! docs/reference/record-internals.md, "Liveness and calibration").

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::{Result, StoreError};

/// The folder of the lock files of the running tests of `db`.
pub fn lock_dir(db: &Path) -> PathBuf {
    let mut name = db.file_name().unwrap_or_default().to_os_string();
    name.push(".running");
    db.with_file_name(name)
}

fn lock_path(db: &Path, id: i64) -> PathBuf {
    lock_dir(db).join(format!("{id}.lock"))
}

/// The lock a recording process holds on one running test; released (and
/// its file removed) when dropped.
#[derive(Debug)]
pub struct RunLock {
    id: i64,
    path: PathBuf,
    _file: File,
}

impl RunLock {
    /// Takes the lock of test `id` of `db` (creating the lock file), and
    /// writes the process id and host into it for whoever looks.
    pub fn acquire(db: &Path, id: i64, host: &str) -> Result<RunLock> {
        let path = lock_path(db, id);
        let io = |source| StoreError::Lock {
            path: path.clone(),
            source,
        };
        let mut file = open_lock_file(db, &path).map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(io(std::io::Error::other(format!(
                    "test {id} is already being recorded by another process"
                ))));
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        writeln!(file, "pid {} host {host}", std::process::id()).map_err(io)?;
        Ok(RunLock {
            id,
            path,
            _file: file,
        })
    }

    /// The test this lock is for.
    pub fn id(&self) -> i64 {
        self.id
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Removed while still held, so a reader never takes a stale file
        // for a live one; closing the file releases the lock.
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Whether a process still holds the lock of test `id` of `db`. A missing
/// lock file, or one whose lock can be taken, means the writer is gone.
/// Errors other than "held" (a folder that cannot be read) count as alive:
/// never mark a test interrupted on a guess.
pub fn writer_alive(db: &Path, id: i64) -> bool {
    let path = lock_path(db, id);
    let file = match File::open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return false,
        Err(_) => return true,
    };
    match file.try_lock() {
        Ok(()) => false, // released when `file` closes
        Err(TryLockError::WouldBlock) => true,
        Err(TryLockError::Error(_)) => true,
    }
}

/// Removes the lock file of a test whose writer is gone (best effort).
pub fn remove_stale(db: &Path, id: i64) {
    if !writer_alive(db, id) {
        let _ = std::fs::remove_file(lock_path(db, id));
    }
    // The folder stays: removing it could race a writer about to lock in it.
}

/// Held while a process sets a connection up and migrates (see
/// [`open_lock`]).
#[derive(Debug)]
pub struct OpenLock(#[allow(dead_code)] File);

/// Serialises the set-up of read-write connections (page size, WAL,
/// migrations) between processes with an exclusive lock on
/// `<db>.running/open.lock`: several processes starting on a new file at
/// once must not see it half made. Waits up to `timeout`.
pub fn open_lock(db: &Path, timeout: std::time::Duration) -> Result<OpenLock> {
    let path = lock_dir(db).join("open.lock");
    let io = |source| StoreError::Lock {
        path: path.clone(),
        source,
    };
    let file = open_lock_file(db, &path).map_err(io)?;
    let t0 = std::time::Instant::now();
    loop {
        match file.try_lock() {
            Ok(()) => return Ok(OpenLock(file)),
            Err(TryLockError::WouldBlock) if t0.elapsed() < timeout => {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            Err(TryLockError::WouldBlock) => {
                return Err(io(std::io::Error::other(format!(
                    "another process is opening the database and held its set-up lock for more than {:.1} s",
                    timeout.as_secs_f64()
                ))));
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
    }
}

/// Opens (creating it and the lock folder if need be) the lock file `path`
/// of database `db`, without truncating what a holder wrote in it.
fn open_lock_file(db: &Path, path: &Path) -> std::io::Result<File> {
    std::fs::create_dir_all(lock_dir(db))?;
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
}
