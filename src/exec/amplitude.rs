//! Amplitude control: the outer loop of peak-valley compensation (MTS's
//! PVC, Instron's amplitude control) over a cyclic load demand.
//!
//! From each cycle's peak P and valley V, A = (P - V)/2 and M = (P + V)/2:
//! - amplitude, a relaxed Newton step on g = A_m/A_c (times the gain's
//!   rise g_n/g_(n-1), clamped to [1, 1.15]):
//!   A_c <- A_c + gain (A_t/g - A_c), at most half the target per update;
//! - mean, an integral step (static gain one): M_c <- M_c + gain (M_t - M_m);
//! - the command keeps the demand's shape: r_c = M_c + (A_c/A_t)(r - M_t),
//!   continuous across a block change (`retarget`, `exec::blocks`).
//!
//! It gives up (an `amplitude` event; back to the uncompensated demand) on
//! a saturated valve, `max_command_ratio` or 95 % of the load limit, and
//! freezes on a stiffness drop. Nothing here allocates on a tick. Settings:
//! [`crate::procedure::AmplitudeControl`]; why: docs/guide/fatigue.md.

use crate::procedure::AmplitudeControl;
use crate::record::{CycleRow, EventKind, ResultValue};
use crate::results as res;

use super::events::EventLog;

/// The state of the outer loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Moving the command towards the targets.
    Adjusting,
    /// Stopped: the targets cannot be reached (saturation, a bound).
    GaveUp,
    /// Stopped: the specimen's stiffness dropped.
    Frozen,
}

/// The outer loop of one cyclic run, in kN.
#[derive(Debug, Clone)]
pub(super) struct AmplitudeLoop {
    s: AmplitudeControl,
    target_amp_kn: f64,
    target_mean_kn: f64,
    cmd_amp_kn: f64,
    cmd_mean_kn: f64,
    /// The valve command limit of the inner loop, V.
    command_limit_v: f64,
    /// Bound on the commanded peak |M_c| + A_c, kN.
    max_peak_kn: f64,
    state: State,
    /// The command changed at the start of the open cycle.
    transient: bool,
    in_band: u32,
    converged_at: Option<u64>,
    max_abs_u_v: f64,
    max_peak_overshoot_kn: f64,
    last: Option<CycleRow>,
    /// A_c/A_t, kept with them by [`AmplitudeLoop::set_command_amplitude`]
    /// (the map divided every tick).
    scale: f64,
    /// The measured ratio A_m/A_c of the last update (the gain's trend).
    last_gain: Option<f64>,
    /// Updates in a row that needed more than the largest command.
    over_max: u32,
    /// It gave up at some time (a block program resumes at the next block).
    ever_gave_up: bool,
    /// The target demand and the command of the last tick, kN.
    last_r_kn: f64,
    last_c_kn: f64,
    /// The command's way into the first peak after a block change.
    blend: Option<Blend>,
}

/// The command across a block change (`retarget`), from its last value
/// before the change `from_c_kn` (at the target `from_r_kn`) to the new
/// block's commanded peak (at the target `to_r_kn`), linear in the target's
/// progress `w` in [0, 1]; it ends when the target reaches (or turns
/// before) `to_r_kn`.
#[derive(Debug, Clone, Copy)]
struct Blend {
    from_r_kn: f64,
    from_c_kn: f64,
    to_r_kn: f64,
    w: f64,
}

/// Updates in a row at the largest command, still short, before giving up.
const GIVE_UP_UPDATES: u32 = 5;

/// Largest rise of the commanded amplitude per update, fraction of itself.
const GROWTH: f64 = 0.15;

