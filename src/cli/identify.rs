//! `servotest identify` and `servotest tune`: argument parsing and printing
//! around [`servotest::identify::identify`] and [`servotest::tune::tune`].

use std::path::PathBuf;

use clap::Args;

use super::common::{EXIT_EARLY, EXIT_FAILURE, EXIT_OK, EXIT_USAGE, default_db, definitions};
use servotest::identify::{self, IdentifyError, IdentifyRequest};
use servotest::rig::RigChoice;
use servotest::session::{SessionError, default_operator};
use servotest::store::IdentificationRow;
use servotest::tune::{self, DOMINANT_ROOT_RAD_S, DesignTargets, PAIR_DAMPING, TuneError};

/// Arguments of `servotest identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// Specimen name (in specimens/) or path to a .toml file.
    #[arg(long)]
    pub specimen: String,
    /// Rig: esh (the model behind the frame, default), nominal (G_p) or
    /// udp://HOST:PORT.
    #[arg(long, default_value = "esh")]
    pub rig: RigChoice,
    /// Seed of the sensor noise (simulated rigs; the emulator takes its own).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The identification procedure (in procedures/) or a path.
    #[arg(long, default_value = identify::PROCEDURE)]
    pub procedure: String,
    /// Override a procedure key, e.g. sweep.sweep_s=10 or pi.kp=0.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
    /// Who runs the identification (default `SERVOTEST_OPERATOR`, else the login name).
    #[arg(long)]
    pub operator: Option<String>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `servotest tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// Specimen name: its newest identification is used unless --from-identification.
    #[arg(long)]
    pub specimen: String,
    /// Design from this identification (it must be of the specimen).
    #[arg(long, value_name = "ID")]
    pub from_identification: Option<i64>,
    /// Dominant real closed-loop root, rad/s (placed at minus this, in the discrete loop as run).
    #[arg(long, default_value_t = DOMINANT_ROOT_RAD_S)]
    pub dominant_root_rad_s: f64,
    /// Damping ratio of the other closed-loop pair, in the discrete loop as run (s = ln(z)/D); a warning if it cannot be reached.
    #[arg(long, default_value_t = PAIR_DAMPING)]
    pub damping: f64,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn print_json(v: &serde_json::Value) -> i32 {
    match serde_json::to_string_pretty(v) {
        Ok(s) => {
            outln!("{s}");
            EXIT_OK
        }
        Err(e) => {
            errln!("servotest: {e}");
            EXIT_FAILURE
        }
    }
}

fn fmt_pole(p: &serde_json::Value) -> String {
    let (re, im) = (
        p["re"].as_f64().unwrap_or(f64::NAN),
        p["im"].as_f64().unwrap_or(0.0),
    );
    if im.abs() < 1e-9 {
        format!("{re:.3}")
    } else {
        format!("{re:.3}{im:+.3}j")
    }
}

fn poles_line(v: &serde_json::Value) -> String {
    v.as_array()
        .map(|a| a.iter().map(fmt_pole).collect::<Vec<_>>().join(", "))
        .unwrap_or_default()
}

fn print_identification(r: &IdentificationRow) {
    let rep = &r.report;
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let sim = if rep["simulated"].as_bool() == Some(true) {
        ", simulated"
    } else {
        ""
    };
    let sw = &rep["test"]["sweep"];
    outln!(
        "identification {} of {} on {} (seed {}{sim}), from test {}: {} swept sine {}-{} Hz ({}) over {} s under k_p = {}",
        r.id,
        r.specimen,
        r.rig,
        r.seed,
        r.test_id,
        amplitude(&rep["test"]),
        sw["start_hz"],
        sw["end_hz"],
        sw["law"].as_str().unwrap_or("?"),
        sw["sweep_s"],
        rep["test"]["kp"]
    );
    let se = &rep["std_errors"];
    outln!(
        "model: G(s) = {:.2} / (s^2 + {:.3} s + {:.2})   [thesis eq. 6.22: 2900 / (s^2 + 110 s + 2000)]",
        r.b0,
        r.a1,
        r.a0
    );
    outln!(
        "  standard errors: b0 ±{:.3}, a1 ±{:.4}, a0 ±{:.3}",
        f(&se["b0"]),
        f(&se["a1"]),
        f(&se["a0"])
    );
    outln!("poles: {} rad/s", poles_line(&rep["poles"]));
    outln!("DC gain: {:.4} load V per command V", r.dc_gain);
    outln!(
        "fit: {:.2} % (NRMSE), RMS output error {:.5} V over {} samples",
        r.fit_pct,
        f(&rep["rms_error_v"]),
        rep["samples"]
    );
    let w = &rep["whiteness"];
    outln!(
        "residual: autocorrelation up to {:.3} over lags 1-{} ({} outside the 99 % band ±{:.4}: {}); cross-correlation with the command up to {:.3} ({} lags outside)",
        f(&w["max_abs_autocorr"]),
        w["lags"],
        w["autocorr_outside"],
        f(&w["bound_99"]),
        if w["white"].as_bool() == Some(true) {
            "white"
        } else {
            "not white"
        },
        f(&w["max_abs_crosscorr_u"]),
        w["crosscorr_outside"],
    );
    if rep["stable"].as_bool() != Some(true) {
        outln!("warning: the model is unstable; `servotest tune` will refuse it");
    }
}

/// Runs `servotest identify`; returns the exit code.
pub fn identify(a: IdentifyArgs) -> i32 {
    let req = IdentifyRequest {
        procedure: a.procedure,
        specimen: a.specimen,
        specimen_sets: Vec::new(),
        rig: a.rig,
        seed: a.seed,
        sets: a.sets,
        db: a.db.unwrap_or_else(default_db),
        definitions: definitions(),
        operator: a.operator.unwrap_or_else(default_operator),
    };
    let stop = super::common::stop_on_signals();
    match identify::identify(&req, stop) {
        Ok(id) => {
            for w in &id.warnings {
                errln!("servotest: warning: {w}");
            }
            if a.json {
                return print_json(&identify::identification_json(&id.row));
            }
            print_identification(&id.row);
            EXIT_OK
        }
        Err(e) => {
            errln!("servotest: {e}");
            match e {
                IdentifyError::Session(SessionError::Definition(_) | SessionError::Output(_)) => {
                    EXIT_USAGE
                }
                IdentifyError::Refused { .. } => EXIT_EARLY,
                _ => EXIT_FAILURE,
            }
        }
    }
}

/// The design as `servotest tune` prints it: the gains, what the discrete
/// loop achieves, the continuous design and the thesis's gains beside it.
fn print_design(rep: &serde_json::Value, pi: &tune::PiDesign) {
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let a = &pi.achieved;
    outln!(
        "  k_p = {:.4}, k_i = {:.4} (zero at -{:.3} rad/s)",
        pi.kp,
        pi.ki,
        pi.zero_rad_s
    );
    outln!(
        "  achieved at D = {} s: real root -{:.3} rad/s{}, pair damping {:.3}; poles {} rad/s",
        pi.interval_s,
        a.real_root_rad_s,
        if a.real_root_dominant {
            " (dominant)"
        } else {
            " (NOT the slowest pole)"
        },
        a.damping,
        poles_line(&rep["closed_loop_poles"])
    );
    let c = &rep["continuous"];
    if c.is_null() {
        outln!("  continuous design (thesis 6.11.1): none at these targets");
    } else {
        outln!(
            "  continuous design (thesis 6.11.1), for comparison: k_p = {:.4}, k_i = {:.4}, poles {} rad/s; as run at D: real root -{:.3} rad/s, pair damping {:.3}",
            f(&c["kp"]),
            f(&c["ki"]),
            poles_line(&c["closed_loop_poles"]),
            f(&c["as_run"]["dominant_root_rad_s"]),
            f(&c["as_run"]["damping"])
        );
    }
    let t = &rep["thesis_gains"];
    outln!(
        "  thesis gains k_p = {}, k_i = {} on this model, as run at D: real root -{:.3} rad/s, pair damping {:.3}",
        t["kp"],
        t["ki"],
        f(&t["as_run"]["dominant_root_rad_s"]),
        f(&t["as_run"]["damping"])
    );
}

/// Runs `servotest tune`; returns the exit code.
pub fn tune(a: TuneArgs) -> i32 {
    let db = a.db.unwrap_or_else(default_db);
    let targets = DesignTargets {
        dominant_root_rad_s: a.dominant_root_rad_s,
        damping: a.damping,
    };
    match tune::tune(&db, &a.specimen, a.from_identification, &targets) {
        Ok((row, pi)) => {
            for w in &pi.warnings {
                errln!("servotest: warning: {w}");
            }
            if a.json {
                return print_json(&tune::tuning_json(&row));
            }
            outln!(
                "tuning {} of {} from identification {} ({}):",
                row.id,
                row.specimen,
                row.identification_id,
                row.rig
            );
            outln!("  {}", row.rule);
            print_design(&row.report, &pi);
            outln!(
                "  use it: servotest run elastic --specimen {} --controller pi --tuning {}",
                row.specimen,
                row.id
            );
            EXIT_OK
        }
        Err(e) => {
            errln!("servotest: {e}");
            match e {
                TuneError::Refused(_) | TuneError::NotFound(_) => EXIT_USAGE,
                _ => EXIT_FAILURE,
            }
        }
    }
}

/// The sweep's amplitude as its procedure gave it: `4 kN`, or `0.8 V` in
/// the legacy volts form.
fn amplitude(test: &serde_json::Value) -> String {
    match (test["amplitude_kn"].as_f64(), test["amplitude_v"].as_f64()) {
        (Some(kn), _) => format!("{kn} kN"),
        (None, Some(v)) => format!("{v} V"),
        (None, None) => "? V".into(),
    }
}
