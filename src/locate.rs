//! Where servotest's files are: the folders its definitions (procedures,
//! campaigns, specimens, frames) are looked up in, and the default database.
//!
//! **Definitions** are looked up by name in `./procedures/`, `./specimens/`,
//! `./frames/` (`local`), then `$SERVOTEST_HOME/...` (`home`), then the shipped ones in
//! the source tree the binary was built from (`shipped`): the first folder
//! with `NAME.toml` wins, a listing is the union, and a name given as a path
//! (with `/` or ending in `.toml`) is that file. **The default database** (no
//! `--db`) is `$SERVOTEST_HOME/db/servotest.sqlite`, else `servotest.sqlite`
//! in the XDG data folder (`$XDG_DATA_HOME/servotest/`, or
//! `$HOME/.local/share/servotest/`), else `./servotest.sqlite`. The rules in
//! full, and why the XDG rule is written here rather than taken from a
//! crate: docs/reference/definitions.md.

use std::path::{Path, PathBuf};

use crate::error::DefinitionError;

/// The environment variable naming a folder of the user's own definitions
/// (`procedures/`, `specimens/`, `frames/`) and its database (`db/servotest.sqlite`).
pub const HOME_VAR: &str = "SERVOTEST_HOME";

/// The file name of the default database.
pub const DB_FILE: &str = "servotest.sqlite";

/// Where a definition folder comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    /// The current folder.
    Local,
    /// `$SERVOTEST_HOME`.
    Home,
    /// The definitions shipped with servotest (or a folder given explicitly).
    Shipped,
}

impl Origin {
    /// `local`, `home` or `shipped`.
    pub fn as_str(self) -> &'static str {
        match self {
            Origin::Local => "local",
            Origin::Home => "home",
            Origin::Shipped => "shipped",
        }
    }
}

/// The folder the shipped definitions are in: the source tree the binary
/// was built from.
pub fn shipped_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The roots that hold `procedures/`, `specimens/` and `frames/`, highest priority
/// first.
#[derive(Debug, Clone, PartialEq)]
pub struct Roots {
    roots: Vec<(Origin, PathBuf)>,
}

impl Roots {
    /// The lookup order of the module doc: the current folder, then
    /// `$SERVOTEST_HOME`, then the shipped definitions.
    pub fn from_env() -> Roots {
        let mut roots = vec![(Origin::Local, PathBuf::from("."))];
        if let Some(h) = std::env::var_os(HOME_VAR).filter(|h| !h.is_empty()) {
            roots.push((Origin::Home, PathBuf::from(h)));
        }
        roots.push((Origin::Shipped, shipped_root()));
        Roots { roots }
    }

    /// One root, its definitions counted as shipped (tests, a campaign's
    /// own folder).
    pub fn single(root: impl Into<PathBuf>) -> Roots {
        Roots {
            roots: vec![(Origin::Shipped, root.into())],
        }
    }

    /// The folders of one kind (`procedures`, `specimens`, `frames`), in lookup
    /// order: those that exist, each once. With only one root, its folder
    /// is kept even when missing, so that the error names it.
    pub fn dirs(&self, kind: &str) -> Dirs {
        if let [(origin, root)] = self.roots.as_slice() {
            return Dirs {
                dirs: vec![(*origin, root.join(kind))],
            };
        }
        let existing: Vec<(Origin, PathBuf)> = self
            .roots
            .iter()
            .map(|(o, r)| (*o, r.join(kind)))
            .filter(|(_, d)| d.is_dir())
            .collect();
        let mut dirs: Vec<(Origin, PathBuf)> = Vec::new();
        for (i, (o, d)) in existing.iter().enumerate() {
            let same_as_later = existing[i + 1..]
                .iter()
                .any(|(_, later)| same_dir(d, later));
            if !same_as_later {
                dirs.push((*o, d.clone()));
            }
        }
        if dirs.is_empty() {
            // Nothing exists: name the shipped folder in the error.
            if let Some((o, r)) = self.roots.last() {
                dirs.push((*o, r.join(kind)));
            }
        }
        Dirs { dirs }
    }
}

impl From<PathBuf> for Roots {
    fn from(root: PathBuf) -> Roots {
        Roots::single(root)
    }
}

impl From<&Path> for Roots {
    fn from(root: &Path) -> Roots {
        Roots::single(root)
    }
}

impl From<&str> for Roots {
    fn from(root: &str) -> Roots {
        Roots::single(root)
    }
}

/// Whether two folders are the same one (by their canonical paths).
fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The folders one kind of definition is looked up in, highest priority
/// first.
#[derive(Debug, Clone, PartialEq)]
pub struct Dirs {
    dirs: Vec<(Origin, PathBuf)>,
}

/// One definition file found in [`Dirs`].
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// Its name (the file stem).
    pub name: String,
    /// The file.
    pub path: PathBuf,
    /// The folder it was found in.
    pub origin: Origin,
}

impl From<&Path> for Dirs {
    fn from(dir: &Path) -> Dirs {
        Dirs {
            dirs: vec![(Origin::Shipped, dir.to_path_buf())],
        }
    }
}

impl From<&PathBuf> for Dirs {
    fn from(dir: &PathBuf) -> Dirs {
        Dirs::from(dir.as_path())
    }
}

impl From<PathBuf> for Dirs {
    fn from(dir: PathBuf) -> Dirs {
        Dirs {
            dirs: vec![(Origin::Shipped, dir)],
        }
    }
}

impl From<&Dirs> for Dirs {
    fn from(d: &Dirs) -> Dirs {
        d.clone()
    }
}

