//! Several processes on one database (two runs, a campaign and a loop of
//! queries, all at once), and a crash soak: 20 SIGKILLs at random times
//! during long runs, a campaign and a run over the link, each followed by
//! the checks a lab would make.

use crate::common;

use std::path::Path;
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

use common::{bin, json, run_command, scalar, sql1 as sql};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn export(db: &Path, id: i64, csv: &Path) -> Vec<u8> {
    let o = bin()
        .args(["export", &id.to_string(), "--csv"])
        .arg(csv)
        .arg("--db")
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(csv).unwrap()
}

fn run_elastic(db: &Path, seed: &str) -> std::process::Command {
    let mut c = run_command(
        db,
        "elastic",
        "al-d10",
        "mcs",
        &["--seed", seed, "--json"],
        &["cycles=12"],
    );
    c.stdout(Stdio::piped()).stderr(Stdio::piped());
    c
}

fn campaign(db: &Path) -> std::process::Command {
    let mut c = bin();
    c.args(["campaign", "campaign-ch6", "--jobs", "1", "--json", "--db"])
        .arg(db)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn four_processes_on_one_database_all_finish_with_complete_records() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("shared.sqlite");
    // The database exists before the readers start (a calibration entry).
    let o = bin()
        .args(["calibration", "add", "--channel", "load", "--class", "1"])
        .args(["--verified", "2026-01-01", "--due", "2099-01-01", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    ok(&o, "calibration add");
    let a: Child = run_elastic(&db, "3").spawn().unwrap();
    let b: Child = run_elastic(&db, "4").spawn().unwrap();
    let c: Child = campaign(&db).spawn().unwrap();
    // The fourth process: results and sql in a loop while the others write.
    let mut queries = 0;
    let writers = [a, b, c];
    let mut done: Vec<Option<Output>> = vec![None, None, None];
    let mut pending: Vec<Option<Child>> = writers.into_iter().map(Some).collect();
    let t0 = Instant::now();
    while done.iter().any(Option::is_none) {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "writers never ended"
        );
        for q in [
            &["results", "--json"][..],
            &["sql", "SELECT count(*) FROM samples"][..],
        ] {
            let o = bin().args(q).arg("--db").arg(&db).output().unwrap();
            ok(&o, q[0]);
            queries += 1;
        }
        for (slot, out) in pending.iter_mut().zip(done.iter_mut()) {
            if let Some(ch) = slot
                && ch.try_wait().unwrap().is_some()
            {
                *out = Some(slot.take().unwrap().wait_with_output().unwrap());
            }
        }
    }
    assert!(queries >= 2);
    let done: Vec<Output> = done.into_iter().map(Option::unwrap).collect();
    ok(&done[0], "run seed 3");
    ok(&done[1], "run seed 4");
    ok(&done[2], "campaign");
    let ids: Vec<i64> = [&done[0], &done[1]]
        .iter()
        .map(|o| json(o)["id"].as_i64().unwrap())
        .collect();
    // Every record complete: ended, every tick kept, sealed and intact.
    assert_eq!(sql(&db, "SELECT count(*) FROM tests"), "6");
    assert_eq!(
        sql(
            &db,
            "SELECT count(*) FROM tests t WHERE status = 'completed' AND ticks = \
             (SELECT count(*) FROM samples s WHERE s.test_id = t.id)"
        ),
        "6"
    );
    let v = json(
        &bin()
            .args(["verify", "--all", "--json", "--db"])
            .arg(&db)
            .output()
            .unwrap(),
    );
    assert_eq!(v["ok"], true, "{v}");
    // Same-seed exports equal those of a run alone.
    let alone = dir.path().join("alone.sqlite");
    for (seed, id) in ["3", "4"].iter().zip(&ids) {
        let o = run_elastic(&alone, seed).output().unwrap();
        ok(&o, "run alone");
        let solo = json(&o)["id"].as_i64().unwrap();
        assert!(
            export(&db, *id, &dir.path().join("a.csv"))
                == export(&alone, solo, &dir.path().join("b.csv")),
            "seed {seed}: export differs from the run alone"
        );
    }
    let o = campaign(&alone).output().unwrap();
    ok(&o, "campaign alone");
    let shared: Vec<(String, i64)> = campaign_ids(&done[2]);
    let solo: Vec<(String, i64)> = campaign_ids(&o);
    assert_eq!(shared.len(), 4);
    for ((label, a), (label2, b)) in shared.iter().zip(&solo) {
        assert_eq!(label, label2);
        assert!(
            export(&db, *a, &dir.path().join("a.csv"))
                == export(&alone, *b, &dir.path().join("b.csv")),
            "campaign test {label}: export differs from the campaign alone"
        );
    }
}

/// (label and controller, test id) of each test of `campaign --json`.
fn campaign_ids(o: &Output) -> Vec<(String, i64)> {
    let v = json(o);
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .filter(|t| t["row"] == "test")
        .map(|t| {
            (
                format!("{} {}", t["set"], t["controller"]),
                t["id"].as_i64().unwrap(),
            )
        })
        .collect()
}

/// Kills `child` once samples are committed and a random extra wait has
/// passed; returns the samples seen committed just before the kill.
/// `before`: the tests in `db` before `child` started.
fn kill_at_random(db: &Path, mut child: Child, rng: &mut ChaCha8Rng, before: f64) -> u64 {
    let t0 = Instant::now();
    let q = format!("SELECT count(*) FROM samples WHERE test_id > {before}");
    while scalar(db, &q) < 1.0 {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no samples committed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(rng.gen_range(0..1200)));
    let seen = scalar(db, "SELECT count(*) FROM samples") as u64;
    let _ = child.kill();
    child.wait().unwrap();
    seen
}

/// The checks after each kill.
fn after_kill(db: &Path, seen: u64, round: usize) {
    assert_eq!(sql(db, "PRAGMA integrity_check"), "ok", "round {round}");
    let v = json(
        &bin()
            .args(["results", "--json", "--db"])
            .arg(db)
            .output()
            .unwrap(),
    );
    for t in v.as_array().unwrap() {
        let st = t["status"].as_str().unwrap();
        // A run over the link may end itself before the kill when this
        // shared machine misses the link's deadlines (the front end's
        // watchdog, 5 intervals): `aborted` with that reason is an honest
        // record too. Nothing may read `running`.
        let link_lost = st == "aborted"
            && t["reason"]
                .as_str()
                .is_some_and(|r| r.contains("front-end link lost"));
        assert!(
            st == "interrupted" || st == "completed" || link_lost,
            "round {round}: {t}"
        );
    }
    // Samples contiguous from tick 0 in every test.
    assert_eq!(
        sql(
            db,
            "SELECT count(*) FROM (SELECT test_id FROM samples GROUP BY test_id \
             HAVING min(tick) <> 0 OR max(tick) + 1 <> count(*))"
        ),
        "0",
        "round {round}"
    );
    let now = scalar(db, "SELECT count(*) FROM samples") as u64;
    assert!(
        now >= seen,
        "round {round}: {seen} committed before the kill, {now} after"
    );
    let o = bin()
        .args(["verify", "--all", "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "round {round}: {}",
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn crash_soak_twenty_kills_leave_a_sound_record() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("soak.sqlite");
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    for round in 0..20 {
        let before = scalar(&db, "SELECT count(*) FROM tests");
        let child = match round % 3 {
            // A long fatigue run (minutes of machine time).
            // Paced as on a machine, every tick recorded (not one per
            // cycle), so contiguity is checkable.
            0 => run_command(
                &db,
                "fatigue",
                "al-d10",
                "pi",
                &["--rig", "nominal", "--realtime"],
                &["record.per_cycle_above_ticks=100000000"],
            )
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
            1 => campaign(&db)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
            // A paced run over the link, against the emulator in this process.
            _ => {
                let spec = servotest::specimen::load(
                    "al-d10",
                    Path::new(env!("CARGO_MANIFEST_DIR")).join("specimens"),
                )
                .unwrap()
                .0;
                let emu = servotest::rig::Emulator::bind(
                    "127.0.0.1:0",
                    servotest::rig::EmulatorConfig::new(spec),
                )
                .unwrap()
                .spawn()
                .unwrap();
                let rig = emu.rig_url();
                let child = run_command(
                    &db,
                    "elastic",
                    "al-d10",
                    "pi",
                    &["--rig", &rig],
                    &["cycles=100"],
                )
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
                let seen = kill_at_random(&db, child, &mut rng, before);
                drop(emu);
                after_kill(&db, seen, round);
                continue;
            }
        };
        let seen = kill_at_random(&db, child, &mut rng, before);
        after_kill(&db, seen, round);
    }
    assert!(
        scalar(
            &db,
            "SELECT count(*) FROM tests WHERE status = 'interrupted'"
        ) >= 10.0
    );
}