impl AmplitudeLoop {
    /// For targets `amp_kn` about `mean_kn`; `command_limit_v` is the inner
    /// loop's valve limit, `load_limit_kn` the load limit (if any).
    pub(super) fn new(
        s: AmplitudeControl,
        amp_kn: f64,
        mean_kn: f64,
        command_limit_v: f64,
        load_limit_kn: Option<f64>,
    ) -> AmplitudeLoop {
        AmplitudeLoop {
            s,
            target_amp_kn: amp_kn,
            target_mean_kn: mean_kn,
            cmd_amp_kn: s.start_fraction * amp_kn,
            scale: s.start_fraction * amp_kn / amp_kn,
            cmd_mean_kn: mean_kn,
            command_limit_v,
            max_peak_kn: load_limit_kn.map_or(f64::INFINITY, |l| 0.95 * l),
            state: State::Adjusting,
            transient: true,
            in_band: 0,
            converged_at: None,
            max_abs_u_v: 0.0,
            max_peak_overshoot_kn: f64::NEG_INFINITY,
            last: None,
            last_gain: None,
            over_max: 0,
            ever_gave_up: false,
            last_r_kn: mean_kn,
            last_c_kn: mean_kn,
            blend: None,
        }
    }

    /// The settings.
    pub(super) fn settings(&self) -> &AmplitudeControl {
        &self.s
    }

    /// The present command as (A_c / A_t, M_c - M_t in kN).
    pub(super) fn command_ratio(&self) -> (f64, f64) {
        (
            self.cmd_amp_kn / self.target_amp_kn,
            self.cmd_mean_kn - self.target_mean_kn,
        )
    }

    /// True while adjusting with the last `settled_cycles` cycles in the band.
    pub(super) fn settled(&self) -> bool {
        self.state == State::Adjusting && self.in_band >= self.s.settled_cycles
    }

    /// New targets `amp_kn` about `mean_kn` (a block change, `exec::blocks`):
    /// the command starts at `ratio` times the new amplitude about the new
    /// mean plus `offset_kn`; the first cycle is a transient. A loop that
    /// gave up tries again (its reason was the old target); a frozen one
    /// stays frozen (the specimen is cracking) at the new command.
    pub(super) fn retarget(&mut self, amp_kn: f64, mean_kn: f64, ratio: f64, offset_kn: f64) {
        self.target_amp_kn = amp_kn;
        self.target_mean_kn = mean_kn;
        self.set_command_amplitude(
            (ratio * amp_kn).clamp(1e-3 * amp_kn, self.s.max_command_ratio * amp_kn),
        );
        self.cmd_mean_kn = mean_kn + offset_kn;
        self.in_band = 0;
        self.over_max = 0;
        self.last_gain = None;
        self.transient = true;
        if self.state == State::GaveUp {
            self.state = State::Adjusting;
        }
        self.blend = Some(Blend {
            from_r_kn: self.last_r_kn,
            from_c_kn: self.last_c_kn,
            to_r_kn: mean_kn + amp_kn,
            w: 0.0,
        });
    }

    /// The command's map of the target demand `r_kn`, kN.
    #[inline]
    fn map_kn(&self, r_kn: f64) -> f64 {
        self.cmd_mean_kn + self.scale * (r_kn - self.target_mean_kn)
    }

    /// Sets the commanded amplitude A_c, kN, and the map's scale A_c/A_t
    /// (set the target A_t first).
    fn set_command_amplitude(&mut self, amp_kn: f64) {
        self.cmd_amp_kn = amp_kn;
        self.scale = self.cmd_amp_kn / self.target_amp_kn;
    }

    /// The commanded demand for the target demand `r_kn` of this tick, kN:
    /// the map M_c + (A_c/A_t)(r - M_t), except on the way into the first
    /// peak after a block change (module doc, "Block changes"), where it
    /// runs from the last command to the new map's peak.
    #[inline]
    pub(super) fn command_kn(&mut self, r_kn: f64) -> f64 {
        let mut c = self.map_kn(r_kn);
        if let Some(b) = self.blend {
            let w = (r_kn - b.from_r_kn) / (b.to_r_kn - b.from_r_kn);
            if w.is_finite() && w >= b.w && w < 1.0 {
                let to_c = self.map_kn(b.to_r_kn);
                c = b.from_c_kn + w * (to_c - b.from_c_kn);
                self.blend = Some(Blend { w, ..b });
            } else {
                self.blend = None;
            }
        }
        self.last_r_kn = r_kn;
        self.last_c_kn = c;
        c
    }

