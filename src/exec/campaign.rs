//! Runs the tests of a campaign on a pool of worker threads. Each test is
//! independent (its own rig, controller, seed and database connections), so
//! the numbers do not depend on the number of jobs; results come back in
//! campaign order.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::session::{SessionError, TestRun, run_request};
use crate::procedure::campaign::CampaignTest;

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
