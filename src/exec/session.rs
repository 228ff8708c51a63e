//! One test from request to stored record: resolves the definitions, builds
//! the rig and controller, opens the record, runs the executive, analyses
//! the stored samples and finishes the record. The CLI's `run` and the
//! campaign runner both call [`run_request`].

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use super::{RunOptions, SampleSink, run_test};
use crate::control::{AnyController, Controller, GainSlot, GainStart, Mcs, Pdfb, Pi};
use crate::error::DefinitionError;
use crate::live::{LiveConfig, LivePlan, LiveSink};
use crate::procedure::{self, Demand};
use crate::record::{ResultValue, Sample, Status, TestHeader};
use crate::results as res;
use crate::rig::{
    ActuatorRig, ActuatorSensors, AnyRig, EshParams, EshRig, NominalRig, Rig, UdpRig,
};
use crate::specimen;
use crate::store::{
    CHUNK_ROWS, CycleWriter, EventWriter, InForce, Provenance, Recorder, Store, StoreError,
    StoredTest, TuningRef, TuningRow,
};

use crate::control::ControllerKind;
use crate::rig::RigChoice;

/// Everything that defines one run.
#[derive(Debug, Clone)]
pub struct TestRequest {
    /// Procedure name (in `procedures/`) or path.
    pub procedure: String,
    /// Specimen name (in `specimens/`) or path.
    pub specimen: String,
    /// Controller.
    pub controller: ControllerKind,
    /// Rig.
    pub rig: RigChoice,
    /// Noise seed.
    pub seed: u64,
    /// `KEY=VALUE` overrides of the procedure.
    pub sets: Vec<String>,
    /// `KEY=VALUE` overrides of the specimen (campaign sweeps, e.g. `modulus_gpa=18`).
    pub specimen_sets: Vec<String>,
    /// Pace to the wall clock.
    pub realtime: bool,
    /// Database file.
    pub db: PathBuf,
    /// Where the definitions are looked up (`locate::Roots`: the current
    /// folder, `SERVOTEST_HOME`, the shipped ones; or one folder).
    pub definitions: crate::locate::Roots,
    /// Live view (Rerun file and/or viewer, progress bar); `None`: none.
    pub live: Option<LiveConfig>,
    /// P+I gains from a stored tuning (`servotest tune`); `None`: the procedure's `[pi]`.
    pub tuning: Option<TuningRef>,
    /// Who runs it (recorded with the test).
    pub operator: String,
    /// The frame it runs on; `None`: `store::default_frame` (`SERVOTEST_FRAME`, else the host name).
    pub frame: Option<String>,
    /// The series and specimen id the test is recorded under (`run --series`).
    pub series: Option<crate::store::SeriesTag>,
}

