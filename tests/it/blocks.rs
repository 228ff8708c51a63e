//! Block and spectrum loading (issue 16, item 4): the shipped two-level
//! `fatigue-blocks` records each block's achieved amplitude, its rainflow
//! histogram and a Miner sum that a recomputation from the stored
//! histogram reproduces; the shipped `fatigue-spectrum` plays its CSV
//! history and its stored histogram is the batch rainflow count of the
//! recorded load; bad block tables and spectrum files are named by file,
//! line and field or column. On the `nominal` rig so that each run is fast,
//! except the peak check of `fatigue-blocks` on `esh` (two repetitions, under
//! a second each).

use std::path::Path;

use crate::common;
use crate::common::result;

fn run_json(db: &Path, procedure: &str, controller: &str, sets: &[&str]) -> serde_json::Value {
    let o = common::run_command(
        db,
        procedure,
        "al-d10",
        controller,
        &["--rig", "nominal", "--json"],
        sets,
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::json(&o)
}

/// Every row of `servotest sql QUERY --csv`, as numbers.
fn sql_rows(db: &Path, q: &str) -> Vec<Vec<f64>> {
    let o = common::bin()
        .args(["sql", q, "--csv", "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// The section and Basquin constants of `specimen`, from `specimens --json`.
fn specimen_sn(specimen: &str) -> (f64, f64, f64) {
    let o = common::bin()
        .args(["specimens", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let j = common::json(&o);
    let s = j
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == specimen)
        .unwrap_or_else(|| panic!("no {specimen} in {j}"));
    (
        s["area_mm2"].as_f64().unwrap(),
        s["basquin_sf_mpa"].as_f64().unwrap(),
        s["basquin_b"].as_f64().unwrap(),
    )
}

/// Miner's sum of (range kN, mean kN, count) rows, written out here from
/// its definition: SWT sigma_ar = sqrt(sigma_max sigma_a), Basquin
/// 2 N_f = (sigma_ar / sigma_f')^(1/b), D = sum count / N_f.
fn miner(rows: &[Vec<f64>], area: f64, sf: f64, b: f64) -> f64 {
    let mut d = 0.0;
    for r in rows {
        let sa = r[0] / 2.0 * 1000.0 / area;
        let smax = r[1] * 1000.0 / area + sa;
        if smax > 0.0 && sa > 0.0 {
            let two_nf = ((smax * sa).sqrt() / sf).powf(1.0 / b);
            d += r[2] / (two_nf / 2.0);
        }
    }
    d
}

/// The shipped two-level block procedure, 3 kN x 1000 then 5 kN x 100 at
/// R = 0.1 and 10 Hz, twice (`--set repeat=2`: 2200 cycles), under P+I
/// with the amplitude control: each block's achieved amplitude (mean of
/// its settled halves) is within 1 % of its commanded amplitude (the
/// control's band), its mean within 1 % of the amplitude, no peak more than
/// 2 % above its block's target; the Miner sum is the recomputation from
/// the stored histogram.
#[test]
fn two_level_blocks_record_each_blocks_amplitude_and_a_reproducible_miner_sum() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let j = run_json(&db, "fatigue-blocks", "pi", &["repeat=2"]);
    assert_eq!(j["status"], "completed", "{}", j["reason"]);
    assert_eq!(result(&j, "cycles_completed"), 2200.0);
    assert_eq!(result(&j, "blocks_repetitions_completed"), 2.0);
    for (n, amp, cycles) in [(1, 3.0, 2000.0), (2, 5.0, 200.0)] {
        let mean = amp * 1.1 / 0.9;
        let r = |k: &str| result(&j, &format!("block_{n}_{k}"));
        assert_eq!(r("target_amplitude_kn"), amp);
        assert!((r("target_mean_kn") - mean).abs() < 1e-9);
        assert_eq!(r("cycles"), cycles);
        let err = r("amplitude_error_pct");
        assert!(
            err.abs() <= 1.0,
            "block {n}: achieved {} kN vs {amp}: {err} %",
            r("achieved_amplitude_kn")
        );
        assert!(
            r("mean_error_pct").abs() <= 1.0,
            "block {n}: mean {}",
            r("achieved_mean_kn")
        );
        // The largest peak over all the block's cycles: within 2 % of its
        // target peak, at the block changes included (nominal, seed 1,
        // simulated: 6.654 kN, -0.2 %, and 11.275 kN, +1.5 %; before the
        // continuous command and the mean feed-forward of `exec::blocks`,
        // cycle 1101 peaked at +2.2 %).
        assert!(
            r("max_peak_kn") <= 1.02 * (mean + amp),
            "block {n}: peak {} over {}",
            r("max_peak_kn"),
            mean + amp
        );
    }
    // The same over the stored cycles, each against its block's target peak.
    assert_eq!(cycles_over_2_pct(&db, &j), 0, "cycles with a peak over 2 %");
    // Each block's start is an event of the first repetition.
    let starts: Vec<&str> = j["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e["detail"].as_str())
        .filter(|d| d.starts_with("block "))
        .collect();
    assert_eq!(starts.len(), 2, "{starts:?}");
    assert!(
        starts[1].contains("ratio of the block before"),
        "{}",
        starts[1]
    );

    // The Miner sum from the stored histogram, recomputed here.
    let id = j["id"].as_i64().unwrap();
    let rows = sql_rows(
        &db,
        &format!("SELECT range_kn, mean_kn, count FROM rainflow WHERE test_id = {id}"),
    );
    assert_eq!(rows.len() as f64, result(&j, "rainflow_bins"));
    let counted: f64 = rows.iter().map(|r| r[2]).sum();
    assert_eq!(counted, result(&j, "rainflow_cycles"));
    // 2200 load cycles, give or take the half cycles of the residue.
    assert!((counted - 2200.0).abs() <= 2.0, "{counted} cycles counted");
    let (area, sf, b) = specimen_sn("al-d10");
    let d = miner(&rows, area, sf, b);
    let stored = result(&j, "miner_damage");
    assert!(
        (d - stored).abs() <= 1e-9 * stored,
        "Miner {stored} stored, {d} recomputed"
    );
    // And it is the damage of the commanded blocks, give or take the bins
    // (ranges at their bin's upper edge: at most +0.1 kN on 6 and 10 kN,
    // D ~ S^-1/b = S^8.8, so at most about +16 %).
    let target = miner(
        &[
            vec![6.0, 3.0 * 1.1 / 0.9, 2000.0],
            vec![10.0, 5.0 * 1.1 / 0.9, 200.0],
        ],
        area,
        sf,
        b,
    );
    assert!(
        stored > 0.95 * target && stored < 1.2 * target,
        "Miner {stored} vs {target} of the commanded blocks"
    );
}

/// The shipped `fatigue-blocks` on the `esh` rig (seed 1, simulated), twice
/// through the sequence, under P+I and MCS: no peak of either block more
/// than 2 % above its target peak, at the block changes (the mean falls
/// 2.44 kN from the 5 kN to the 3 kN block) and the start included, and each
/// block's achieved amplitude within 1 % of its target. Before the fixes of
/// `exec::blocks` and `exec::amplitude` the 3 kN block peaked at +4.4 %
/// under both (P+I: its first cycle after each 5 kN block; MCS: cycle 22 of
/// the start, its gain still rising under the outer loop).
#[test]
fn two_level_blocks_on_esh_hold_every_peak_within_2_pct_under_pi_and_mcs() {
    let dir = tempfile::tempdir().unwrap();
    for controller in ["pi", "mcs"] {
        let db = dir.path().join(format!("{controller}.db"));
        let o = common::run_command(
            &db,
            "fatigue-blocks",
            "al-d10",
            controller,
            &["--rig", "esh", "--json"],
            &["repeat=2"],
        )
        .output()
        .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let j = common::json(&o);
        assert_eq!(j["status"], "completed", "{controller}: {}", j["reason"]);
        assert_eq!(result(&j, "cycles_completed"), 2200.0);
        for (n, amp) in [(1, 3.0), (2, 5.0)] {
            let peak = amp * 1.1 / 0.9 + amp;
            let r = |k: &str| result(&j, &format!("block_{n}_{k}"));
            assert!(
                r("max_peak_kn") <= 1.02 * peak,
                "{controller} block {n}: largest peak {} kN over {peak} kN + 2 %",
                r("max_peak_kn")
            );
            assert!(
                (r("achieved_amplitude_kn") - amp).abs() <= 0.01 * amp,
                "{controller} block {n}: achieved {} kN vs {amp} kN",
                r("achieved_amplitude_kn")
            );
        }
        assert_eq!(
            cycles_over_2_pct(&db, &j),
            0,
            "{controller}: cycles with a peak over 2 %"
        );
    }
}

/// The stored cycles of the shipped fatigue-blocks test `j` whose peak is
/// more than 2 % over its block's target peak (3 kN x 1000 cycles: 6.667
/// kN; 5 kN x 100: 11.111 kN, at R = 0.1).
fn cycles_over_2_pct(db: &Path, j: &serde_json::Value) -> usize {
    let id = j["id"].as_i64().unwrap();
    let over = sql_rows(
        db,
        &format!(
            "SELECT count(*) FROM cycles WHERE test_id = {id} \
             AND peak_kn > 1.02 * CASE WHEN (cycle - 1) % 1100 < 1000 THEN 6.6667 ELSE 11.1111 END"
        ),
    );
    over[0][0] as usize
}

/// The shipped spectrum procedure (48 turning points at 20 reversals/s),
/// three times: its stored histogram is, bin for bin, the batch rainflow
/// count (`servotest::analysis::rainflow`, same gate and bins) of the load
/// the record holds.
#[test]
fn a_spectrum_plays_its_history_and_its_histogram_is_the_batch_count_of_the_record() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let j = run_json(&db, "fatigue-spectrum", "pi", &["repeat=3"]);
    assert_eq!(j["status"], "completed", "{}", j["reason"]);
    assert!(
        j["reason"]
            .as_str()
            .unwrap()
            .starts_with("spectrum: 3 repetition"),
        "{}",
        j["reason"]
    );
    let id = j["id"].as_i64().unwrap();
    // Lead-in (1 reversal) and 3 x 48 reversals at 20/s: 7.25 s.
    let csv = dir.path().join("s.csv");
    let o = common::on_db(
        &db,
        &["export", &id.to_string(), "--csv", csv.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let load = servotest::analysis::read_column(&csv, "load_kn").unwrap();
    assert_eq!(load.len(), 7251, "every tick of 7.25 s, and the last");
    let w = 0.1;
    let mut want = std::collections::BTreeMap::<(i64, i64), f64>::new();
    for c in servotest::analysis::bin_cycles(&servotest::analysis::rainflow(&load, 0.2), w) {
        let key = ((c.range / w).round() as i64, (c.mean / w).floor() as i64);
        *want.entry(key).or_default() += c.count;
    }
    let rows = sql_rows(
        &db,
        &format!("SELECT range_kn, mean_kn, count FROM rainflow WHERE test_id = {id}"),
    );
    let got: std::collections::BTreeMap<(i64, i64), f64> = rows
        .iter()
        .map(|r| (((r[0] / w).round() as i64, (r[1] / w).floor() as i64), r[2]))
        .collect();
    assert_eq!(got, want);
    // 3 x 48 reversals and the lead-in: 72 cycles, give or take the residue.
    let total: f64 = rows.iter().map(|r| r[2]).sum();
    assert!((70.0..=74.0).contains(&total), "{total} cycles");
    let (area, sf, b) = specimen_sn("al-d10");
    let d = miner(&rows, area, sf, b);
    assert!((d - result(&j, "miner_damage")).abs() <= 1e-9 * d);
}

/// Bad block tables and spectrum files: file, line and field or column.
#[test]
fn bad_blocks_and_spectra_are_named_by_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("procedures/fatigue-blocks.toml"),
    )
    .unwrap();
    let run_file = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        let o = common::run_command(
            &db,
            p.to_str().unwrap(),
            "al-d10",
            "pi",
            &["--rig", "nominal"],
            &[],
        )
        .output()
        .unwrap();
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    // The second block's amplitude, on its own line.
    let bad = shipped.replace("amplitude_kn = 5.0", "amplitude_kn = -5.0");
    let line = bad
        .lines()
        .position(|l| l == "amplitude_kn = -5.0")
        .unwrap()
        + 1;
    let e = run_file("b1.toml", &bad);
    assert!(
        e.contains(&format!(
            "b1.toml:{line}: field `blocks[2].amplitude_kn`: must be a positive number, got -5"
        )),
        "{e}"
    );
    let e = run_file(
        "b2.toml",
        &shipped.replace("cycles = 100\n", "cycles = 0\n"),
    );
    assert!(
        e.contains("field `blocks[2].cycles`: must be a whole number >= 1"),
        "{e}"
    );
    let e = run_file(
        "b3.toml",
        &shipped.replace("cycles = 100\n", "cycles = 2.5\n"),
    );
    assert!(e.contains("b3.toml:") && e.contains("cycles"), "{e}");
    let e = run_file("b4.toml", &shipped.replace("repeat = 10", "repeat = 0"));
    assert!(
        e.contains("field `repeat`: must be a whole number >= 1"),
        "{e}"
    );

    // A spectrum file with a bad cell, and one whose times go back.
    let spectrum = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("procedures/fatigue-spectrum.toml"),
    )
    .unwrap()
    .replace("spectra/tension-48tp.csv", "h.csv");
    std::fs::write(dir.path().join("h.csv"), "load_kn\n1.0\n2.0\nx7\n").unwrap();
    let e = run_file("s1.toml", &spectrum);
    assert!(
        e.contains("h.csv:4: column `load_kn`: `x7` is not a finite number"),
        "{e}"
    );
    let tl = spectrum
        .replace("format = \"turning-points\"", "format = \"time-load\"")
        .replace("reversals_per_s = 20.0\n", "");
    std::fs::write(dir.path().join("h.csv"), "t_s,load_kn\n0,0\n0.5,3\n0.4,1\n").unwrap();
    let e = run_file("s2.toml", &tl);
    assert!(
        e.contains("h.csv:4: column `t_s`: time 0.4 s is not after the row before (0.5 s)"),
        "{e}"
    );
    std::fs::write(dir.path().join("h.csv"), "time,load_kn\n0,0\n").unwrap();
    let e = run_file("s3.toml", &tl);
    assert!(
        e.contains("h.csv:1: no column `t_s` in the header (columns: time, load_kn)"),
        "{e}"
    );
    std::fs::remove_file(dir.path().join("h.csv")).unwrap();
    let e = run_file("s4.toml", &tl);
    assert!(e.contains("h.csv: cannot read the spectrum file"), "{e}");
    // Amplitude control has nothing to hold on a spectrum.
    let e = run_file(
        "s5.toml",
        &format!("{spectrum}\n[amplitude_control]\nenabled = true\n"),
    );
    assert!(e.contains("field `amplitude_control.enabled`"), "{e}");
}

/// The streaming counter allocates nothing per sample (the control loop
/// feeds it every tick).
#[test]
fn the_streaming_rainflow_counter_does_not_allocate_per_sample() {
    let mut rf = servotest::analysis::StreamingRainflow::new(0.2, 0.1, 50.0);
    for k in 0..10_000 {
        rf.add(5.0 * (k as f64 * 0.0628).sin());
    }
    let before = common::allocations_on_this_thread();
    for k in 0..1_000_000u64 {
        let noise = ((k * 7919) % 101) as f64 / 100.0 - 0.5;
        rf.add(5.0 * (k as f64 * 0.0628).sin() + 3.0 * (k as f64 * 0.0011).sin() + noise);
    }
    assert_eq!(common::allocations_on_this_thread() - before, 0);
    let bins = rf.finish();
    assert!(!bins.is_empty());
}
