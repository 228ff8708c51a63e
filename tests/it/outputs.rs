//! Outputs (issue 22, data loss): no output may overwrite the database, its
//! `-wal`/`-shm` or an input file; every output is written atomically; and
//! a recorder that cannot write any more stops the test under control.

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{bin, json, on_db, run_command, run_short, wait_until_above};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file in `dir` with its bytes, sorted by name.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Exit 2, one message naming `option` and `path`, no panic.
fn refused(o: &Output, option: &str, path: &Path) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(option), "{option} named: {err}");
    assert!(
        err.contains(&path.display().to_string()),
        "{} named: {err}",
        path.display()
    );
    assert!(err.contains("refused"), "{err}");
}

fn export(db: &Path, csv: &Path) -> Output {
    bin()
        .args(["export", "1", "--csv"])
        .arg(csv)
        .arg("--db")
        .arg(db)
        .output()
        .unwrap()
}

#[test]
fn an_output_onto_the_database_is_refused_and_the_database_is_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.db");
    assert!(
        run_short(&db).status.success(),
        "{}",
        stderr(&run_short(&db))
    );
    let link = dir.path().join("link.db");
    std::os::unix::fs::symlink(&db, &link).unwrap();
    let before = snapshot(dir.path());
    let mut dotted = dir.path().to_path_buf();
    dotted.push(".");
    dotted.push("s.db");
    let wal = PathBuf::from(format!("{}-wal", db.display()));
    let shm = PathBuf::from(format!("{}-shm", db.display()));
    for out in [&db, &dotted, &link, &wal, &shm] {
        refused(&export(&db, out), "--csv", out);
    }
    // The database named through the symlink, the output as the file.
    refused(&export(&link, &db), "--csv", &db);
    // `run --rrd` onto the database: refused before a record is created.
    let o = run_command(&db, "elastic", "al-d10", "pi", &[], &["cycles=1"])
        .arg("--rrd")
        .arg(&dotted)
        .output()
        .unwrap();
    refused(&o, "--rrd", &dotted);
    // `run --rrd` onto its own procedure file (an input).
    let proc_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("procedures/elastic.toml");
    let proc_before = std::fs::read(&proc_file).unwrap();
    let o = run_command(&db, "elastic", "al-d10", "pi", &[], &["cycles=1"])
        .arg("--rrd")
        .arg(&proc_file)
        .output()
        .unwrap();
    refused(&o, "--rrd", &proc_file);
    assert_eq!(std::fs::read(&proc_file).unwrap(), proc_before);
    assert_eq!(
        snapshot(dir.path()),
        before,
        "nothing written, nothing changed"
    );
    // A figure onto the database: a database that has a figure's name.
    let fig_db = dir.path().join("test-1-signals.png");
    std::fs::copy(&db, &fig_db).unwrap();
    let before = snapshot(dir.path());
    let o = bin()
        .args(["plot", "1", "--out"])
        .arg(dir.path())
        .arg("--db")
        .arg(&fig_db)
        .output()
        .unwrap();
    refused(&o, "--out", &fig_db);
    assert_eq!(snapshot(dir.path()), before);
}

