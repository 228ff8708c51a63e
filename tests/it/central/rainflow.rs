//! The rainflow histogram in the central store (db/postgres/0005).

use super::*;

/// A spectrum test's rainflow histogram (db/0011) reaches the central
/// store (db/postgres/0005) row for row, and the Miner sum recomputed from
/// the central rows is the test's `miner_damage`.
#[test]
fn a_tests_rainflow_histogram_syncs_row_for_row() {
    let Some(base) = server() else { return };
    let url = fresh_db(&base, "rainflow");
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.db");
    let o = run(
        &db,
        "frame-r",
        "fatigue-spectrum",
        "pi",
        &["repeat=1", "duration_s=60"],
    );
    let id = common::json(&o)["id"].as_i64().unwrap();
    let local: Vec<(f64, f64, f64)> = {
        let c = rusqlite::Connection::open(&db).unwrap();
        let mut s = c
            .prepare("SELECT range_kn, mean_kn, count FROM rainflow WHERE test_id = ?1 ORDER BY range_kn, mean_kn")
            .unwrap();
        s.query_map([id], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
            .unwrap()
            .map(Result::unwrap)
            .collect()
    };
    assert!(local.len() > 10, "{} bins", local.len());
    let r = sync_json(&db, &url);
    assert_eq!(r["sent"], 1);
    let mut c = client(&url);
    let central: Vec<(f64, f64, f64)> = c
        .query(
            "SELECT range_kn, mean_kn, count FROM rainflow r JOIN tests t ON t.uuid = r.test_uuid \
             WHERE t.frame = 'frame-r' AND t.local_id = $1 ORDER BY range_kn, mean_kn",
            &[&id],
        )
        .unwrap()
        .iter()
        .map(|r| (r.get(0), r.get(1), r.get(2)))
        .collect();
    assert_eq!(central, local);
    // The specimen's S0 and Basquin constants, and the Miner sum (SWT) of
    // the central rows, written out here.
    let sp = common::json(
        &common::bin()
            .args(["specimens", "--json"])
            .output()
            .unwrap(),
    );
    let s = sp
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "al-d10")
        .unwrap()
        .clone();
    let (area, sf, b) = (
        s["area_mm2"].as_f64().unwrap(),
        s["basquin_sf_mpa"].as_f64().unwrap(),
        s["basquin_b"].as_f64().unwrap(),
    );
    let d: f64 = central
        .iter()
        .map(|&(range, mean, count)| {
            let sa = range / 2.0 * 1e3 / area;
            let smax = mean * 1e3 / area + sa;
            if smax <= 0.0 {
                return 0.0;
            }
            count / (0.5 * ((smax * sa).sqrt() / sf).powf(1.0 / b))
        })
        .sum();
    let stored: f64 = c
        .query_one(
            "SELECT r.value FROM results r JOIN tests t ON t.uuid = r.test_uuid \
             WHERE t.frame = 'frame-r' AND t.local_id = $1 AND r.name = 'miner_damage'",
            &[&id],
        )
        .unwrap()
        .get(0);
    assert!((d - stored).abs() <= 1e-9 * stored, "{d} vs {stored}");
}
