//! Preparing a test: the definitions and their overrides, the tuning, the
//! MCS warm start, the calibrations in force, the provenance, the rig and
//! the controller, and the live view, all resolved before the record is
//! created (a request that cannot run leaves no record behind).

use std::path::PathBuf;

use super::{SessionError, TestRequest};
use crate::control::{
    AnyController, Controller, ControllerKind, GainSlot, GainStart, Mcs, Pdfb, Pi,
};
use crate::error::DefinitionError;
use crate::live::{LivePlan, LiveSink};
use crate::procedure::{self, Demand, LoadedProcedure};
use crate::record::{ResultValue, TestHeader};
use crate::results as res;
use crate::rig::{AnyRig, BuildError, Rig, RigChoice, RigInputs};
use crate::specimen;
use crate::store::{InForce, Provenance, Store, TuningRef, TuningRow};

/// A test ready to run: everything [`super::run_request`] needs before it
/// creates the record.
pub(super) struct Prepared {
    pub(super) spec: specimen::Specimen,
    pub(super) loaded: LoadedProcedure,
    pub(super) tuning: Option<TuningRow>,
    pub(super) demand: Demand,
    pub(super) verdict: crate::analysis::VerdictInput,
    pub(super) controller: AnyController,
    pub(super) warm: WarmStart,
    pub(super) rig: AnyRig,
    pub(super) header: TestHeader,
    pub(super) live: Option<LiveSink>,
    pub(super) provenance: Provenance,
    pub(super) warnings: Vec<String>,
    /// The session's connection, if preparing opened it (the database
    /// exists); otherwise the record opens (and creates) it.
    pub(super) store: Option<Store>,
    /// The frame it runs on.
    pub(super) frame: FrameOfRun,
}

/// Resolves the definitions of `req`, builds its rig and controller, opens
/// its live view and gathers its provenance.
pub(super) fn prepare(req: &TestRequest) -> Result<Prepared, SessionError> {
    let frame = frame_of(req)?;
    let rig_kind = rig_of(req, &frame)?;
    let (spec, spec_path) = load_specimen(req, &rig_kind)?;
    let mut warnings: Vec<String> = Vec::new();
    let mut db = SessionDb {
        path: &req.db,
        store: None,
    };
    let (tuning, sets) = tuning_of(req, &mut db, &spec, &mut warnings)?;
    let loaded = procedure_on_frame(req, &sets, &frame)?;
    let proc = &loaded.procedure;
    let d = proc.interval_s;
    if (frame.frame.interval_s - d).abs() > 1e-12 {
        warnings.push(format!(
            "{}: interval_s = {d} s, but frame `{}` runs its loop at {} s ({})",
            loaded.path.display(),
            frame.frame.id,
            frame.frame.interval_s,
            frame.path.display()
        ));
    }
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
    within_the_frame(proc, &spec, &demand, &rig_kind)
        .map_err(|m| DefinitionError::other(&loaded.path, m))?;
    let verdict =
        crate::analysis::VerdictInput::new(proc, &spec, proc.scales.load.to_unit(demand.peak_v));
    let (controller, warm) =
        build_controller(req, &mut db, proc, &spec, &loaded.path, &mut warnings)?;
    let rig = build_rig(
        req,
        &rig_kind,
        &frame,
        proc,
        &spec,
        &spec_path,
        &loaded.path,
    )?;
    warnings.extend(
        proc.warnings(&spec)
            .into_iter()
            .map(|w| format!("{}: {w}", loaded.path.display())),
    );
    if matches!(rig_kind, RigChoice::Udp(_))
        && proc.origin.given.iter().any(|k| k.starts_with("rig."))
    {
        warnings.push(format!(
            "{}: rig.* settings do not reach a udp rig: the front end owns the machine",
            loaded.path.display()
        ));
    }
    let header = TestHeader {
        specimen: spec.name.clone(),
        procedure: proc.name.clone(),
        controller: controller.kind().as_str().into(),
        rig: rig_kind.as_str(),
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
            plan.simulated = !matches!(rig_kind, RigChoice::Udp(_));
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
    let calibrations = calibrations_in_force(&mut db, &frame.frame)?;
    check_calibration(&calibrations, proc, &loaded.path, &req.db, &frame)?;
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
        frame: frame.frame.id.clone(),
        frame_text: frame.text.clone(),
        series: req.series.clone(),
    };
    Ok(Prepared {
        frame,
        spec,
        loaded,
        tuning,
        demand,
        verdict,
        controller,
        warm,
        rig,
        header,
        live,
        provenance,
        warnings,
        store: db.store,
    })
}

