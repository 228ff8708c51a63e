//! Signals that obey the operator (issue 22 item 8): each signal is
//! recorded by its name, a second one stops the run now, and an unload
//! rate too slow to ever end is refused.

use std::process::{Child, Command};
use std::time::Duration;

use servotest::store::Store;

use crate::common::{run_command, spawn_realtime, wait_until_above};

fn kill(child: &Child, sig: &str) {
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args([sig, &pid])
            .status()
            .unwrap()
            .success()
    );
}

/// Starts a real-time stress-strain ramp and waits until it has loaded the
/// bar beyond 2 kN.
fn loaded_run(db: &std::path::Path, sets: &[&str]) -> Child {
    let child = spawn_realtime(db, "stress-strain", "al-d10", "pi", sets);
    wait_until_above(
        db,
        "SELECT max(load_kn) FROM samples",
        2.0,
        Duration::from_secs(60),
    );
    child
}

#[test]
fn each_signal_is_recorded_by_its_name() {
    for (sig, name) in [
        ("-TERM", "SIGTERM"),
        ("-HUP", "SIGHUP"),
        ("-INT", "SIGINT (Ctrl-C)"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("s.sqlite");
        let mut child = loaded_run(&db, &[]);
        kill(&child, sig);
        assert_eq!(child.wait().unwrap().code(), Some(3), "{sig}");
        let t = Store::open(&db).unwrap().get_test(1).unwrap().unwrap();
        assert_eq!(t.status.as_str(), "interrupted", "{sig}");
        assert!(
            t.reason.contains(&format!("interrupted by {name} at")),
            "{sig}: {}",
            t.reason
        );
        assert!(!t.reason.contains("stop now"), "{}", t.reason);
    }
}

#[test]
fn a_second_sigint_stops_the_run_within_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    // The slowest unload allowed: 0.5 kN/s takes several seconds from the
    // load reached, so only the second signal can end it that soon.
    let mut child = loaded_run(&db, &["limits.unload_rate_kn_per_s=0.5"]);
    kill(&child, "-INT");
    std::thread::sleep(Duration::from_millis(500));
    kill(&child, "-INT");
    assert_eq!(child.wait().unwrap().code(), Some(3));
    let st = Store::open(&db).unwrap();
    let t = st.get_test(1).unwrap().unwrap();
    assert_eq!(t.status.as_str(), "interrupted");
    assert!(
        t.reason
            .contains("stop now: second signal (SIGINT (Ctrl-C))"),
        "{}",
        t.reason
    );
    // stress-strain's most severe limit action is hydraulics-off: no hold.
    assert!(
        t.reason.ends_with("valve to zero, hydraulics off"),
        "{}",
        t.reason
    );
    let ev = st.events(1).unwrap();
    let first = ev
        .iter()
        .find(|e| e.kind == "interrupt")
        .expect("first interrupt event");
    let now = ev
        .iter()
        .find(|e| e.kind == "interrupt" && e.detail.starts_with("stop now"))
        .expect("stop-now event");
    let s = st.samples(1).unwrap();
    let last = s.last().unwrap();
    assert!(now.t_s > first.t_s, "{} then {}", first.t_s, now.t_s);
    // Recorded times, not this machine's timing: the run ended within 1 s
    // of the second signal, while the load was still far from zero.
    assert!(
        last.t_s - now.t_s < 1.0,
        "ended {} s after stop now",
        last.t_s - now.t_s
    );
    // The loop ends at the stop-now tick, before its sample: the last
    // sample is the load at the stop.
    assert!(
        last.load_kn > 0.5,
        "still loaded when stopped: {} kN",
        last.load_kn
    );
}

#[test]
fn an_unload_rate_that_never_ends_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    let o = run_command(
        &db,
        "elastic",
        "al-d10",
        "pi",
        &[],
        &["limits.unload_rate_kn_per_s=1e-6"],
    )
    .output()
    .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("limits.unload_rate_kn_per_s") && e.contains("at least 0.5 kN/s"),
        "{e}"
    );
    assert!(!db.exists() || Store::open(&db).unwrap().get_test(1).unwrap().is_none());
}
