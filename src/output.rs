//! Output files: what an output may not overwrite, and atomic writing. Every
//! file servotest writes besides its database (CSV exports, `.rrd`
//! recordings, PNG and SVG figures, HTML reports) goes through this module.
//! [`refuse_clash`] refuses an output path that is the database, its `-wal`
//! or `-shm` file, or an input file, before anything is written; paths are
//! compared canonicalised (an output that does not exist yet by its parent),
//! so `./s.db`, `s.db` and a symlink to it are the same file. [`AtomicFile`]
//! writes beside the destination and renames over it only when complete, so
//! a killed command leaves the old file (or none), never a cut one.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An output path that would overwrite a file it must not.
#[derive(Debug, thiserror::Error)]
#[error(
    "{option} {}: refused: it is {what} {} (an output may not be the database, its -wal or -shm file, or an input file); choose another path",
    path.display(),
    other.display()
)]
pub struct OutputClash {
    /// The command-line option that names the output (`--csv`, `--rrd`, `--out`).
    pub option: String,
    /// The output path as given.
    pub path: PathBuf,
    /// What the other file is (`"the database"`, `"the input file"`).
    pub what: &'static str,
    /// The protected file as given.
    pub other: PathBuf,
}

/// The canonical form of `p`: the file itself if it exists (symlinks
/// resolved), else its canonical parent joined with its file name. `None`
/// when neither can be resolved (then it cannot be an existing file either).
pub fn canonical(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = p.canonicalize() {
        return Some(c);
    }
    let name = p.file_name()?;
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Some(parent.canonicalize().ok()?.join(name))
}

/// Refuses `out` (given with `option`) if it is the database `db` (or its
/// `-wal`/`-shm` file) or one of `inputs`.
pub fn refuse_clash(
    option: &str,
    out: &Path,
    db: Option<&Path>,
    inputs: &[&Path],
) -> Result<(), OutputClash> {
    let Some(o) = canonical(out) else {
        return Ok(());
    };
    let clash = |what: &'static str, other: &Path| OutputClash {
        option: option.to_string(),
        path: out.to_path_buf(),
        what,
        other: other.to_path_buf(),
    };
    if let Some(db) = db {
        for suffix in ["", "-wal", "-shm", "-journal"] {
            let mut s = db.as_os_str().to_owned();
            s.push(suffix);
            let p = PathBuf::from(s);
            if canonical(&p).is_some_and(|c| c == o) {
                let what = if suffix.is_empty() {
                    "the database"
                } else {
                    "a file of the database"
                };
                return Err(clash(what, &p));
            }
        }
    }
    for i in inputs {
        if canonical(i).is_some_and(|c| c == o) {
            return Err(clash("the input file", i));
        }
    }
    Ok(())
}

/// A file written atomically: a temporary file beside `dest` (same
/// extension, so writers that pick a format by extension still work),
/// renamed over `dest` by [`AtomicFile::commit`]. Dropped without
/// `commit`, the temporary file is removed and `dest` is untouched.
#[derive(Debug)]
pub struct AtomicFile {
    tmp: tempfile::NamedTempFile,
    dest: PathBuf,
}

impl AtomicFile {
    /// Creates the temporary file for `dest` in `dest`'s directory.
    pub fn create(dest: &Path) -> std::io::Result<AtomicFile> {
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let suffix = dest
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        let tmp = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(&format!(".tmp{suffix}"))
            .tempfile_in(dir)?;
        Ok(AtomicFile {
            tmp,
            dest: dest.to_path_buf(),
        })
    }

    /// The temporary file's path (for writers that want a path).
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// The temporary file, to write to.
    pub fn file(&mut self) -> &mut File {
        self.tmp.as_file_mut()
    }

    /// Flushes to disk and renames the temporary file over the destination.
    pub fn commit(mut self) -> std::io::Result<()> {
        self.tmp.as_file_mut().flush()?;
        self.tmp.as_file().sync_all()?;
        self.tmp.persist(&self.dest).map_err(|e| e.error)?;
        Ok(())
    }
}

/// Writes `dest` atomically with `write`, which gets the temporary file.
pub fn write_atomic<T, E>(
    dest: &Path,
    write: impl FnOnce(&mut File) -> Result<T, E>,
) -> Result<T, E>
where
    E: From<std::io::Error>,
{
    let mut f = AtomicFile::create(dest)?;
    let v = write(f.file())?;
    f.commit()?;
    Ok(v)
}

/// `name` (a campaign's, a procedure's: data from a definition file) as a
/// file name that stays in its folder: every character but ASCII letters,
/// digits, `-`, `_` and `.` becomes `_`, and leading dots are dropped, so
/// `../../ESCAPED` is `_.._ESCAPED` and `/etc/x` is `_etc_x`. Never empty.
pub fn safe_file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let s = s.trim_start_matches('.');
    if s.is_empty() {
        "_".to_string()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod stem_tests {
    use super::safe_file_stem;

    #[test]
    fn names_stay_in_their_folder() {
        assert_eq!(safe_file_stem("../../ESCAPED"), "_.._ESCAPED");
        assert_eq!(safe_file_stem("/etc/passwd"), "_etc_passwd");
        assert_eq!(safe_file_stem("campaign-ch7"), "campaign-ch7");
        assert_eq!(safe_file_stem(".."), "_");
        assert_eq!(safe_file_stem("a\u{1b}[2Jb"), "a__2Jb");
        for n in ["../../x", "/abs", "..", "a/b/../../c"] {
            let p = std::path::Path::new("figs").join(format!("{}.png", safe_file_stem(n)));
            assert_eq!(p.parent(), Some(std::path::Path::new("figs")), "{n}");
        }
    }
}