/// The frame a session runs on, with its file and text.
#[derive(Debug, Clone)]
pub struct FrameOfRun {
    /// The definition.
    pub frame: crate::frame::Frame,
    /// Its file.
    pub path: PathBuf,
    /// Its text, as read (recorded with the test).
    pub text: String,
}

/// The frame `req` runs on: the definition `--frame` names (a name in the
/// frames folders or a path), else `actuator-rig` for `--rig actuator`,
/// else the station's ([`crate::store::station_frame`]: `SERVOTEST_FRAME`,
/// else [`crate::frame::DEFAULT_FRAME`]). A name that resolves to no
/// definition is an error naming the folders searched.
pub fn frame_of(req: &TestRequest) -> Result<FrameOfRun, SessionError> {
    let name = match (&req.frame, &req.rig) {
        (Some(n), _) => n.clone(),
        (None, RigChoice::Actuator) => crate::frame::ACTUATOR_FRAME.to_string(),
        (None, _) => crate::store::station_frame(),
    };
    let (frame, path, text) = crate::frame::load_with_text(&name, req.definitions.dirs("frames"))?;
    Ok(FrameOfRun { frame, path, text })
}

/// The session's own connection to the database, opened once, on first
/// use: the tuning, the warm start and the calibrations are read through
/// it, and the record is written through it. A database that does not
/// exist yet is not created to be read (it has no tuning, earlier test or
/// calibration); the record creates it.
struct SessionDb<'a> {
    path: &'a std::path::Path,
    store: Option<Store>,
}

impl SessionDb<'_> {
    /// The connection, opening it if the database exists; `None` if it does not.
    fn get(&mut self) -> Result<Option<&Store>, SessionError> {
        if self.store.is_none() && self.path.exists() {
            self.store = Some(Store::open(self.path)?);
        }
        Ok(self.store.as_ref())
    }
}

