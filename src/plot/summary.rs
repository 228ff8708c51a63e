//! The numbers a figure draws, computed from the stored record the way the
//! executive computed the stored results, so that a figure and `show`
//! agree: the cumulative ISE over the same ticks (the program, not the
//! grip set-up or a limit action; load and strain control, not position
//! control; in strain control against the load-equivalent extensometer
//! volts of `exec::modes`), and the per-cycle rows of the `cycles` table.

use crate::record::{CycleRow, Event, EventKind, Sample};
use crate::specimen::Specimen;
use crate::store::StoredTest;

/// A stored test with the parts of its record a figure draws.
#[derive(Debug, Clone, Copy)]
pub struct FigureRecord<'a> {
    /// The test as stored.
    pub test: &'a StoredTest,
    /// Its samples (per tick, or one per cycle for long cyclic tests).
    pub samples: &'a [Sample],
    /// Its events.
    pub events: &'a [Event],
    /// Its cycle rows (empty for ramps).
    pub cycles: &'a [CycleRow],
}

/// The control mode a `mode` event switches to (`"load -> strain control ..."`).
fn switched_to(e: &Event) -> Option<&str> {
    let rest = e.detail.split_once("-> ")?.1;
    rest.split_whitespace().next()
}

impl FigureRecord<'_> {
    /// Whether every tick was kept (otherwise one sample per cycle).
    pub fn per_tick(&self) -> bool {
        self.samples.len() as u64 == self.test.ticks && self.samples.len() > 1
    }

    /// The control interval, s (the recorded controller's, else the samples').
    pub fn interval_s(&self) -> f64 {
        self.test
            .controller_json
            .get("interval_s")
            .and_then(|v| v.as_f64())
            .unwrap_or(match self.samples {
                [a, b, ..] => b.t_s - a.t_s,
                _ => 0.0,
            })
    }

    /// The cumulative ISE of x_m - y, (t s, V^2 s). Per-tick records: over
    /// the ticks the stored `ise_v2s` covers, ending at its value. Per-cycle
    /// records: the cycle rows' ISE summed at each cycle's end (the stored
    /// value adds the part cycle the test ended in).
    pub fn ise_curve(&self) -> Vec<(f64, f64)> {
        if !self.per_tick() {
            let mut acc = 0.0;
            return self
                .cycles
                .iter()
                .map(|c| {
                    acc += c.ise_v2s;
                    (c.t_end_s, acc)
                })
                .collect();
        }
        let d = self.interval_s();
        let start = self
            .events
            .iter()
            .find(|e| e.kind == EventKind::Setup && e.detail.contains("program starts"))
            .map_or(0, |e| e.tick);
        let end = self
            .events
            .iter()
            .filter(|e| e.tick >= start)
            .find(|e| {
                matches!(
                    e.kind,
                    EventKind::Action
                        | EventKind::Check
                        | EventKind::Interrupt
                        | EventKind::Fracture
                )
            })
            .map_or(u64::MAX, |e| e.tick);
        let y_loop = self.loop_measured_v();
        let mut sum = 0.0;
        let mut out = Vec::with_capacity(self.samples.len());
        for (s, y_v) in self.samples.iter().zip(y_loop) {
            if s.tick >= start && s.tick <= end && y_v.is_finite() {
                let e = s.model_v - y_v;
                sum += e * e;
            }
            out.push((s.t_s, sum * d));
        }
        out
    }

    /// The control mode each sample was taken in (`"load"`, `"strain"`,
    /// `"position"`), from the test's `mode` events; a test starts in load
    /// control.
    pub fn sample_modes(&self) -> Vec<&str> {
        let mut modes = self
            .events
            .iter()
            .filter(|e| e.kind == EventKind::Mode)
            .peekable();
        let mut mode = "load";
        self.samples
            .iter()
            .map(|s| {
                while let Some(e) = modes.next_if(|e| e.tick <= s.tick) {
                    mode = switched_to(e).unwrap_or(mode);
                }
                mode
            })
            .collect()
    }

    /// Loop units per unit of strain of the strain loop (`exec::modes`:
    /// the extensometer's strain times E S0 over the frame's load unit,
    /// load-equivalent units); NaN when the stored specimen cannot be read.
    pub fn strain_equivalent_v(&self) -> f64 {
        let unit_kn = self.scales().load_unit_kn;
        serde_json::from_value::<Specimen>(self.test.specimen_json.clone())
            .map(|s| s.modulus_gpa * s.area_mm2() / unit_kn)
            .unwrap_or(f64::NAN)
    }

    /// The channels of the frame the test ran on.
    pub fn scales(&self) -> crate::frame::Scales {
        self.test.scales()
    }

    /// Each sample's measured value y in the active loop's units, the
    /// units of its `demand_v` and `model_v`: the load over the frame's
    /// load unit in load control (load volts on esh-thesis),
    /// load-equivalent units in strain control, NaN in position control
    /// (whose error the ISE and the tracking-error limit leave out).
    pub fn loop_measured_v(&self) -> Vec<f64> {
        let k = self.strain_equivalent_v();
        let unit_kn = self.scales().load_unit_kn;
        self.sample_modes()
            .into_iter()
            .zip(self.samples)
            .map(|(mode, s)| match mode {
                "load" => s.load_kn / unit_kn,
                "strain" => k * s.strain,
                _ => f64::NAN,
            })
            .collect()
    }

    /// The cycle stiffness reference: the largest finite stiffness of the
    /// first 10 cycle rows (as the executive's), N/mm.
    pub fn cycle_stiffness_reference_n_per_mm(&self) -> Option<f64> {
        self.cycles
            .iter()
            .take(10)
            .map(|c| c.stiffness_n_per_mm)
            .filter(|k| k.is_finite())
            .reduce(f64::max)
    }
}
