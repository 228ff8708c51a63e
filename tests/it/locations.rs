//! Where files are (issue 21, item 6): with no `--db` the database is in
//! the per-user data folder and nothing is written to the build tree; local
//! definitions add to the shipped ones and override them by name.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::SystemTime;

/// The binary in `cwd`, with HOME and XDG_DATA_HOME as given and no
/// SERVOTEST_HOME.
fn bin_in(cwd: &Path, home: &Path, xdg: Option<&Path>) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_servotest"));
    c.current_dir(cwd)
        .env("HOME", home)
        .env_remove("SERVOTEST_HOME")
        .env_remove("XDG_DATA_HOME");
    if let Some(x) = xdg {
        c.env("XDG_DATA_HOME", x);
    }
    c
}

/// Every file under `dir` with its length and modification time.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, Option<SystemTime>)> {
    let mut out = BTreeMap::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(snapshot(&p));
        } else if let Ok(m) = e.metadata() {
            out.insert(p, (m.len(), m.modified().ok()));
        }
    }
    out
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn no_db_in_an_empty_folder_uses_the_data_folder_and_leaves_the_build_tree_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let (cwd, home, xdg) = (
        tmp.path().join("empty"),
        tmp.path().join("home"),
        tmp.path().join("xdg"),
    );
    for d in [&cwd, &home, &xdg] {
        std::fs::create_dir_all(d).unwrap();
    }
    let build_db = Path::new(env!("CARGO_MANIFEST_DIR")).join("db");
    let before = snapshot(&build_db);

    // Before any run: `results` names the data-folder database and creates nothing.
    let o = bin_in(&cwd, &home, Some(&xdg))
        .arg("results")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let want = xdg.join("servotest").join("servotest.sqlite");
    assert!(
        text(&o).contains(&want.display().to_string()),
        "{}",
        text(&o)
    );
    assert!(!want.exists());

    // A run with no --db records into $XDG_DATA_HOME/servotest/.
    let o = bin_in(&cwd, &home, Some(&xdg))
        .args([
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
        ])
        .args(["--set", "cycles=1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(want.is_file());
    let o = bin_in(&cwd, &home, Some(&xdg))
        .args(["results", "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(crate::common::json(&o).as_array().unwrap().len(), 1);

    // Without XDG_DATA_HOME: ~/.local/share/servotest/.
    let o = bin_in(&cwd, &home, None)
        .args(["sql", "SELECT count(*) AS n FROM tests"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let fallback = home.join(".local/share/servotest/servotest.sqlite");
    assert!(
        text(&o).contains(&fallback.display().to_string()),
        "{}",
        text(&o)
    );

    // Nothing in the empty folder, nothing new or changed in the build tree's db/.
    assert_eq!(std::fs::read_dir(&cwd).unwrap().count(), 0);
    assert_eq!(snapshot(&build_db), before);
}

#[test]
fn a_local_procedures_folder_adds_to_the_shipped_ones_and_overrides_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let cwd = tmp.path();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("procedures");
    std::fs::create_dir(cwd.join("procedures")).unwrap();
    let elastic = std::fs::read_to_string(shipped.join("elastic.toml")).unwrap();
    // One new procedure, and a local `elastic` with one cycle.
    std::fs::write(
        cwd.join("procedures/my-elastic.toml"),
        elastic.replacen("name = \"elastic\"", "name = \"my-elastic\"", 1),
    )
    .unwrap();
    let local = elastic
        .replacen("cycles = 10\n", "cycles = 1\n", 1)
        .replacen("description = \"", "description = \"LOCAL ", 1);
    assert_ne!(local, elastic);
    std::fs::write(cwd.join("procedures/elastic.toml"), local).unwrap();

    let o = bin_in(cwd, cwd, None)
        .args(["procedures", "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v = crate::common::json(&o);
    let by_name: BTreeMap<String, (String, String)> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["name"].as_str().unwrap().to_string(),
                (
                    p["origin"].as_str().unwrap().to_string(),
                    p["description"].as_str().unwrap().to_string(),
                ),
            )
        })
        .collect();
    for name in ["fatigue", "stress-strain", "elastic-plastic", "identify"] {
        assert_eq!(by_name[name].0, "shipped", "{name}");
    }
    assert_eq!(by_name["my-elastic"].0, "local");
    assert_eq!(by_name["elastic"].0, "local");
    assert!(by_name["elastic"].1.starts_with("LOCAL "));
    // The table says the same, under a header.
    let o = bin_in(cwd, cwd, None).arg("procedures").output().unwrap();
    let t = String::from_utf8_lossy(&o.stdout).to_string();
    let header = t.lines().next().unwrap();
    assert!(header.starts_with("name") && header.contains("from"), "{t}");
    let row = t.lines().find(|l| l.starts_with("elastic ")).unwrap();
    assert!(row.contains(" local "), "{row}");
    let row = t.lines().find(|l| l.starts_with("fatigue ")).unwrap();
    assert!(row.contains(" shipped "), "{row}");

    // A run by name takes the local file (one cycle, not ten).
    let db = cwd.join("t.sqlite");
    let o = bin_in(cwd, cwd, None)
        .args([
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
        ])
        .arg("--db")
        .arg(&db)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v = crate::common::json(&o);
    assert_eq!(v["procedure_definition"]["cycles"], 1.0, "{v}");
}

#[test]
fn servotest_home_is_between_the_local_and_the_shipped_definitions() {
    let tmp = tempfile::tempdir().unwrap();
    let (cwd, lab) = (tmp.path().join("cwd"), tmp.path().join("lab"));
    std::fs::create_dir_all(&cwd).unwrap();
    std::fs::create_dir_all(lab.join("specimens")).unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("specimens");
    let al = std::fs::read_to_string(shipped.join("al-d10.toml")).unwrap();
    std::fs::write(
        lab.join("specimens/al-d12.toml"),
        al.replacen("name = \"al-d10\"", "name = \"al-d12\"", 1),
    )
    .unwrap();
    let o = bin_in(&cwd, &cwd, None)
        .env("SERVOTEST_HOME", &lab)
        .args(["specimens", "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v = crate::common::json(&o);
    let origin = |n: &str| {
        v.as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == n)
            .map(|s| s["origin"].as_str().unwrap().to_string())
    };
    assert_eq!(origin("al-d12").as_deref(), Some("home"));
    assert_eq!(origin("al-d10").as_deref(), Some("shipped"));
    assert_eq!(origin("en24t-d7").as_deref(), Some("shipped"));
    // Its database is $SERVOTEST_HOME/db/servotest.sqlite.
    let o = bin_in(&cwd, &cwd, None)
        .env("SERVOTEST_HOME", &lab)
        .arg("results")
        .output()
        .unwrap();
    let want = lab.join("db").join("servotest.sqlite");
    assert!(
        text(&o).contains(&want.display().to_string()),
        "{}",
        text(&o)
    );
}
