//! Library errors. Definition errors always name the file, the line, the
//! field and what is allowed; the CLI maps them to exit code 2.

use std::path::{Path, PathBuf};

/// An error in a specimen, procedure or campaign definition (or an override).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {}{}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), field.as_ref().map(|f| format!("field `{f}`: ")).unwrap_or_default(), message)]
pub struct DefinitionError {
    /// The file (or `--set` for command-line overrides).
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// The offending field (dotted path), when known.
    pub field: Option<String>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl DefinitionError {
    /// From a TOML parse or deserialisation error, with the line taken from its span.
    pub fn from_toml(file: &Path, text: &str, e: &toml::de::Error) -> DefinitionError {
        let line = e.span().map(|s| line_of_offset(text, s.start));
        let mut msg = e.message().trim().to_string();
        let control_character = msg.is_empty();
        if control_character {
            // toml gives no message for a stray control character (a bare
            // CR, a NUL): say what is there and what TOML allows.
            let c = e
                .span()
                .and_then(|s| text.get(s.start..))
                .and_then(|t| t.chars().next());
            msg = match c {
                Some(c) => format!(
                    "unexpected character {c:?} (U+{:04X}): TOML allows no control characters but tab, and CR only before LF",
                    c as u32
                ),
                None => "invalid TOML here".to_string(),
            };
        }
        // The field: toml quotes it in backticks for unknown or missing
        // fields (elsewhere backticks quote a value: "invalid type: integer
        // `1`"); otherwise it is the key assigned on the offending line. A
        // stray control character belongs to no field.
        let named = [
            "unknown field",
            "missing field",
            "duplicate field",
            "duplicate key",
        ]
        .iter()
        .any(|p| msg.starts_with(p));
        let from_message = named
            .then(|| msg.split('`').nth(1).map(str::to_string))
            .flatten();
        let field = from_message.or_else(|| {
            if control_character {
                return None;
            }
            let l = line?;
            let (k, _) = text.lines().nth(l - 1)?.split_once('=')?;
            let k = k.trim().trim_matches('"');
            (!k.is_empty() && !k.starts_with('#') && !k.chars().any(char::is_control))
                .then(|| k.to_string())
        });
        // A parser "expected ..." on a line that is no TOML at all (a
        // foreign file, e.g. a symlink planted to /etc/passwd): say what the
        // line holds, so that toml's "expected `.`, `=`" is not read as a
        // field named `.`.
        if !control_character
            && !named
            && msg.starts_with("expected")
            && let Some(t) = line
                .and_then(|l| text.lines().nth(l - 1))
                .map(str::trim)
                .filter(|t| !t.contains('=') && !t.starts_with('['))
        {
            let shown: String = t.chars().take(60).collect();
            let more = if t.chars().count() > 60 { "..." } else { "" };
            msg = format!(
                "the line `{}{more}` is neither `key = value` nor a `[table]` header, so this is no TOML definition (the parser {msg}){}",
                shown.escape_debug(),
                symlink_note(file)
            );
        }
        // A control character on the offending line is what toml choked
        // on, whatever its message says: name it.
        if !control_character
            && let Some(c) = line
                .and_then(|l| text.lines().nth(l - 1))
                .and_then(|t| t.chars().find(|c| c.is_control() && *c != '\t'))
        {
            msg = format!(
                "{msg} (the line holds the control character U+{:04X}; TOML allows none but tab)",
                c as u32
            );
        }
        DefinitionError {
            file: file.to_path_buf(),
            line,
            field,
            message: msg,
        }
    }

    /// A validation error of `field`, with the line found in `text`.
    pub fn field(
        file: &Path,
        text: &str,
        field: &str,
        message: impl Into<String>,
    ) -> DefinitionError {
        // A key inside an inline table (`mcs = { alpha = 0 }`) has no line
        // of its own: fall back to the line of the nearest enclosing key.
        let mut line = line_of_key(text, field);
        let mut parent = field;
        while line.is_none() {
            let Some((p, _)) = parent.rsplit_once('.') else {
                break;
            };
            parent = p;
            line = line_of_key(text, parent).or_else(|| line_of_table(text, parent));
        }
        DefinitionError {
            file: file.to_path_buf(),
            line,
            field: Some(field.to_string()),
            message: message.into(),
        }
    }

    /// Re-attributes a validation error to the `--set KEY=VALUE` override of
    /// its field, if there is one: the file's line then holds a value that
    /// was replaced, so the line is dropped and the override is named.
    pub fn after_sets(mut self, sets: &[String]) -> DefinitionError {
        let Some(field) = &self.field else {
            return self;
        };
        let set = sets.iter().rev().find(|s| {
            s.split_once('=')
                .is_some_and(|(k, _)| k.trim() == field.as_str())
        });
        if let Some(set) = set {
            self.line = None;
            self.message = format!("{} (set by --set {set})", self.message);
        }
        self
    }

    /// The file could not be read.
    pub fn io(file: &Path, e: std::io::Error) -> DefinitionError {
        let message = if e.kind() == std::io::ErrorKind::InvalidData {
            format!(
                "cannot read: not UTF-8 text, so not a TOML definition (a binary file?){}",
                symlink_note(file)
            )
        } else {
            format!("cannot read: {e}{}", symlink_note(file))
        };
        DefinitionError {
            file: file.to_path_buf(),
            line: None,
            field: None,
            message,
        }
    }

    /// Any other problem with the file as a whole.
    pub fn other(file: &Path, message: impl Into<String>) -> DefinitionError {
        DefinitionError {
            file: file.to_path_buf(),
            line: None,
            field: None,
            message: message.into(),
        }
    }
}

/// One line on stderr from the library (a warning the caller also gets as
/// data), never a panic: `eprintln!` panics when stderr is a full device,
/// and there is then nowhere to report it, so a failed write is dropped.
pub(crate) fn say(line: std::fmt::Arguments) {
    use std::io::Write;
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "{line}").and_then(|()| e.flush());
}

