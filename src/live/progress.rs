//! The terminal progress bar of `servotest run` (indicatif, on stderr).
//!
//! The loop only stores its tick count in an `AtomicU64` (see
//! [`super::LiveSink`]); this thread reads it every [`UPDATE`] and draws,
//! once a run has lasted [`SHOW_AFTER`]. The ETA is servotest's own: the
//! time left to the planned end (`LivePlan::planned_ticks`) at the speed of
//! the last second ([`eta_s`]). On the hardware link the time shown is the
//! machine's; only a model's is "simulated".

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
        let planned_ticks = plan.planned_ticks;
        let simulated = plan.simulated;
        let thread = std::thread::Builder::new()
            .name("servotest-progress".into())
            .spawn(move || {
                // Drawn hidden at first, so that the ETA estimate has the
                // whole history when the bar appears.
                let bar = new_bar(cycles);
                let t0 = Instant::now();
                let mut shown = false;
                // Rates over the last second: (wall time, position, ticks) a second ago.
                let mut window = (t0, 0u64, 0u64);
                let mut rate = 0.0;
                let mut ticks_per_s = 0.0;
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
                        ticks_per_s = (ticks - window.2.min(ticks)) as f64 / dt;
                        window = (now, pos, ticks);
                    }
                    if !shown && now.duration_since(t0) >= SHOW_AFTER {
                        bar.set_draw_target(ProgressDrawTarget::stderr_with_hz(10));
                        shown = true;
                    }
                    if shown {
                        let unit = if freq.is_some() { "cycles" } else { "ticks" };
                        let eta = eta_s(ticks, planned_ticks, ticks_per_s)
                            .map_or("-".to_string(), format_eta);
                        let clock = if simulated {
                            let speed = t_s / now.duration_since(t0).as_secs_f64().max(1e-9);
                            format!("t = {t_s:.1} s simulated, {speed:.1}x real time")
                        } else {
                            format!("t = {t_s:.1} s")
                        };
                        bar.set_message(format!("ETA {eta}, {rate:.0} {unit}/s, {clock}"));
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

/// Wall seconds left to the planned end: the ticks still to run at the
/// tick rate of the last second; `None` before a rate is known.
pub fn eta_s(ticks_done: u64, planned_ticks: u64, ticks_per_s: f64) -> Option<f64> {
    (ticks_per_s > 0.0 && ticks_per_s.is_finite())
        .then(|| planned_ticks.saturating_sub(ticks_done) as f64 / ticks_per_s)
}

/// `42 s`, `6m 05s`, `2h 03m`.
pub fn format_eta(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{}m {:02}s", s / 60, s % 60),
        _ => format!("{}h {:02}m", s / 3600, (s % 3600) / 60),
    }
}

fn new_bar(cycles: Option<u64>) -> ProgressBar {
    let target = ProgressDrawTarget::hidden();
    match cycles {
        Some(n) => ProgressBar::with_draw_target(Some(n), target).with_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar}] {human_pos}/{human_len} cycles ({msg})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        ),
        None => ProgressBar::with_draw_target(None, target).with_style(
            ProgressStyle::with_template("{spinner} {elapsed_precise} {human_pos} ticks ({msg})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_is_the_ticks_left_at_the_last_rate() {
        // A run like the issue's: 1 562 of 100 000 cycles at 10 Hz and
        // D = 1 ms (100 ticks a cycle, 10^7 ticks planned) at 1.5 x 10^6
        // ticks/s has 6.6 s left, not 7 min.
        let eta = eta_s(156_200, 10_000_000, 1.5e6).unwrap();
        assert!((eta - 6.562_533).abs() < 1e-6, "{eta}");
        assert_eq!(format_eta(eta), "7 s");
        assert_eq!(eta_s(10, 100, 0.0), None);
        assert_eq!(eta_s(200, 100, 5.0), Some(0.0));
        assert_eq!(format_eta(365.0), "6m 05s");
        assert_eq!(format_eta(7385.0), "2h 03m");
    }
}
