//! Operator interrupts: which signal asked a run to stop, and how often.
//!
//! Signals are process-wide, so this is process-wide state: the signal
//! thread ([`install_signal_handlers`]) counts SIGINT, SIGTERM and SIGHUP
//! and raises the run's stop flag. The executive reads the count once per
//! tick (one atomic load): the first signal starts a controlled unload,
//! a second one means stop now (valve to zero, then the procedure's most
//! severe limit action: position hold, or hydraulics off).

use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU32, Ordering};

use signal_hook::consts::signal::{SIGHUP, SIGINT, SIGTERM};

/// Signals received since the process started.
static RECEIVED: AtomicU32 = AtomicU32::new(0);
/// The number of the last signal received (0: none).
static LAST: AtomicI32 = AtomicI32::new(0);

/// Counts SIGINT, SIGTERM and SIGHUP from now on, each raising `stop`. The
/// handler only writes to a pipe (signal-hook); a thread of its own does
/// the counting. Call it once per process.
pub fn install_signal_handlers(stop: &'static AtomicBool) -> std::io::Result<()> {
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                note_signal(sig, stop);
            }
        })?;
    Ok(())
}

/// Records signal `sig` and raises `stop`: what the signal thread does,
/// callable directly for a stop that is not a signal.
pub fn note_signal(sig: i32, stop: &AtomicBool) {
    LAST.store(sig, Ordering::Relaxed);
    RECEIVED.fetch_add(1, Ordering::AcqRel);
    stop.store(true, Ordering::Release);
}

/// Signals received so far.
pub fn signals_received() -> u32 {
    RECEIVED.load(Ordering::Acquire)
}

/// How the last signal is named in records: `SIGINT (Ctrl-C)`, `SIGTERM`,
/// `SIGHUP`, or `a stop request` when the stop flag was raised without a
/// signal (a campaign's worker, a test).
pub fn last_signal_name() -> &'static str {
    match LAST.load(Ordering::Relaxed) {
        SIGINT => "SIGINT (Ctrl-C)",
        SIGTERM => "SIGTERM",
        SIGHUP => "SIGHUP",
        _ => "a stop request",
    }
}