    /// Every program tick: the valve command `u_v`.
    #[inline]
    pub(super) fn observe(&mut self, u_v: f64) {
        self.max_abs_u_v = self.max_abs_u_v.max(u_v.abs());
    }

    fn target_peak_kn(&self) -> f64 {
        self.target_mean_kn + self.target_amp_kn
    }

    fn target_valley_kn(&self) -> f64 {
        self.target_mean_kn - self.target_amp_kn
    }

    /// Whether the ramp is over: converged, given up or frozen (the stable
    /// cycle is sought only after it, `exec::stable`).
    pub(super) fn ramped(&self) -> bool {
        self.converged_at.is_some() || self.state != State::Adjusting
    }

    /// A cycle `row` closed at tick `k`, `t_s`; `reference_n_per_mm` is the
    /// stiffness reference of the stiffness-drop end (0 while unknown).
    pub(super) fn on_cycle(
        &mut self,
        row: &CycleRow,
        reference_n_per_mm: f64,
        k: u64,
        t_s: f64,
        log: &mut EventLog,
    ) {
        let saturated = self.max_abs_u_v >= 0.999 * self.command_limit_v;
        self.max_abs_u_v = 0.0;
        self.last = Some(*row);
        if row.cycle > 1 {
            self.max_peak_overshoot_kn = self
                .max_peak_overshoot_kn
                .max(row.peak_kn - self.target_peak_kn());
        }
        let transient = std::mem::replace(&mut self.transient, false);
        if self.state != State::Adjusting {
            self.guard(row, transient);
            return;
        }
        let drop = self.s.freeze_stiffness_drop_fraction;
        if self.converged_at.is_some()
            && reference_n_per_mm > 0.0
            && row.stiffness_n_per_mm < (1.0 - drop) * reference_n_per_mm
        {
            self.state = State::Frozen;
            let msg = format!(
                "amplitude control frozen at cycle {}: stiffness {:.0} N/mm is more than {:.0} % below the reference {:.0} N/mm; command held at amplitude {:.3} kN, mean {:.3} kN",
                row.cycle,
                row.stiffness_n_per_mm,
                drop * 100.0,
                reference_n_per_mm,
                self.cmd_amp_kn,
                self.cmd_mean_kn
            );
            log.note(k, t_s, EventKind::Amplitude, msg);
            return;
        }
        let tol_kn = self.s.tolerance_fraction * self.target_amp_kn;
        let err_kn = (row.peak_kn - self.target_peak_kn())
            .abs()
            .max((row.valley_kn - self.target_valley_kn()).abs());
        if err_kn <= tol_kn {
            self.in_band += 1;
            if self.in_band >= self.s.settled_cycles && self.converged_at.is_none() {
                self.converged_at = Some(row.cycle);
                let msg = format!(
                    "amplitude control converged at cycle {}: peak {:.3} kN, valley {:.3} kN (targets {:.3}, {:.3} kN, band ±{:.3} kN) with commanded amplitude {:.3} kN, mean {:.3} kN",
                    row.cycle,
                    row.peak_kn,
                    row.valley_kn,
                    self.target_peak_kn(),
                    self.target_valley_kn(),
                    tol_kn,
                    self.cmd_amp_kn,
                    self.cmd_mean_kn
                );
                log.note(k, t_s, EventKind::Amplitude, msg);
            }
        } else {
            self.in_band = 0;
        }
        if transient || row.cycle < 2 || err_kn <= 0.5 * tol_kn {
            return;
        }
        let amp_m = 0.5 * (row.peak_kn - row.valley_kn);
        if saturated && amp_m < self.target_amp_kn - tol_kn {
            let why = format!(
                "the valve command reached its limit ±{} V",
                self.command_limit_v
            );
            self.give_up(row, &why, k, t_s, log);
            return;
        }
        self.update(row, amp_m, k, t_s, log);
    }

