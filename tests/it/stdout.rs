//! Writing errors are errors, never panics (issue 22 item 11): a closed
//! pipe, a full device, and a table cell wider than 65 535 characters.

use std::io::{BufRead, BufReader};
use std::process::Stdio;

use crate::common::{bin, run_command};

/// A database with one short elastic test (20 000 samples, every tick kept).
fn one_test(dir: &tempfile::TempDir) -> std::path::PathBuf {
    let db = dir.path().join("s.sqlite");
    let o = run_command(
        &db,
        "elastic",
        "al-d10",
        "pi",
        &["--rig", "nominal"],
        &["cycles=8", "interval_s=0.001"],
    )
    .output()
    .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    db
}

fn no_panic(stderr: &[u8]) {
    let e = String::from_utf8_lossy(stderr);
    assert!(!e.contains("panicked"), "{e}");
    assert!(!e.contains("RUST_BACKTRACE"), "{e}");
}

#[test]
fn a_closed_pipe_ends_quietly_with_exit_0() {
    let dir = tempfile::tempdir().unwrap();
    let db = one_test(&dir);
    for args in [
        vec!["sql", "SELECT * FROM samples"],
        vec!["show", "1"],
        vec!["results"],
    ] {
        let mut child = bin()
            .args(&args)
            .arg("--db")
            .arg(&db)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // `| head -1`: read one line, then close the pipe.
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        assert!(!first.is_empty(), "{args:?} printed nothing");
        let o = child.wait_with_output().unwrap();
        no_panic(&o.stderr);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn a_full_device_is_one_error_line_and_exit_1() {
    if !std::path::Path::new("/dev/full").exists() {
        eprintln!("no /dev/full on this machine: skipped");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let db = one_test(&dir);
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let runs: Vec<std::process::Command> = vec![
        {
            let mut c = bin();
            c.args(["results", "--db"]).arg(&db);
            c
        },
        {
            let mut c = bin();
            c.args(["show", "1", "--json", "--db"]).arg(&db);
            c
        },
        run_command(
            &db,
            "elastic",
            "al-d10",
            "pi",
            &["--rig", "nominal", "--json"],
            &["cycles=1"],
        ),
    ];
    for mut c in runs {
        let o = c.stdout(full()).output().unwrap();
        no_panic(&o.stderr);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{c:?}: {e}");
        assert!(e.contains("cannot write to standard output"), "{e}");
    }
    // The run that could not print its answer still recorded its test.
    let o = bin()
        .args(["results", "--json", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.as_array().map(|a| a.len()), Some(2), "{v}");
}

#[test]
fn a_cell_over_65535_characters_is_printed_whole() {
    let dir = tempfile::tempdir().unwrap();
    let db = one_test(&dir);
    let o = bin()
        .args([
            "sql",
            "SELECT group_concat(tick) AS ticks FROM samples",
            "--db",
        ])
        .arg(&db)
        .output()
        .unwrap();
    no_panic(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let cell = text.lines().nth(2).unwrap_or_default();
    assert!(cell.len() > 65_535, "{} characters", cell.len());
    assert!(
        cell.starts_with("0,1,2,"),
        "{}",
        &cell[..40.min(cell.len())]
    );
}

/// Standard error on a full device (`2>/dev/full`): a failing command keeps
/// its own exit code (2 for a bad definition, 1 for a missing database
/// folder, 0 for a run whose warnings cannot be printed) instead of
/// panicking with 101 in `eprintln!`.
#[test]
fn a_full_stderr_keeps_the_exit_code() {
    if !std::path::Path::new("/dev/full").exists() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("e.sqlite");
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let cases: Vec<(std::process::Command, i32)> = vec![
        (
            run_command(&db, "elastic", "no-such-bar", "pi", &[], &[]),
            2,
        ),
        (
            {
                let mut c = bin();
                c.args(["results", "--db"])
                    .arg(dir.path().join("no/such/folder/x.sqlite"));
                c
            },
            1,
        ),
        (
            // D > t_s/10 warns on stderr; the run itself completes.
            run_command(
                &db,
                "elastic",
                "al-d10",
                "mcs",
                &["--rig", "nominal"],
                &["cycles=1", "mcs.ts_s=0.05", "interval_s=0.01"],
            ),
            0,
        ),
    ];
    for (mut c, code) in cases {
        let o = c.stdout(Stdio::null()).stderr(full()).output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{c:?}");
    }
}
