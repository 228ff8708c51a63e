//! Standard output that never panics. `println!` panics when stdout is a
//! closed pipe (`servotest sql ... | head -1`) or a full device
//! (`results > /dev/full`); every line the CLI prints goes through
//! [`outln!`] instead. The first write error is kept and every
//! later write skipped; `main_with_args` calls [`finish`] last, which
//! flushes and turns a kept error into the exit code: a closed pipe is the
//! reader's choice and exits quietly with the command's own code (as
//! ripgrep does), any other write error is one line on stderr and exit 1.
//! Control characters are printed escaped ([`escape_controls`]).
//!
//! Standard error likewise: `eprintln!` panics when stderr is a full device
//! (`2>/dev/full`), turning a clear exit 2 into a panic's 101. Messages go
//! through [`errln!`] and [`errp!`], which drop what cannot be written:
//! there is nowhere left to report it, and the exit code still tells.

use std::fmt;
use std::io::{ErrorKind, Write};
use std::sync::Mutex;

/// The first write error on stdout, if any.
static FAILED: Mutex<Option<std::io::Error>> = Mutex::new(None);

fn failed() -> bool {
    FAILED.lock().map(|f| f.is_some()).unwrap_or(true)
}

fn keep(e: std::io::Error) {
    if let Ok(mut f) = FAILED.lock() {
        f.get_or_insert(e);
    }
}

/// Writes `args` to stdout unless an earlier write failed.
pub fn write(args: fmt::Arguments) {
    if failed() {
        return;
    }
    let text = args.to_string();
    let shown = escape_controls(&text);
    if let Err(e) = std::io::stdout().lock().write_all(shown.as_bytes()) {
        keep(e);
    }
}

/// Writes `args` to stderr, escaped; a write error is dropped (see the
/// module doc).
pub fn write_err(args: fmt::Arguments) {
    let text = args.to_string();
    let shown = escape_controls(&text);
    let mut e = std::io::stderr().lock();
    let _ = e.write_all(shown.as_bytes()).and_then(|()| e.flush());
}

/// `text` with every control character but newline and tab written as
/// `\u{..}`: names and values from definitions and records are data, and
/// an ESC sequence in a procedure's name must not clear the screen.
fn escape_controls(text: &str) -> std::borrow::Cow<'_, str> {
    if !text
        .chars()
        .any(|c| c.is_control() && c != '\n' && c != '\t')
    {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if c.is_control() && c != '\n' && c != '\t' {
            out.push_str(&c.escape_unicode().to_string());
        } else {
            out.push(c);
        }
    }
    std::borrow::Cow::Owned(out)
}

/// Flushes stdout and maps the first write error to the exit code:
/// `code` if none or a closed pipe, 1 (with one line on stderr) otherwise.
pub fn finish(code: i32) -> i32 {
    if !failed()
        && let Err(e) = std::io::stdout().lock().flush()
    {
        keep(e);
    }
    let Ok(mut f) = FAILED.lock() else {
        return super::common::EXIT_FAILURE;
    };
    match f.take() {
        None => code,
        Some(e) if e.kind() == ErrorKind::BrokenPipe => code,
        Some(e) => {
            write_err(format_args!(
                "servotest: cannot write to standard output: {e}\n"
            ));
            super::common::EXIT_FAILURE
        }
    }
}

/// `println!` without the panic: see the module documentation.
macro_rules! outln {
    () => {
        $crate::cli::out::write(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::cli::out::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprintln!` that never panics: one line on stderr, dropped if stderr
/// cannot take it.
macro_rules! errln {
    () => {
        $crate::cli::out::write_err(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::cli::out::write_err(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprint!` that never panics (a progress line without its newline).
macro_rules! errp {
    ($($arg:tt)*) => {
        $crate::cli::out::write_err(format_args!($($arg)*))
    };
}
