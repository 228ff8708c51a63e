//! Runs the tests of a campaign on a pool of worker threads. Each test is
//! independent (its own rig, controller, seed and database connections), so
//! the numbers do not depend on the number of jobs; results come back in
//! campaign order.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use std::path::Path;

use super::{SessionError, TestRequest, TestRun, check_request, run_request};
use crate::control::ControllerKind;
use crate::error::DefinitionError;
use crate::procedure::{Campaign, CampaignTuning};
use crate::store::TuningRef;

/// Runs `tests` with `jobs` workers; `progress(done, total)` is called after each test.
pub fn run_campaign(
    tests: &[CampaignTest],
    jobs: usize,
    stop: &AtomicBool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<Result<TestRun, SessionError>> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<TestRun, SessionError>>>> =
        tests.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, tests.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= tests.len() || stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let r = run_request(&tests[i].request, stop);
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(r);
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, tests.len());
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .ok()
                .flatten()
                .unwrap_or_else(|| Err(SessionError::Other("not run (interrupted)".into())))
        })
        .collect()
}

/// Checks the definitions of every test of the campaign in `file` before
/// any of them runs, so that a bad specimen in the last run does not
/// surface after an hour of tests. One error names the campaign file and
/// lists each distinct problem once, with the tests it hits; nothing is
/// written.
pub fn check_campaign(file: &Path, tests: &[CampaignTest]) -> Result<(), DefinitionError> {
    let mut problems: Vec<(String, Vec<usize>)> = Vec::new();
    for t in tests {
        if let Err(e) = check_request(&t.request) {
            let text = e.to_string();
            match problems.iter_mut().find(|(p, _)| *p == text) {
                Some((_, hit)) => hit.push(t.index),
                None => problems.push((text, vec![t.index])),
            }
        }
    }
    if problems.is_empty() {
        return Ok(());
    }
    let bad: usize = problems.iter().map(|(_, hit)| hit.len()).sum();
    let mut message = format!(
        "{bad} of {} tests have definitions that do not load; no test was run:",
        tests.len()
    );
    for (text, hit) in &problems {
        let list: Vec<String> = hit.iter().map(|i| i.to_string()).collect();
        let which = if hit.len() == 1 { "test" } else { "tests" };
        message.push_str(&format!("\n  {which} {}: {text}", list.join(", ")));
    }
    Err(DefinitionError::other(file, message))
}

/// One expanded test of a campaign.
#[derive(Debug, Clone)]
pub struct CampaignTest {
    /// Position in the campaign (0-based).
    pub index: usize,
    /// Set label.
    pub label: String,
    /// The request.
    pub request: TestRequest,
    /// A P+I test whose specimen is identified and tuned before the
    /// campaign runs (`tuning = "identify"`, `tune::prepare_campaign`).
    pub identify_first: bool,
    /// The stress amplitude of a test of an S-N series (`[sn]`), MPa.
    pub sn_amplitude_mpa: Option<f64>,
}

/// The request of one campaign test.
#[allow(clippy::too_many_arguments)]
fn request(
    procedure: &str,
    specimen: &str,
    controller: ControllerKind,
    rig: crate::rig::RigChoice,
    seed: u64,
    sets: Vec<String>,
    specimen_sets: Vec<String>,
    db: &Path,
    definitions: &crate::locate::Roots,
) -> TestRequest {
    TestRequest {
        procedure: procedure.to_string(),
        specimen: specimen.to_string(),
        controller,
        rig,
        seed,
        sets,
        specimen_sets,
        realtime: false,
        db: db.to_path_buf(),
        definitions: definitions.clone(),
        live: None,
        tuning: None,
        operator: super::default_operator(),
        frame: None,
        series: None,
    }
}

/// Expands `campaign`'s runs into tests, in file order: run, then
/// specimen, then controller. An S-N series (`[sn]`) expands by
/// amplitude, then specimen (seed, seed + 1, ...), labelled `sn-AMPMPa`.
pub fn expand_campaign(
    campaign: &Campaign,
    db: &Path,
    definitions: &crate::locate::Roots,
) -> Vec<CampaignTest> {
    let mut out = Vec::new();
    if let Some(sn) = &campaign.sn {
        for &a in &sn.amplitudes_mpa {
            for i in 0..sn.specimens_per_level {
                out.push(CampaignTest {
                    index: out.len(),
                    label: format!("sn-{a}MPa"),
                    request: request(
                        &sn.procedure,
                        &sn.specimen,
                        sn.controller,
                        campaign.rig.clone(),
                        sn.seed + u64::from(i),
                        sn.test_sets(a),
                        sn.specimen_sets.clone(),
                        db,
                        definitions,
                    ),
                    identify_first: false,
                    sn_amplitude_mpa: Some(a),
                });
            }
        }
    }
    // A run without specimens (the actuator rig) is one test per controller.
    let none = [String::new()];
    for r in &campaign.run {
        let specimens: &[String] = if r.specimens.is_empty() {
            &none
        } else {
            &r.specimens
        };
        for s in specimens {
            for c in &r.controllers {
                let pi = *c == ControllerKind::Pi;
                let mut request = request(
                    &r.procedure,
                    s,
                    *c,
                    r.rig.clone().unwrap_or_else(|| campaign.rig.clone()),
                    r.seed,
                    r.sets.clone(),
                    r.specimen_sets.clone(),
                    db,
                    definitions,
                );
                request.tuning =
                    (pi && r.tuning == Some(CampaignTuning::Latest)).then_some(TuningRef::Latest);
                out.push(CampaignTest {
                    identify_first: pi && r.tuning == Some(CampaignTuning::Identify),
                    index: out.len(),
                    label: r.label.clone().unwrap_or_else(|| r.procedure.clone()),
                    request,
                    sn_amplitude_mpa: None,
                });
            }
        }
    }
    out
}
