//! The terminal progress bar of `servotest run` (indicatif, on stderr).
//!
//! The loop only stores its tick count in an `AtomicU64` (see
//! [`super::LiveSink`]); this thread reads it every [`UPDATE`] of wall time
//! and draws. The bar appears only once a run has lasted [`SHOW_AFTER`], so
//! short tests print nothing.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::LivePlan;

/// How often the bar is updated, wall time.
pub const UPDATE: Duration = Duration::from_millis(100);
/// A run shorter than this shows no bar.
pub const SHOW_AFTER: Duration = Duration::from_secs(1);

/// A running progress bar; [`Progress::finish`] clears it.
pub struct Progress {
    stop: Sender<()>,
    thread: Option<JoinHandle<()>>,
}

impl Progress {
    /// Starts the drawing thread over the loop's tick `counter`.
    pub fn start(counter: Arc<AtomicU64>, plan: &LivePlan) -> Progress {
        let (stop, stop_rx) = std::sync::mpsc::channel::<()>();
        let d = plan.interval_s;
        let freq = plan.freq_hz;
        let cycles = plan.planned_cycles();
        let thread = std::thread::Builder::new()
            .name("servotest-progress".into())
            .spawn(move || {
                // Drawn hidden at first, so that the ETA estimate has the
                // whole history when the bar appears.
                let bar = new_bar(cycles);
                let t0 = Instant::now();
                let mut shown = false;
                // Rate over the last second: (wall time, position) a second ago.
                let mut window = (t0, 0u64);
                let mut rate = 0.0;
                loop {
                    if !matches!(stop_rx.recv_timeout(UPDATE), Err(RecvTimeoutError::Timeout)) {
                        bar.finish_and_clear();
                        return;
                    }
                    let ticks = counter.load(Ordering::Relaxed);
                    let t_s = ticks as f64 * d;
                    let pos = match freq {
                        Some(f) => (t_s * f + 1e-9).floor() as u64,
                        None => ticks,
                    };
                    bar.set_position(pos);
                    let now = Instant::now();
                    let dt = now.duration_since(window.0).as_secs_f64();
                    if dt >= 1.0 {
                        rate = (pos - window.1.min(pos)) as f64 / dt;
                        window = (now, pos);
                    }
                    if !shown && now.duration_since(t0) >= SHOW_AFTER {
                        bar.set_draw_target(ProgressDrawTarget::stderr_with_hz(10));
                        shown = true;
                    }
                    if shown {
                        let unit = if freq.is_some() { "cycles" } else { "ticks" };
                        let speed = t_s / now.duration_since(t0).as_secs_f64().max(1e-9);
                        bar.set_message(format!(
                            "{rate:.0} {unit}/s, t = {t_s:.1} s simulated, {speed:.1}x real time"
                        ));
                    }
                }
            })
            .ok();
        Progress { stop, thread }
    }

    /// Stops and clears the bar.
    pub fn finish(mut self) {
        let _ = self.stop.send(());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn new_bar(cycles: Option<u64>) -> ProgressBar {
    let target = ProgressDrawTarget::hidden();
    match cycles {
        Some(n) => ProgressBar::with_draw_target(Some(n), target).with_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar}] {human_pos}/{human_len} cycles, ETA {eta} ({msg})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        ),
        None => ProgressBar::with_draw_target(None, target).with_style(
            ProgressStyle::with_template("{spinner} {elapsed_precise} {human_pos} ticks ({msg})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        ),
    }
}