/// The operator recorded when none is given: `SERVOTEST_OPERATOR`, else
/// the login name (`USER`, `LOGNAME`), else `unknown`.
pub fn default_operator() -> String {
    ["SERVOTEST_OPERATOR", "USER", "LOGNAME"]
        .iter()
        .filter_map(|v| std::env::var(v).ok())
        .map(|v| v.trim().to_string())
        .find(|v| !v.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// The calibrations in force today on `db` (none when it does not exist).
fn calibrations_in_force(db: &std::path::Path) -> Result<Vec<InForce>, SessionError> {
    let day = crate::store::today();
    if !db.exists() {
        return Ok(crate::store::in_force(&[], day));
    }
    Ok(Store::open_for_reading(db)?.calibrations_in_force(day)?)
}

/// Why a run could not produce a record.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// A definition or override is wrong (exit code 2).
    #[error(transparent)]
    Definition(#[from] DefinitionError),
    /// The database failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// An output would overwrite the database or an input (exit code 2).
    #[error(transparent)]
    Output(#[from] crate::output::OutputClash),
    /// Anything else.
    #[error("{0}")]
    Other(String),
}

/// A finished run: its stored record and what it warned about.
#[derive(Debug, Clone)]
pub struct TestRun {
    /// The record as stored.
    pub stored: StoredTest,
    /// Warnings about the definitions (not fatal).
    pub warnings: Vec<String>,
    /// Unfinished tests found (and marked interrupted) when the database was opened.
    pub interrupted_on_open: usize,
    /// What happened during the run (as stored in `events`).
    pub events: Vec<crate::record::Event>,
}

/// Adapts the recorder to the executive's sink. The loop never waits for
/// the writer, on any rig: when the writer falls behind the recorder
/// decimates and the record says so (the `decimation` table, the
/// `rows_skipped` result); its queue is sized so that short tests are never
/// decimated and stay deterministic (see [`Recorder`]). The optional live
/// sink (Rerun, progress) gets the same samples and never waits (see
/// [`crate::live`]).
struct RecorderSink {
    rec: Recorder,
    /// Wait for the writer rather than decimate (a simulated rig not paced
    /// to the wall clock: nothing is lost, and a seed gives one record).
    lossless: bool,
    events: EventWriter,
    /// The per-cycle rows, stored while the test runs.
    cycles: CycleWriter,
    live: Option<LiveSink>,
}

impl SampleSink for RecorderSink {
    #[inline]
    fn push(&mut self, s: &Sample) {
        if self.lossless {
            self.rec.push_blocking(*s);
        } else {
            self.rec.push(*s);
        }
        if let Some(live) = &mut self.live {
            live.push(s);
        }
    }
    #[inline]
    fn tick(&mut self, now: Instant) {
        self.rec.tick_flush(now);
        if let Some(live) = &mut self.live {
            live.tick(now);
        }
    }
    fn event(&mut self, e: &crate::record::Event) {
        self.events.send(e);
    }
    #[inline]
    fn cycle(&mut self, row: &crate::record::CycleRow) {
        self.cycles.push(row);
        if let Some(live) = &mut self.live {
            live.cycle(row);
        }
    }
    #[inline]
    fn failed(&self) -> bool {
        self.rec.failed()
    }
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}

/// The controller settings actually used (with derived values), its kind
/// and the control interval, as the record's `controller_json`.
pub fn controller_json(c: &AnyController, interval_s: f64) -> serde_json::Value {
    let mut v = c.settings_json();
    if let Some(o) = v.as_object_mut() {
        o.insert("kind".into(), c.kind().as_str().into());
        o.insert("interval_s".into(), interval_s.into());
    }
    v
}

/// The gains an MCS run starts from, and the test they came from.
#[derive(Debug, Clone, Copy, Default)]
struct WarmStart {
    from_test: Option<i64>,
    k: [f64; 2],
    kr: f64,
}

impl WarmStart {
    /// `initial_gain_*` results of the controller's adapting gains, and
    /// `initial_gains_from_test` for a warm start.
    fn results(&self, slots: &[GainSlot]) -> Vec<ResultValue> {
        let g = [self.k[0], self.k[1], self.kr];
        let mut v: Vec<ResultValue> = slots
            .iter()
            .map(|s| res::INITIAL_GAIN.of_unit(s.name, g[s.index], s.unit))
            .collect();
        if let Some(id) = self.from_test {
            v.push(ResultValue::of(&res::INITIAL_GAINS_FROM_TEST, id as f64));
        }
        v
    }
}

/// `mcs.start = "last"`: the newest completed test's final gains, read from
/// `db` without creating it (a missing database has no earlier test).
fn last_gains(
    db: &std::path::Path,
    procedure: &str,
    material: &str,
    order: u8,
) -> Result<WarmStart, SessionError> {
    if !db.exists() {
        return Ok(WarmStart::default());
    }
    let store = Store::open_readonly(db)?;
    Ok(match store.last_mcs_gains(procedure, material, order)? {
        Some(g) => WarmStart {
            from_test: Some(g.test_id),
            k: g.k,
            kr: g.kr,
        },
        None => WarmStart::default(),
    })
}

/// The controller of `req`: MCS with its initial gains resolved (a warm
/// start reads the database), or P+I.
fn build_controller(
    req: &TestRequest,
    proc: &procedure::Procedure,
    spec: &specimen::Specimen,
    proc_path: &std::path::Path,
    warnings: &mut Vec<String>,
) -> Result<(AnyController, WarmStart), SessionError> {
    let d = proc.interval_s;
    let mut warm = WarmStart::default();
    let controller = match req.controller {
        ControllerKind::Mcs => {
            let mut settings = proc.mcs.clone();
            if settings.start == GainStart::Last {
                warm = last_gains(&req.db, &proc.name, &spec.material, settings.order)?;
                match warm.from_test {
                    // The record names the test (`initial_gains_from_test`).
                    Some(_) => {
                        settings.k0 = warm.k[..usize::from(settings.order)].to_vec();
                        settings.kr0 = warm.kr;
                    }
                    None => warnings.push(format!(
                        "mcs.start = last: no completed MCS test of `{}` on {} in {}; starting from mcs.k0, mcs.kr0",
                        proc.name,
                        spec.material,
                        req.db.display()
                    )),
                }
            }
            warm.k = [0.0; 2];
            warm.k[..settings.k0.len()].copy_from_slice(&settings.k0);
            warm.kr = settings.kr0;
            AnyController::Mcs(
                Mcs::new(settings, d)
                    .map_err(|e| DefinitionError::other(proc_path, e.to_string()))?,
            )
        }
        ControllerKind::Pi => AnyController::Pi(Pi::new(proc.pi, d)),
        ControllerKind::Pdfb => AnyController::Pdfb(Pdfb::new(proc.pdfb, d)),
    };
    Ok((controller, warm))
}

/// The rig of `req`: a model built for `spec` (`esh` takes the procedure's
/// `[rig]`), or the link to a front end.
fn build_rig(
    req: &TestRequest,
    proc: &procedure::Procedure,
    spec: &specimen::Specimen,
    spec_path: &std::path::Path,
    proc_path: &std::path::Path,
) -> Result<AnyRig, SessionError> {
    let d = proc.interval_s;
    Ok(match req.rig {
        RigChoice::Nominal => AnyRig::Nominal(NominalRig::new(
            d,
            spec.stiffness_n_per_mm(),
            spec.length_mm,
            spec.gauge_length_mm,
        )),
        RigChoice::Esh => AnyRig::Esh(Box::new(
            EshRig::new(proc.rig.clone(), spec, d, req.seed)
                .map_err(|m| DefinitionError::other(spec_path, m))?,
        )),
        RigChoice::Actuator => AnyRig::Actuator(Box::new(
            ActuatorRig::new(
                proc.actuator.clone(),
                ActuatorSensors {
                    position_noise_v: proc.rig.position_noise_v,
                    quantise: proc.rig.quantise,
                },
                d,
                req.seed,
            )
            .map_err(|m| DefinitionError::other(proc_path, m))?,
        )),
        RigChoice::Udp(ref addr) => {
            AnyRig::Link(Box::new(UdpRig::connect(addr, d).map_err(|e| {
                if e.is_definition() {
                    SessionError::from(DefinitionError::other(proc_path, e.to_string()))
                } else {
                    SessionError::Other(e.to_string())
                }
            })?))
        }
    })
}

/// What the recorder kept, as results (`rows_recorded`, and `rows_dropped`,
/// `rows_skipped`, `decimation_factor_max` when it had to); a recorder that
/// failed aborts the outcome. Returns true when every tick was stored.
fn recorder_results(
    finished: Result<crate::store::RecorderStats, StoreError>,
    outcome: &mut crate::record::TestOutcome,
) -> bool {
    match finished {
        Ok(st) => {
            let r = |d: &res::Declared, value: u64| ResultValue::of(d, value as f64);
            outcome
                .results
                .push(r(&res::ROWS_RECORDED, st.rows_written));
            if st.rows_dropped > 0 {
                outcome.results.push(r(&res::ROWS_DROPPED, st.rows_dropped));
            }
            if st.rows_skipped > 0 {
                outcome.results.push(r(&res::ROWS_SKIPPED, st.rows_skipped));
                outcome
                    .results
                    .push(r(&res::DECIMATION_FACTOR_MAX, st.max_factor));
            }
            st.rows_written == outcome.ticks && st.rows_dropped == 0
        }
        Err(e) => {
            outcome.status = Status::Aborted;
            outcome.reason = format!("recorder failed: {e}; {}", outcome.reason);
            false
        }
    }
}

/// The tuning `req` names (P+I only), read from its database; its gains
/// become `pi.kp` and `pi.ki` overrides after the request's own.
fn tuning_of(
    req: &TestRequest,
    spec: &specimen::Specimen,
    warnings: &mut Vec<String>,
) -> Result<(Option<TuningRow>, Vec<String>), SessionError> {
    let Some(r) = req.tuning else {
        return Ok((None, req.sets.clone()));
    };
    if req.controller != ControllerKind::Pi {
        return Err(SessionError::Other(
            "a tuning holds P+I gains: use it with --controller pi".into(),
        ));
    }
    let missing = || {
        let what = match r {
            TuningRef::Id(id) => format!("no tuning {id}"),
            TuningRef::Latest => format!("no tuning of specimen `{}`", spec.name),
        };
        DefinitionError::other(
            &req.db,
            format!(
                "{what} in this database (`servotest identify --specimen {0}` then `servotest tune --specimen {0}` make one)",
                spec.name
            ),
        )
    };
    if !req.db.exists() {
        return Err(missing().into());
    }
    let t = Store::open_readonly(&req.db)?
        .resolve_tuning(r, &spec.name)?
        .ok_or_else(missing)?;
    if t.specimen != spec.name {
        warnings.push(format!(
            "tuning {} was designed for specimen `{}`, not `{}`",
            t.id, t.specimen, spec.name
        ));
    }
    let mut sets = req.sets.clone();
    sets.push(format!("pi.kp={:?}", t.kp));
    sets.push(format!("pi.ki={:?}", t.ki));
    Ok((Some(t), sets))
}

/// Refuses to start a test whose procedure requires a calibration (or a
/// class) that `calibrations`, the ones in force on `db`, do not meet.
fn check_calibration(
    calibrations: &[InForce],
    proc: &procedure::Procedure,
    proc_path: &std::path::Path,
    db: &std::path::Path,
) -> Result<(), SessionError> {
    let Some(why) = crate::store::calibration_unmet(
        calibrations,
        proc.require_calibration,
        proc.calibration_class,
    ) else {
        return Ok(());
    };
    let field = if proc.calibration_class.is_some() {
        "calibration_class"
    } else {
        "require_calibration"
    };
    Err(DefinitionError::other(
        proc_path,
        format!(
            "{field}: the test cannot start: {why} in {} (servotest calibration list)",
            db.display()
        ),
    )
    .into())
}

/// The database refused the end of the record (full, locked): ends it
/// `aborted` with the reason `e` and no results, keeping every sample
/// committed. If even that fails the test reads `interrupted` once this
/// process is gone (its run lock is released).
fn end_aborted(
    store: &mut Store,
    id: i64,
    outcome: &mut crate::record::TestOutcome,
    e: StoreError,
    db: &std::path::Path,
    warnings: &mut Vec<String>,
) -> Result<(), SessionError> {
    outcome.status = Status::Aborted;
    outcome.reason = format!("the record could not be completed: {e}; {}", outcome.reason);
    outcome.results.clear();
    match store.finish_test(id, outcome) {
        Ok(()) => Ok(()),
        // Finished, but the seal could not be written: the next
        // writable open (or reader) seals it.
        Err(StoreError::Sealed { .. }) => {
            warnings.push(format!(
                "the record of test {id} is finished but not sealed yet ({e}); the next servotest command on {} seals it",
                db.display()
            ));
            Ok(())
        }
        Err(_) => Err(e.into()),
    }
}

/// Stores the cycles the live writer did not (`cycles_stored`: cycles
/// 1..=n are stored already, and read back for the seal, as the recorder
/// read back its samples into `samples_digest`) and the events, analyses the stored samples (only when
/// every tick was kept), turns a completed test whose own checks fail
/// `suspect` (`analysis::suspect_reasons`) and finishes (and seals) the record.
#[allow(clippy::too_many_arguments)]
fn store_outcome(
    store: &mut Store,
    id: i64,
    report: &super::RunReport,
    outcome: &mut crate::record::TestOutcome,
    per_tick: bool,
    spec: &specimen::Specimen,
    proc: &procedure::Procedure,
    verdict: &crate::analysis::VerdictInput,
    cycles_stored: crate::store::CyclesWritten,
    samples_digest: Option<crate::store::PartDigest>,
) -> Result<(), StoreError> {
    // The report's rows are cycles 1, 2, ... in order (`exec::cycles`).
    let through = cycles_stored.through;
    let all = report.cycles.len();
    match usize::try_from(through).map_or(all, |n| n.min(all)) {
        0 => store.insert_cycles(id, &report.cycles)?,
        n => store.append_cycles(id, &report.cycles[n..])?,
    }
    store.insert_rainflow(id, &report.rainflow)?;
    store.insert_events(id, &report.events)?;
    let samples = if per_tick {
        store.samples(id)?
    } else {
        Vec::new()
    };
    let mut out = outcome.clone();
    let (results, notes) =
        crate::analysis::analyze_record_with_notes(&samples, &report.cycles, spec, proc);
    out.results.extend(results);
    out.results.extend(crate::analysis::rate_results(
        &samples,
        &report.events,
        proc,
        spec.length_mm,
    ));
    out.results.extend(crate::analysis::switch_results(
        &samples,
        &report.events,
        verdict.ramp,
    ));
    // Square waves only: a sine's or a sweep's peaks past the demand are
    // its frequency response (the amplitude control's business), not an
    // edge's overshoot.
    if proc.waveform == procedure::Waveform::Square {
        out.results
            .extend(crate::analysis::overshoot_results(&samples, &report.events));
    }
    if matches!(out.status, Status::Completed | Status::Fractured) {
        let why = crate::analysis::suspect_reasons(&out.results, &notes, out.status, verdict);
        if !why.is_empty() {
            out.status = Status::Suspect;
            out.reason = format!("suspect: {} (ended: {})", why.join("; "), out.reason);
        }
    }
    let digest = cycles_stored
        .digest
        .filter(|d| d.through() == Some(through));
    let prefixes = crate::store::SealPrefixes {
        samples: samples_digest.as_ref(),
        cycles: digest.as_ref(),
    };
    store.finish_test_with(id, &out, prefixes)?;
    *outcome = out;
    Ok(())
}

/// The specimen `req` names, with its overrides applied, and its file; the
/// no-specimen stand-in where the rig needs none.
fn load_specimen(req: &TestRequest) -> Result<(specimen::Specimen, PathBuf), SessionError> {
    if req.specimen.is_empty() {
        if matches!(req.rig, RigChoice::Esh | RigChoice::Nominal) {
            return Err(SessionError::Other(format!(
                "--specimen is required on rig `{}` (the actuator rig and a udp front end need none)",
                req.rig.as_str()
            )));
        }
        return Ok((
            specimen::Specimen::no_specimen(),
            PathBuf::from("(no specimen)"),
        ));
    }
    Ok(specimen::load_with_sets(
        &req.specimen,
        req.definitions.dirs("specimens"),
        &req.specimen_sets,
    )?)
}

/// Checks the definitions of `req` as [`run_request`] would before it
/// writes a record: the specimen and the procedure load and validate with
/// their overrides, and the demand can be built for that specimen. Nothing
/// is written and no rig is opened. A tuning reference is not resolved here
/// (a campaign may make the tuning on its way; [`run_request`] resolves it).
pub fn check_request(req: &TestRequest) -> Result<(), SessionError> {
    let (spec, _) = load_specimen(req)?;
    let loaded = procedure::load(
        &req.procedure,
        req.definitions.dirs("procedures"),
        &req.sets,
    )?;
    let demand = Demand::new(&loaded.procedure, &spec)
        .map_err(|m| DefinitionError::other(&loaded.path, m))?;
    within_the_frame(&loaded.procedure, &spec, &demand, &req.rig)
        .map_err(|m| DefinitionError::other(&loaded.path, m))?;
    Ok(())
}

/// Refuses a test the frame cannot do on this bar: an `elastic_only`
/// procedure whose demand would load it past its proportional limit, and a
/// test to fracture whose bar needs more than the load limit to break (the
/// maximum force Rm S0 of its definition above `limits.load_kn`: en24t-d10
/// needs 62.7 kN of a 50 kN cell, and stalls at the 43.8 kN the simulated
/// actuator gives). On every rig with a bar: not `nominal`.
fn within_the_frame(
    proc: &procedure::Procedure,
    spec: &specimen::Specimen,
    demand: &Demand,
    rig: &RigChoice,
) -> Result<(), String> {
    if matches!(rig, RigChoice::Nominal) {
        return Ok(());
    }
    let planned = crate::analysis::VerdictInput::new(proc, spec, 0.0).fracture_planned;
    if planned
        && matches!(
            proc.waveform,
            procedure::Waveform::Ramp | procedure::Waveform::Segments
        )
        && let (Some(rm), Some(limit)) = (spec.stated_tensile_strength_mpa(), proc.limits.load_kn)
        && rm * spec.area_mm2() / 1e3 > limit.max
    {
        return Err(format!(
            "procedure `{}` tests to fracture, but specimen `{}` needs Fm = Rm S0 = {rm} MPa x {:.1} mm^2 = {:.1} kN to break, above the load limit {} kN (limits.load_kn): this frame cannot break it; use a smaller section",
            proc.name,
            spec.name,
            spec.area_mm2(),
            rm * spec.area_mm2() / 1e3,
            limit.max
        ));
    }
    let peak_kn = demand.peak_v.abs() * crate::rig::LOAD_KN_PER_V;
    let peak_mpa = peak_kn * 1e3 / spec.area_mm2();
    if !proc.elastic_only || peak_mpa <= spec.proportional_limit_mpa {
        return Ok(());
    }
    Err(format!(
        "procedure `{}` is for the elastic range, but its peak demand {peak_kn:.2} kN is {peak_mpa:.0} MPa on specimen `{}`, past its proportional limit {} MPa: the bar would yield or break; lower the amplitude to at most {:.2} kN, or use `elastic-plastic`",
        proc.name,
        spec.name,
        spec.proportional_limit_mpa,
        spec.proportional_limit_mpa * spec.area_mm2() / 1e3
    ))
}

/// Runs one test into the database and returns its stored record.
pub fn run_request(req: &TestRequest, stop: &AtomicBool) -> Result<TestRun, SessionError> {
    let (spec, spec_path) = load_specimen(req)?;
    let mut warnings: Vec<String> = Vec::new();
    let (tuning, sets) = tuning_of(req, &spec, &mut warnings)?;
    let loaded = procedure::load(&req.procedure, req.definitions.dirs("procedures"), &sets)?;
    let proc = &loaded.procedure;
    let d = proc.interval_s;
    // The design placed the poles of the loop sampled at its interval
    // (`tune`): at another interval the same gains give other poles.
    if let Some(t) = &tuning
        && let Some(di) = t.report["interval_s"].as_f64()
        && (di - d).abs() > 1e-12
    {
        warnings.push(format!(
            "tuning {} was designed for a loop interval of {di} s, but `{}` runs at {d} s: its closed-loop poles are not the ones it reports",
            t.id, proc.name
        ));
    }
    let demand = Demand::new(proc, &spec).map_err(|m| DefinitionError::other(&loaded.path, m))?;
    within_the_frame(proc, &spec, &demand, &req.rig)
        .map_err(|m| DefinitionError::other(&loaded.path, m))?;
    let verdict =
        crate::analysis::VerdictInput::new(proc, &spec, demand.peak_v * crate::rig::LOAD_KN_PER_V);
    let (mut controller, warm) = build_controller(req, proc, &spec, &loaded.path, &mut warnings)?;
    let mut rig = build_rig(req, proc, &spec, &spec_path, &loaded.path)?;
    warnings.extend(
        proc.warnings(&spec)
            .into_iter()
            .map(|w| format!("{}: {w}", loaded.path.display())),
    );
    if matches!(req.rig, RigChoice::Udp(_)) && proc.rig != EshParams::default() {
        warnings.push(format!(
            "{}: rig.* settings do not reach a udp rig: the front end owns the machine",
            loaded.path.display()
        ));
    }
    let header = TestHeader {
        specimen: spec.name.clone(),
        procedure: proc.name.clone(),
        controller: controller.kind().as_str().into(),
        rig: req.rig.as_str(),
        seed: req.seed,
        procedure_json: serde_json::to_value(proc)
            .map_err(|e| SessionError::Other(e.to_string()))?,
        specimen_json: serde_json::to_value(&spec)
            .map_err(|e| SessionError::Other(e.to_string()))?,
        controller_json: {
            let mut v = controller_json(&controller, d);
            if let (Some(o), false) = (v.as_object_mut(), controller.adaptive_gains().is_empty()) {
                o.insert("start_from_test".into(), warm.from_test.into());
            }
            if let (Some(o), Some(t)) = (v.as_object_mut(), &tuning) {
                o.insert("tuning_id".into(), t.id.into());
            }
            v
        },
        rig_json: rig.describe(),
    };
    // Opened before the record so that a bad `--rrd` path leaves no record behind.
    let live = match &req.live {
        Some(cfg) => {
            if let Some(rrd) = &cfg.rrd {
                crate::output::refuse_clash(
                    "--rrd",
                    rrd,
                    Some(&req.db),
                    &[&loaded.path, &spec_path],
                )?;
            }
            let mut plan = LivePlan::new(proc, &demand, &spec, controller.kind().adapts());
            plan.simulated = !matches!(req.rig, RigChoice::Udp(_));
            let name = format!(
                "{} on {} ({})",
                proc.name,
                spec.name,
                controller.kind().as_str()
            );
            Some(LiveSink::start(cfg, plan, &name).map_err(SessionError::Other)?)
        }
        None => None,
    };
    let calibrations = calibrations_in_force(&req.db)?;
    check_calibration(&calibrations, proc, &loaded.path, &req.db)?;
    let cal_warnings = crate::store::calibration_warnings(&calibrations);
    warnings.extend(cal_warnings.iter().cloned());
    let provenance = Provenance {
        host: host_name(),
        software_version: env!("CARGO_PKG_VERSION").into(),
        git_revision: env!("SERVOTEST_GIT_REV").into(),
        operator: req.operator.clone(),
        procedure_text: std::fs::read_to_string(&loaded.path).unwrap_or_default(),
        specimen_text: std::fs::read_to_string(&spec_path).unwrap_or_default(),
        overrides: req.sets.iter().chain(&req.specimen_sets).cloned().collect(),
        warnings: warnings.clone(),
        calibrations,
        frame: req.frame.clone().unwrap_or_default(),
        series: req.series.clone(),
    };
    let mut store = Store::open(&req.db)?;
    let interrupted_on_open = store.interrupted_on_open();
    let id = store.create_test_with(&header, &provenance)?;
    let rec = Recorder::start(&req.db, id, CHUNK_ROWS)?;
    if let Some(live) = &live {
        live.begin(id, &header);
    }
    let events = EventWriter::start(&req.db, id)?;
    let cycles = CycleWriter::start(&req.db, id)?;
    let mut sink = RecorderSink {
        rec,
        lossless: !req.realtime && !req.rig.has_own_clock(),
        events,
        cycles,
        live,
    };
    let report = run_test(
        &mut rig,
        &mut controller,
        proc,
        demand,
        &spec,
        &mut sink,
        stop,
        &RunOptions {
            realtime: req.realtime,
        },
    );
    let mut outcome = report.outcome.clone();
    outcome
        .results
        .extend(warm.results(controller.adaptive_gains()));
    if let Some(t) = &tuning {
        outcome
            .results
            .push(ResultValue::of(&res::PI_TUNING_ID, t.id as f64));
    }
    let live = sink.live.take();
    // The complete list is stored below; the live writer only has to be done first.
    sink.events.finish();
    let cycles_stored = sink.cycles.finish();
    let (finished, samples_digest) = match sink.rec.finish_with_digest() {
        Ok((stats, digest)) => (Ok(stats), digest),
        Err(e) => (Err(e), None),
    };
    let per_tick = recorder_results(finished, &mut outcome);
    let stored_ok = store_outcome(
        &mut store,
        id,
        &report,
        &mut outcome,
        per_tick,
        &spec,
        proc,
        &verdict,
        cycles_stored,
        samples_digest,
    );
    if let Err(e) = stored_ok {
        end_aborted(&mut store, id, &mut outcome, e, &req.db, &mut warnings)?;
    }
    let stored = store
        .get_test(id)?
        .ok_or_else(|| SessionError::Other(format!("test {id} vanished from the database")))?;
    if let Some(live) = live {
        let summary = live.finish(&stored, &report.cycles);
        if summary.rows_dropped > 0 {
            warnings.push(format!(
                "live view: {} of {} samples dropped (the logger fell behind; the SQLite record is complete)",
                summary.rows_dropped,
                summary.rows_dropped + summary.rows_logged
            ));
        }
    }
    Ok(TestRun {
        stored,
        warnings,
        interrupted_on_open,
        events: report.events,
    })
}