/// The calibrations in force today on `db` for the transducers of `frame`
/// (none when `db` does not exist).
fn calibrations_in_force(
    db: &mut SessionDb,
    frame: &crate::frame::Frame,
) -> Result<Vec<InForce>, SessionError> {
    let day = crate::store::today();
    match db.get()? {
        Some(store) => Ok(store.calibrations_in_force(day, frame)?),
        None => Ok(crate::store::in_force(&[], day, frame)),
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
pub(super) struct WarmStart {
    from_test: Option<i64>,
    k: [f64; 2],
    kr: f64,
}

impl WarmStart {
    /// `initial_gain_*` results of the controller's adapting gains, and
    /// `initial_gains_from_test` for a warm start.
    pub(super) fn results(&self, slots: &[GainSlot]) -> Vec<ResultValue> {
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
    db: &mut SessionDb,
    procedure: &str,
    material: &str,
    order: u8,
) -> Result<WarmStart, SessionError> {
    let Some(store) = db.get()? else {
        return Ok(WarmStart::default());
    };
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
    db: &mut SessionDb,
    proc: &procedure::TestSpec,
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
                warm = last_gains(db, &proc.name, &spec.material, settings.order)?;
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

/// The procedure of `req` with the overrides `sets`, on `frame`.
fn procedure_on_frame(
    req: &TestRequest,
    sets: &[String],
    frame: &FrameOfRun,
) -> Result<LoadedProcedure, SessionError> {
    let mut loaded = procedure::load(&req.procedure, req.definitions.dirs("procedures"), sets)?;
    loaded.procedure.on_frame(&frame.frame)?;
    Ok(loaded)
}

/// What runs behind `frame` for `req` ([`RigChoice::on_frame`]).
fn rig_of(req: &TestRequest, frame: &FrameOfRun) -> Result<RigChoice, SessionError> {
    req.rig.on_frame(&frame.frame).map_err(|why| {
        DefinitionError::other(&frame.path, format!("--rig {}: {why}", req.rig.as_str())).into()
    })
}

/// The rig `kind` of `req` on `frame` ([`AnyRig::build`]), its errors
/// named by the file whose definition is wrong.
fn build_rig(
    req: &TestRequest,
    kind: &RigChoice,
    frame: &FrameOfRun,
    proc: &procedure::TestSpec,
    spec: &specimen::Specimen,
    spec_path: &std::path::Path,
    proc_path: &std::path::Path,
) -> Result<AnyRig, SessionError> {
    let inputs = RigInputs {
        frame: &frame.frame,
        scales: proc.scales,
        sim: &proc.rig,
        actuator: &proc.actuator,
        specimen: spec,
        interval_s: proc.interval_s,
        seed: req.seed,
    };
    AnyRig::build(kind, &inputs).map_err(|e| match e {
        BuildError::Specimen(m) => DefinitionError::other(spec_path, m).into(),
        BuildError::Settings(m) => DefinitionError::other(proc_path, m).into(),
        BuildError::Frame(m) => DefinitionError::other(&frame.path, m).into(),
        // A frame mismatch is the frame file's; an interval mismatch the
        // procedure's.
        BuildError::Link(e) if e.is_frame_mismatch() => {
            DefinitionError::other(&frame.path, e.to_string()).into()
        }
        BuildError::Link(e) if e.is_definition() => {
            DefinitionError::other(proc_path, e.to_string()).into()
        }
        BuildError::Link(e) => SessionError::Other(e.to_string()),
    })
}

/// The tuning `req` names (P+I only), read from its database; its gains
/// become `pi.kp` and `pi.ki` overrides after the request's own.
fn tuning_of(
    req: &TestRequest,
    db: &mut SessionDb,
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
    let Some(store) = db.get()? else {
        return Err(missing().into());
    };
    let t = store.resolve_tuning(r, &spec.name)?.ok_or_else(missing)?;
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
/// class) that `calibrations`, the ones in force on `db` for the
/// transducers of `frame`, do not meet.
fn check_calibration(
    calibrations: &[InForce],
    proc: &procedure::TestSpec,
    proc_path: &std::path::Path,
    db: &std::path::Path,
    frame: &FrameOfRun,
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
            "{field}: the test cannot start on frame {:?} ({}): {why} in {} (servotest calibration list)",
            frame.frame.id,
            frame.path.display(),
            db.display()
        ),
    )
    .into())
}

/// The specimen `req` names, with its overrides applied, and its file; the
/// no-specimen stand-in where the rig needs none.
fn load_specimen(
    req: &TestRequest,
    rig: &RigChoice,
) -> Result<(specimen::Specimen, PathBuf), SessionError> {
    if req.specimen.is_empty() {
        if rig.needs_specimen() {
            return Err(SessionError::Other(format!(
                "--specimen is required on rig `{}` (the actuator rig and a udp front end need none)",
                rig.as_str()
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
    let frame = frame_of(req)?;
    let rig = rig_of(req, &frame)?;
    let (spec, _) = load_specimen(req, &rig)?;
    let loaded = procedure_on_frame(req, &req.sets, &frame)?;
    let demand = Demand::new(&loaded.procedure, &spec)
        .map_err(|m| DefinitionError::other(&loaded.path, m))?;
    within_the_frame(&loaded.procedure, &spec, &demand, &rig)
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
    proc: &procedure::TestSpec,
    spec: &specimen::Specimen,
    demand: &Demand,
    rig: &RigChoice,
) -> Result<(), String> {
    if matches!(rig, RigChoice::Nominal) {
        return Ok(());
    }
    let planned = crate::analysis::VerdictInput::new(proc, spec, 0.0).fracture_planned;
    if planned
        && proc.program.kind() == procedure::ProgramKind::Tensile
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
    let peak_kn = proc.scales.load.to_unit(demand.peak_v.abs());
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
