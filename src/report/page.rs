//! The parts every HTML report shares: escaping, the page head, where the
//! page goes (`--out` a folder or one `.html` file), the figures inlined
//! as SVG, and the atomic write.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::error::ReportError;

/// Escapes text for HTML.
pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The head of a report page titled `title`, and its heading.
pub(super) fn html_head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\
         body{{font-family:sans-serif;max-width:1450px;margin:2em auto;color:#222}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:left}}\
         td.num{{text-align:right;font-variant-numeric:tabular-nums}}tr.flag td{{background:#fde2e0}}\
         pre{{background:#f5f5f5;padding:8px;overflow-x:auto}}</style></head><body>\n<h1>{}</h1>\n",
        esc(title),
        esc(title)
    )
}

/// Whether `--out` names an HTML file rather than a folder.
fn is_html_file(out: &Path) -> bool {
    out.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("html") || e.eq_ignore_ascii_case("htm"))
        && !out.is_dir()
}

/// The report's HTML file: `out` itself when it names an `.html` (or
/// `.htm`) file, else `file` in the folder `out`.
pub(super) fn page_path(out: &Path, file: &str) -> PathBuf {
    if is_html_file(out) {
        return out.to_path_buf();
    }
    out.join(file)
}

/// For `--out FILE.html`, a temporary folder beside the file for its
/// figures (inlined, then removed with the folder); none for a folder.
pub(super) fn scratch_dir(out: &Path) -> Result<Option<tempfile::TempDir>, ReportError> {
    if !is_html_file(out) {
        return Ok(None);
    }
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let dir = tempfile::Builder::new()
        .prefix(".servotest-report-")
        .tempdir_in(parent)
        .map_err(|source| ReportError::Io {
            what: "creating a temporary folder in",
            path: parent.to_path_buf(),
            source,
        })?;
    Ok(Some(dir))
}

/// The SVG files of `files` with their text, to inline in a page.
pub(super) fn svgs(files: &[PathBuf]) -> Result<Vec<(&Path, String)>, ReportError> {
    files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
        .map(|f| {
            let svg = std::fs::read_to_string(f).map_err(|source| ReportError::Io {
                what: "reading",
                path: f.clone(),
                source,
            })?;
            Ok((f.as_path(), svg))
        })
        .collect()
}

/// Writes the page `html` to `path` atomically.
pub(super) fn write_page(path: &Path, html: &str) -> Result<(), ReportError> {
    crate::output::write_atomic(path, |f| f.write_all(html.as_bytes())).map_err(|source| {
        ReportError::Io {
            what: "writing",
            path: path.to_path_buf(),
            source,
        }
    })
}