    /// One update of the command from the settled cycle `row`.
    fn update(&mut self, row: &CycleRow, amp_m: f64, k: u64, t_s: f64, log: &mut EventLog) {
        let (at, g) = (self.target_amp_kn, self.s.gain);
        let ratio = amp_m / self.cmd_amp_kn;
        // The inner loop's gain over the next measured cycle: this one's
        // times its rise since the last update (at most GROWTH), when rising.
        let trend = self
            .last_gain
            .filter(|&p| p > 1e-3)
            .map_or(1.0, |p| (ratio / p).clamp(1.0, 1.0 + GROWTH));
        self.last_gain = Some(ratio);
        let needed = if ratio > 1e-3 {
            at / (ratio * trend)
        } else {
            f64::INFINITY
        };
        let max_amp = self.s.max_command_ratio * at;
        if needed > max_amp && self.cmd_amp_kn >= max_amp * (1.0 - 1e-9) {
            self.over_max += 1;
        } else {
            self.over_max = 0;
        }
        if self.over_max >= GIVE_UP_UPDATES {
            let why = format!(
                "it needs a commanded amplitude of {:.3} kN, more than max_command_ratio = {} times the target, over {GIVE_UP_UPDATES} updates",
                needed, self.s.max_command_ratio
            );
            self.give_up(row, &why, k, t_s, log);
            return;
        }
        // Up by at most GROWTH of the present command per update (the
        // inner loop's gain may still be rising: MCS adapts faster the
        // larger its error), down by the full Newton step once the peak
        // passes its target band (no lingering overshoot).
        let over = row.peak_kn > self.target_peak_kn() + self.s.tolerance_fraction * at;
        let step = if over {
            needed - self.cmd_amp_kn
        } else {
            (g * (needed - self.cmd_amp_kn)).min(GROWTH * self.cmd_amp_kn)
        };
        let mean_m = 0.5 * (row.peak_kn + row.valley_kn);
        let amp = (self.cmd_amp_kn + step).clamp(1e-3 * at, max_amp);
        let mean = self.cmd_mean_kn + g * (self.target_mean_kn - mean_m);
        if mean.abs() + amp > self.max_peak_kn {
            let why = format!(
                "the commanded peak {:.3} kN would pass 95 % of the load limit ({:.3} kN)",
                mean.abs() + amp,
                self.max_peak_kn
            );
            self.give_up(row, &why, k, t_s, log);
            return;
        }
        self.set_command_amplitude(amp);
        self.cmd_mean_kn = mean;
        self.transient = true;
    }

    /// Stopped (given up or frozen): the command is held, except that it
    /// comes down when a settled peak passes its target band (an adaptive
    /// inner loop's gain may still rise under a held command).
    fn guard(&mut self, row: &CycleRow, transient: bool) {
        let at = self.target_amp_kn;
        let over = row.peak_kn - self.target_peak_kn() > self.s.tolerance_fraction * at;
        let amp_m = 0.5 * (row.peak_kn - row.valley_kn);
        if over && !transient && amp_m > 0.0 {
            self.set_command_amplitude((self.cmd_amp_kn * at / amp_m).min(self.cmd_amp_kn));
            self.transient = true;
        }
    }

    /// Gives up: the command returns to the uncompensated demand (the
    /// targets themselves), which the inner loop alone would have run.
    fn give_up(&mut self, row: &CycleRow, why: &str, k: u64, t_s: f64, log: &mut EventLog) {
        self.state = State::GaveUp;
        self.ever_gave_up = true;
        self.set_command_amplitude(self.target_amp_kn);
        self.cmd_mean_kn = self.target_mean_kn;
        self.transient = true;
        let msg = format!(
            "amplitude control cannot reach the target at cycle {}: {why}; measured peak {:.3} kN, valley {:.3} kN (targets {:.3}, {:.3} kN); the command returns to the uncompensated demand (amplitude {:.3} kN, mean {:.3} kN)",
            row.cycle,
            row.peak_kn,
            row.valley_kn,
            self.target_peak_kn(),
            self.target_valley_kn(),
            self.cmd_amp_kn,
            self.cmd_mean_kn
        );
        log.note(k, t_s, EventKind::Amplitude, msg);
    }