/// `" (a symlink to TARGET)"` when `file` is a symbolic link, else empty:
/// a definition that is a link to a foreign file says where it leads.
fn symlink_note(file: &Path) -> String {
    match std::fs::read_link(file) {
        Ok(target) => format!(" ({} is a symlink to {})", file.display(), target.display()),
        Err(_) => String::new(),
    }
}

/// 1-based line number of byte `offset` in `text`. Counts bytes, so an
/// offset past the end or inside a multi-byte character cannot panic (a
/// `&text[..offset]` slice would).
pub fn line_of_offset(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

/// 1-based line where a dotted `key` (`mcs.alpha` or `alpha`) is assigned,
/// either as `alpha =` inside `[mcs]` or as `mcs.alpha =`.
pub fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let (table, leaf) = match key.rsplit_once('.') {
        Some((t, l)) => (t, l),
        None => ("", key),
    };
    let mut current = String::new();
    for (i, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.starts_with('[') {
            current = l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            continue;
        }
        if let Some((k, _)) = l.split_once('=') {
            let k = k.trim().trim_matches('"');
            let full = if current.is_empty() {
                k.to_string()
            } else {
                format!("{current}.{k}")
            };
            if full == key || (table.is_empty() && current.is_empty() && k == leaf) {
                return Some(i + 1);
            }
        }
    }
    None
}

/// 1-based line of the header `[table]` (or `[[table]]`).
fn line_of_table(text: &str, table: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            let l = l.trim();
            l.starts_with('[') && l.trim_matches(|c| c == '[' || c == ']').trim() == table
        })
        .map(|i| i + 1)
}

/// Applies one `KEY=VALUE` override by dotted path. VALUE is read as a TOML
/// value (number, boolean, array, quoted string); anything else is a string.
pub fn apply_set(table: &mut toml::Table, set: &str) -> Result<(), DefinitionError> {
    let file = Path::new("--set");
    let Some((key, raw)) = set.split_once('=') else {
        return Err(DefinitionError::other(
            file,
            format!("`{set}`: expected KEY=VALUE, for example mcs.alpha=0.1"),
        ));
    };
    let key = key.trim();
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {}", raw.trim())) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or(toml::Value::String(raw.to_string())),
        // A bare word (`hold`, `ramp-to-zero`) is a string; anything that
        // starts like a number, array, table or quoted string and does not
        // parse is an error in that value (`[1e400]`, `"unclosed`).
        Err(e)
            if raw
                .trim()
                .starts_with(|c: char| c.is_ascii_digit() || "+-.[{\"'".contains(c)) =>
        {
            return Err(DefinitionError {
                file: file.into(),
                line: None,
                field: Some(key.trim().into()),
                message: format!(
                    "`{}` is not a valid TOML value: {}",
                    raw.trim(),
                    e.message().trim()
                ),
            });
        }
        Err(_) => toml::Value::String(raw.trim().to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(DefinitionError {
            file: file.into(),
            line: None,
            field: Some(key.into()),
            message: "empty key segment".into(),
        });
    }
    set_path(table, &parts, value).map_err(|message| DefinitionError {
        file: file.into(),
        line: None,
        field: Some(key.into()),
        message,
    })
}