impl Dirs {
    /// The folders, highest priority first.
    pub fn folders(&self) -> impl Iterator<Item = (Origin, &Path)> {
        self.dirs.iter().map(|(o, d)| (*o, d.as_path()))
    }

    /// Resolves a definition given as a path (contains `/` or ends in
    /// `.toml`) or as a name looked up in the folders in order.
    pub fn resolve(&self, name_or_path: &str, what: &str) -> Result<PathBuf, DefinitionError> {
        if name_or_path.ends_with(".toml") || name_or_path.contains('/') {
            let path = PathBuf::from(name_or_path);
            if path.is_file() {
                return Ok(path);
            }
            return Err(self.unknown(&path, what));
        }
        let file = format!("{name_or_path}.toml");
        if let Some(p) = self
            .dirs
            .iter()
            .map(|(_, d)| d.join(&file))
            .find(|p| p.is_file())
        {
            return Ok(p);
        }
        let first = self
            .dirs
            .first()
            .map(|(_, d)| d.join(&file))
            .unwrap_or_else(|| PathBuf::from(&file));
        Err(self.unknown(&first, what))
    }

    fn unknown(&self, path: &Path, what: &str) -> DefinitionError {
        let known = self
            .list(what)
            .map(|v| {
                v.iter()
                    .map(|f| f.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        let folders = self
            .dirs
            .iter()
            .map(|(_, d)| d.display().to_string())
            .collect::<Vec<_>>()
            .join(", ");
        DefinitionError::other(
            path,
            format!("no such {what}; known {what}s in {folders}: {known}"),
        )
    }

    /// Every `.toml` file of the folders, by name; a name in an earlier
    /// folder hides the same name in a later one. Sorted by name.
    pub fn list(&self, what: &str) -> Result<Vec<Found>, DefinitionError> {
        let mut out: Vec<Found> = Vec::new();
        for (origin, dir) in &self.dirs {
            for path in toml_files(dir, what)? {
                let Some(name) = path.file_stem().map(|s| s.to_string_lossy().into_owned()) else {
                    continue;
                };
                if !out.iter().any(|f| f.name == name) {
                    out.push(Found {
                        name,
                        path,
                        origin: *origin,
                    });
                }
            }
        }
        out.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(out)
    }
}

/// The `.toml` files in `dir`, sorted.
fn toml_files(dir: &Path, what: &str) -> Result<Vec<PathBuf>, DefinitionError> {
    let rd = std::fs::read_dir(dir).map_err(|e| {
        DefinitionError::other(dir, format!("cannot read the {what} directory: {e}"))
    })?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// The default database (module doc): `$SERVOTEST_HOME/db/servotest.sqlite`,
/// else the per-user data folder's `servotest/servotest.sqlite`, else
/// `./servotest.sqlite`.
pub fn default_db() -> PathBuf {
    if let Some(h) = std::env::var_os(HOME_VAR).filter(|h| !h.is_empty()) {
        return PathBuf::from(h).join("db").join(DB_FILE);
    }
    let absolute = |v: &str| {
        std::env::var_os(v)
            .map(PathBuf::from)
            .filter(|p| p.is_absolute())
    };
    let data = absolute("XDG_DATA_HOME")
        .or_else(|| absolute("HOME").map(|h| h.join(".local").join("share")));
    match data {
        Some(d) => d.join("servotest").join(DB_FILE),
        None => PathBuf::from(DB_FILE),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(p: &Path, text: &str) {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }

    #[test]
    fn a_local_folder_adds_to_the_shipped_one_and_overrides_by_name() {
        let local = tempfile::tempdir().unwrap();
        let shipped = tempfile::tempdir().unwrap();
        write(&shipped.path().join("procedures/a.toml"), "a");
        write(&shipped.path().join("procedures/b.toml"), "b");
        write(&local.path().join("procedures/b.toml"), "local b");
        write(&local.path().join("procedures/c.toml"), "c");
        let roots = Roots {
            roots: vec![
                (Origin::Local, local.path().into()),
                (Origin::Shipped, shipped.path().into()),
            ],
        };
        let d = roots.dirs("procedures");
        let l = d.list("procedure").unwrap();
        let names: Vec<(&str, Origin)> = l.iter().map(|f| (f.name.as_str(), f.origin)).collect();
        assert_eq!(
            names,
            [
                ("a", Origin::Shipped),
                ("b", Origin::Local),
                ("c", Origin::Local)
            ]
        );
        assert_eq!(
            d.resolve("b", "procedure").unwrap(),
            local.path().join("procedures/b.toml")
        );
        assert_eq!(
            d.resolve("a", "procedure").unwrap(),
            shipped.path().join("procedures/a.toml")
        );
        let e = d.resolve("zz", "procedure").unwrap_err().to_string();
        assert!(
            e.contains("no such procedure") && e.contains("a, b, c"),
            "{e}"
        );
        // No specimens anywhere: the shipped folder is named.
        let e = roots.dirs("specimens").list("specimen").unwrap_err();
        assert_eq!(e.file, shipped.path().join("specimens"));
    }

    #[test]
    fn the_same_folder_twice_counts_once_as_the_later_origin() {
        let shipped = tempfile::tempdir().unwrap();
        write(&shipped.path().join("specimens/s.toml"), "s");
        let roots = Roots {
            roots: vec![
                (Origin::Local, shipped.path().join("specimens/..")),
                (Origin::Shipped, shipped.path().into()),
            ],
        };
        let d = roots.dirs("specimens");
        assert_eq!(d.folders().count(), 1);
        assert_eq!(d.list("specimen").unwrap()[0].origin, Origin::Shipped);
    }
}