    /// The results of the run (`amplitude_control_*`); the stable cycle is
    /// the last one closed. Errors are in percent of the target amplitude.
    pub(super) fn results(&self, out: &mut Vec<ResultValue>) {
        let r = ResultValue::of;
        let (at, mt) = (self.target_amp_kn, self.target_mean_kn);
        out.push(r(&res::AMPLITUDE_CONTROL_TARGET_PEAK, mt + at));
        out.push(r(&res::AMPLITUDE_CONTROL_TARGET_VALLEY, mt - at));
        out.push(r(
            &res::AMPLITUDE_CONTROL_COMMAND_AMPLITUDE,
            self.cmd_amp_kn,
        ));
        out.push(r(&res::AMPLITUDE_CONTROL_COMMAND_MEAN, self.cmd_mean_kn));
        let reached = self.converged_at.is_some();
        out.push(r(
            &res::AMPLITUDE_CONTROL_CONVERGED,
            f64::from(u8::from(reached)),
        ));
        if let Some(c) = self.converged_at {
            out.push(r(&res::AMPLITUDE_CONTROL_CYCLES_TO_CONVERGE, c as f64));
        }
        out.push(r(
            &res::AMPLITUDE_CONTROL_GAVE_UP,
            f64::from(u8::from(self.ever_gave_up)),
        ));
        out.push(r(
            &res::AMPLITUDE_CONTROL_FROZEN,
            f64::from(u8::from(self.state == State::Frozen)),
        ));
        if let Some(row) = self.last {
            let (a, m) = (
                0.5 * (row.peak_kn - row.valley_kn),
                0.5 * (row.peak_kn + row.valley_kn),
            );
            let pct = |e: f64| e / at * 100.0;
            out.push(r(&res::AMPLITUDE_CONTROL_STABLE_AMPLITUDE, a));
            out.push(r(&res::AMPLITUDE_CONTROL_STABLE_MEAN, m));
            out.push(r(
                &res::AMPLITUDE_CONTROL_STABLE_AMPLITUDE_ERROR,
                pct(a - at),
            ));
            out.push(r(&res::AMPLITUDE_CONTROL_STABLE_MEAN_ERROR, pct(m - mt)));
        }
        if self.max_peak_overshoot_kn.is_finite() {
            out.push(r(
                &res::AMPLITUDE_CONTROL_MAX_PEAK_OVERSHOOT,
                self.max_peak_overshoot_kn / (mt + at).abs() * 100.0,
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// fatigue-blocks' 5 kN to 3 kN change (R = 0.1) played as the
    /// program does: the rise from the 5 kN valley to the 3 kN peak, half in
    /// each block, with P+I's settled maps (ratios 1.205 and 1.143). The
    /// command never steps by more than the rise's own steepest tick, and
    /// reaches the new map's peak.
    #[test]
    fn the_command_is_continuous_across_a_retarget() {
        let s = AmplitudeControl::default();
        let (m5, m3) = (5.0 * 1.1 / 0.9, 3.0 * 1.1 / 0.9);
        let mut a = AmplitudeLoop::new(s, 5.0, m5, 10.0, None);
        a.retarget(5.0, m5, 1.205, 0.06);
        let (v5, p3) = (m5 - 5.0, m3 + 3.0);
        let rise = |s: f64| v5 + (p3 - v5) * 0.5 * (1.0 - (std::f64::consts::PI * s).cos());
        // 50 ticks for the half cycle at 10 Hz and 1 kHz.
        let mut last = a.command_kn(rise(0.0));
        let mut steepest = 0.0f64;
        let mut largest = 0.0f64;
        for i in 1..=50 {
            if i == 25 {
                a.retarget(3.0, m3, 1.143, 0.0);
            }
            let c = a.command_kn(rise(f64::from(i) / 50.0));
            let step = (c - last).abs();
            if i < 25 {
                steepest = steepest.max(step);
            }
            largest = largest.max(step);
            last = c;
        }
        assert!(largest <= 1.25 * steepest, "{largest} vs {steepest}");
        assert!((last - (m3 + 1.143 * 3.0)).abs() < 1e-9, "{last}");
        // The next ticks fall from the peak on the plain map.
        let c = a.command_kn(p3 - 0.1);
        assert!((c - (m3 + 1.143 * (3.0 - 0.1))).abs() < 1e-9, "{c}");
    }
}