/// Sets `parts` (a dotted key split at its dots) in `table` to `value`,
/// making the tables on the way. A number after an array's name is one of
/// its entries, counted from 1 as the record counts blocks and segments
/// (`blocks.2.cycles` is the second `[[blocks]]` table's `cycles`); the
/// entry must exist. Err: what is wrong, for the message.
fn set_path(table: &mut toml::Table, parts: &[&str], value: toml::Value) -> Result<(), String> {
    let (&p, rest) = parts.split_first().ok_or("empty key")?;
    if rest.is_empty() {
        table.insert(p.to_string(), value);
        return Ok(());
    }
    let entry = table
        .entry(p.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    match entry {
        toml::Value::Table(t) => set_path(t, rest, value),
        toml::Value::Array(a) => {
            let n = a.len();
            let i = rest[0]
                .parse::<usize>()
                .ok()
                .filter(|i| (1..=n).contains(i))
                .ok_or_else(|| {
                    format!(
                        "`{p}` is an array of {n} entries: the segment after it is an entry's \
                         number, 1 to {n} (`{p}.1.NAME=VALUE`), not `{}`",
                        rest[0]
                    )
                })?;
            let item = &mut a[i - 1];
            match (item, &rest[1..]) {
                (item, []) => {
                    *item = value;
                    Ok(())
                }
                (toml::Value::Table(t), more) => set_path(t, more, value),
                (_, _) => Err(format!("`{p}.{i}` is a value, not a table")),
            }
        }
        _ => Err(format!("`{p}` is not a table")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_keys_in_tables_and_dotted() {
        let t = "name = \"x\"\ninterval_s = 0.02\n[mcs]\nalpha = 0.1\n";
        assert_eq!(line_of_key(t, "interval_s"), Some(2));
        assert_eq!(line_of_key(t, "mcs.alpha"), Some(4));
        assert_eq!(line_of_key(t, "alpha"), None);
        assert_eq!(line_of_key("mcs.beta = 1\n", "mcs.beta"), Some(1));
    }

    #[test]
    fn toml_errors_without_a_message_get_one() {
        for text in ["\r\0", "a = 1\n\r"] {
            let e = toml::from_str::<toml::Table>(text).unwrap_err();
            let d = DefinitionError::from_toml(Path::new("f.toml"), text, &e);
            assert!(
                d.message.contains("unexpected character") && d.line.is_some(),
                "{d}"
            );
        }
    }

    #[test]
    fn inline_tables_give_the_line_of_their_key() {
        let t = "name = \"x\"\nmcs = { alpha = 0.0 }\n";
        let e = DefinitionError::field(Path::new("p.toml"), t, "mcs.alpha", "bad");
        assert_eq!(e.line, Some(2));
        let t = "name = \"x\"\n[ramp]\nunload = true\n";
        let e = DefinitionError::field(Path::new("p.toml"), t, "ramp.stop_strain", "bad");
        assert_eq!(e.line, Some(2));
        let e = DefinitionError::field(Path::new("p.toml"), t, "cycles", "bad");
        assert_eq!(e.line, None);
    }

    #[test]
    fn after_sets_names_the_override() {
        let text = "[mcs]\nalpha = 0.1\n";
        let e = DefinitionError::field(Path::new("p.toml"), text, "mcs.alpha", "bad");
        assert_eq!(e.line, Some(2));
        let e = e.after_sets(&["mcs.alpha=-1".into()]);
        assert_eq!(e.line, None);
        assert_eq!(
            e.to_string(),
            "p.toml: field `mcs.alpha`: bad (set by --set mcs.alpha=-1)"
        );
        let e = DefinitionError::field(Path::new("p.toml"), text, "mcs.alpha", "bad");
        assert_eq!(e.after_sets(&["mcs.beta=1".into()]).line, Some(2));
    }

    #[test]
    fn line_of_offset_never_panics() {
        let t = "a\né = 1\n";
        assert_eq!(line_of_offset(t, 0), 1);
        assert_eq!(line_of_offset(t, 3), 2); // inside `é`
        assert_eq!(line_of_offset(t, 10_000), 3);
    }
}