#[test]
fn outputs_are_written_beside_and_renamed_whole() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.db");
    assert!(run_short(&db).status.success());
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // An export over an existing file replaces it whole.
    let csv = out.join("existing.csv");
    std::fs::write(&csv, "old,contents\n".repeat(10_000)).unwrap();
    let o = export(&db, &csv);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("tick,"), "{}", &text[..40]);
    assert!(!text.contains("old,contents"));
    // A failing export (no such test) leaves the old file as it was.
    let o = bin()
        .args(["export", "7", "--csv"])
        .arg(&csv)
        .arg("--db")
        .arg(&db)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), text);
    // Figures and the report, then no temporary file is left anywhere.
    let o = on_db(&db, &["report", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let names: Vec<String> = snapshot(&out).into_iter().map(|(n, _)| n).collect();
    assert!(names.iter().any(|n| n == "test-1-signals.png"), "{names:?}");
    assert!(names.iter().any(|n| n == "test-1-report.html"), "{names:?}");
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
}

#[test]
fn an_unfinished_atomic_file_leaves_the_old_one_intact() {
    // What a killed writer leaves: the temporary file is beside the
    // destination, which keeps its old bytes until `commit`.
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("a.csv");
    std::fs::write(&dest, "old\n").unwrap();
    let mut f = servotest::output::AtomicFile::create(&dest).unwrap();
    std::io::Write::write_all(f.file(), b"new, half a ro").unwrap();
    assert_eq!(f.path().parent(), Some(dir.path()));
    assert_eq!(f.path().extension().unwrap(), "csv");
    assert_eq!(std::fs::read_to_string(&dest).unwrap(), "old\n");
    drop(f);
    assert_eq!(std::fs::read_to_string(&dest).unwrap(), "old\n");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let mut f = servotest::output::AtomicFile::create(&dest).unwrap();
    std::io::Write::write_all(f.file(), b"new\n").unwrap();
    f.commit().unwrap();
    assert_eq!(std::fs::read_to_string(&dest).unwrap(), "new\n");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

/// Waits for `child` to exit (polling), panics after `within`.
fn wait_exit(mut child: std::process::Child, within: Duration) -> Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > within {
            let _ = child.kill();
            panic!("the run did not end within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn a_database_deleted_during_the_run_ends_it_aborted() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("gone.sqlite");
    // 1000 s planned at 1 ms per tick, in real time.
    let child = run_command(
        &db,
        "elastic",
        "al-d10",
        "pi",
        &["--rig", "nominal", "--realtime", "--json"],
        &["cycles=400", "interval_s=0.001"],
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    wait_until_above(
        &db,
        "SELECT count(*) FROM samples",
        0.0,
        Duration::from_secs(20),
    );
    for suffix in ["", "-wal", "-shm"] {
        let _ = std::fs::remove_file(format!("{}{suffix}", db.display()));
    }
    let o = wait_exit(child, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["status"], "aborted", "{v}");
    let reason = v["reason"].as_str().unwrap();
    assert!(reason.contains("was deleted"), "{reason}");
    assert!(reason.contains(&db.display().to_string()), "{reason}");
    assert!(v["ticks"].as_u64().unwrap() < 1_000_000, "{v}");
}

/// Names are data, never paths (issue 22 item 12): a figure named after a
/// hostile campaign name stays in its folder.
#[test]
fn a_hostile_name_never_writes_outside_its_folder() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("figs/a/b");
    let panel = servotest::plot::Panel {
        title: "t".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        log_y_floor: None,
        bounds: None,
        series: vec![servotest::plot::Series::line(
            "s",
            vec![(0.0, 0.0), (1.0, 1.0)],
        )],
    };
    let abs = format!("{}/ESCAPED-ABS", root.path().display());
    for name in ["../../ESCAPED", abs.as_str(), "..", "a\u{1b}[2J"] {
        let files = servotest::plot::grid_figure(&dir, name, "t", std::slice::from_ref(&panel))
            .unwrap_or_else(|e| panic!("{name:?}: {e}"));
        for f in &files {
            assert_eq!(
                f.parent(),
                Some(dir.as_path()),
                "{name:?} wrote {}",
                f.display()
            );
            assert!(f.is_file());
        }
    }
    assert!(!root.path().join("figs/ESCAPED.png").exists());
    assert!(!root.path().join("ESCAPED-ABS.png").exists());
}

/// `report` replaces a symlink planted at its output name instead of
/// writing through it, and a procedure name with an ESC sequence is
/// printed escaped by `results` (issue 22 item 12).
#[test]
fn outputs_do_not_follow_symlinks_and_names_print_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    assert!(run_short(&db).status.success());
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "keep me").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&victim, out.join("test-1-report.html")).unwrap();
    let o = on_db(&db, &["report", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    let report = out.join("test-1-report.html");
    assert!(!report.symlink_metadata().unwrap().file_type().is_symlink());
    // A procedure whose name clears the screen.
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("procedures/elastic.toml"),
    )
    .unwrap()
    .replacen("name = \"elastic\"", "name = \"evil\\u001b[2J\"", 1);
    let evil = dir.path().join("evil.toml");
    std::fs::write(&evil, text).unwrap();
    let o = run_command(
        &db,
        evil.to_str().unwrap(),
        "al-d10",
        "pi",
        &[],
        &["cycles=1"],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bin().args(["results", "--db"]).arg(&db).output().unwrap();
    let shown = String::from_utf8_lossy(&o.stdout);
    assert!(!shown.contains('\u{1b}'), "{shown}");
    assert!(shown.contains("evil\\u{1b}[2J"), "{shown}");
}
