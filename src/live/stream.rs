//! The Rerun side of the live view: opens the recording stream (file and/or
//! viewer), sends the blueprint and the static styling, runs the logger
//! thread that turns channel samples and cycle rows into column batches,
//! and logs the metadata, the cycle rows the channel dropped and the results.

use std::net::{TcpStream, ToSocketAddrs};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use rerun::blueprint::{
    Blueprint, Horizontal, Spatial2DView, Tabs, TextDocumentView, TimePanel, TimeSeriesView,
    Vertical,
};
use rerun::external::re_uri::{ProxyUri, RedapUri};
use rerun::sink::{FileSink, GrpcSink, LogSink};
use rerun::{
    Color, LineStrips2D, Points2D, Radius, RecordingStream, RecordingStreamBuilder, Scalars,
    SeriesLines, TextDocument, TimeColumn, Transform3D,
};

use super::{LiveConfig, LivePlan};
use crate::record::{CycleRow, Sample, TestHeader};
use crate::store::StoredTest;

/// Rows per column batch sent by the logger thread.
const BATCH_ROWS: usize = 1024;
/// The logger sends what it has at least this often (wall time).
const FLUSH_EVERY: Duration = Duration::from_millis(100);
/// The stress-strain curve is re-logged at most this often (wall time).
const CURVE_EVERY: Duration = Duration::from_millis(500);
/// Points kept in the stress-strain curve (older points are thinned).
const CURVE_POINTS: usize = 2000;
/// How long `--live` waits for a TCP answer from the viewer.
const PROBE_TIMEOUT: Duration = Duration::from_millis(500);
/// Longest wait for the viewer to take the last data at the end.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(10);

/// Which tests an entity applies to.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Shown {
    /// Every test.
    Always,
    /// MCS tests (the gains).
    Mcs,
    /// Order-2 MCS tests (K2).
    McsOrder2,
    /// Cyclic tests (the per-cycle figures).
    Cyclic,
}

/// One entity of the view: path, series name, colour, and which tests show it.
#[derive(Debug, Clone, Copy)]
struct Entity {
    path: &'static str,
    name: &'static str,
    rgb: [u8; 3],
    shown: Shown,
}

const fn entity(path: &'static str, name: &'static str, rgb: [u8; 3], shown: Shown) -> Entity {
    Entity {
        path,
        name,
        rgb,
        shown,
    }
}

/// A per-tick signal: its entity and how it is read off a sample whose
/// loop signals are in units of the given kN ([`LivePlan::load_unit_kn`]).
#[derive(Debug, Clone, Copy)]
struct Signal {
    entity: Entity,
    value: fn(&Sample, f64) -> f64,
}

/// The per-tick signals.
const SIGNALS: [Signal; 10] = [
    Signal {
        entity: entity(
            "signals/demand_kn",
            "demand r (kN)",
            [140, 140, 140],
            Shown::Always,
        ),
        value: |s, u| s.demand_v * u,
    },
    Signal {
        entity: entity(
            "signals/model_kn",
            "reference model x_m (kN)",
            [255, 127, 14],
            Shown::Always,
        ),
        value: |s, u| s.model_v * u,
    },
    Signal {
        entity: entity(
            "signals/load_kn",
            "load y (kN)",
            [31, 119, 180],
            Shown::Always,
        ),
        value: |s, _| s.load_kn,
    },
    Signal {
        entity: entity(
            "signals/stroke_mm",
            "stroke (mm)",
            [44, 160, 44],
            Shown::Always,
        ),
        value: |s, _| s.stroke_mm,
    },
    Signal {
        entity: entity(
            "signals/strain",
            "strain (m/m)",
            [148, 103, 189],
            Shown::Always,
        ),
        value: |s, _| s.strain,
    },
    Signal {
        entity: entity(
            "command/u_v",
            "valve command u (V)",
            [44, 160, 44],
            Shown::Always,
        ),
        value: |s, _| s.command_v,
    },
    Signal {
        entity: entity(
            "error/tracking_v",
            "tracking error x_m - y (load loop units; V on esh-thesis)",
            [214, 39, 40],
            Shown::Always,
        ),
        value: |s, u| s.model_v - s.load_kn / u,
    },
    Signal {
        entity: entity(
            "gains/K",
            "K (feedback, order 1: 1)",
            [148, 103, 189],
            Shown::Mcs,
        ),
        value: |s, _| s.gain_k1,
    },
    Signal {
        entity: entity("gains/K2_s", "K2 (s)", [227, 119, 194], Shown::McsOrder2),
        value: |s, _| s.gain_k2,
    },
    Signal {
        entity: entity(
            "gains/K_r",
            "K_r (feedforward, 1)",
            [140, 86, 75],
            Shown::Mcs,
        ),
        value: |s, _| s.gain_kr,
    },
];

/// What the control loop hands the logger thread (both `Copy`: sending
/// one allocates nothing).
#[derive(Debug, Clone, Copy)]
pub(super) enum Msg {
    /// One tick's sample.
    Sample(Sample),
    /// A cycle's row, when the cycle closes.
    Cycle(CycleRow),
}

/// The per-cycle entities, in the order of [`cycle_values`].
const CYCLES: [Entity; 6] = [
    entity(
        "cycles/peak_kn",
        "measured peak (kN)",
        [31, 119, 180],
        Shown::Cyclic,
    ),
    entity(
        "cycles/valley_kn",
        "measured valley (kN)",
        [148, 103, 189],
        Shown::Cyclic,
    ),
    entity(
        "cycles/stiffness_n_per_mm",
        "cycle stiffness (N/mm)",
        [31, 119, 180],
        Shown::Cyclic,
    ),
    entity(
        "cycles/peak_error_kn",
        "peak error (kN)",
        [214, 39, 40],
        Shown::Cyclic,
    ),
    entity(
        "cycles/valley_error_kn",
        "valley error (kN)",
        [255, 127, 14],
        Shown::Cyclic,
    ),
    entity(
        "cycles/amplitude_kn",
        "load amplitude (kN)",
        [44, 160, 44],
        Shown::Cyclic,
    ),
];

/// A cycle row's values, in the order of [`CYCLES`].
fn cycle_values(c: &CycleRow) -> [f64; 6] {
    [
        c.peak_kn,
        c.valley_kn,
        c.stiffness_n_per_mm,
        c.peak_error_kn(),
        c.valley_error_kn(),
        c.amplitude_kn(),
    ]
}

/// Whether an entity shown for `shown` applies to this test.
fn wanted(shown: Shown, plan: &LivePlan) -> bool {
    match shown {
        Shown::Always => true,
        Shown::Mcs => plan.mcs_order.is_some(),
        Shown::McsOrder2 => plan.mcs_order == Some(2),
        Shown::Cyclic => plan.freq_hz.is_some(),
    }
}

/// What the logger thread reports at the end.
#[derive(Debug, Default)]
pub(super) struct WorkerReport {
    pub(super) warnings: Vec<String>,
    /// The cycle numbers logged live, ascending.
    pub(super) cycles_logged: Vec<u64>,
}

/// What the sink handed to (or dropped before) the logger thread.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Counts {
    pub(super) rows: u64,
    pub(super) rows_dropped: u64,
    pub(super) cycles: u64,
    pub(super) cycles_dropped: u64,
}

fn warn(warnings: &mut Vec<String>, w: String) {
    crate::error::say(format_args!("servotest: warning: {w}"));
    warnings.push(w);
}

/// Opens the recording stream `cfg` asks for, or `None` when nothing is left
/// to write (only an unreachable viewer was asked for).
pub(super) fn open(
    cfg: &LiveConfig,
    name: &str,
    plan: &LivePlan,
    warnings: &mut Vec<String>,
) -> Result<Option<RecordingStream>, String> {
    let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
    if let Some(url) = &cfg.url {
        let uri = parse_url(url)?;
        match probe(&uri) {
            Ok(()) => sinks.push(Box::new(GrpcSink::new(uri))),
            Err(e) => warn(
                warnings,
                format!(
                    "no Rerun viewer answers at {url} ({e}); the test goes on without the live view \
                     (start one with `rerun --port PORT`, see docs/reference/live-view.md)"
                ),
            ),
        }
    }
    if let Some(path) = &cfg.rrd {
        let sink =
            FileSink::new(path.clone()).map_err(|e| format!("--rrd {}: {e}", path.display()))?;
        sinks.push(Box::new(sink));
    }
    if sinks.is_empty() {
        return Ok(None);
    }
    let rec = RecordingStreamBuilder::new("servotest")
        .recording_name(name)
        .with_blueprint(blueprint(plan))
        .set_sinks(sinks)
        .map_err(|e| format!("live view: {e}"))?;
    rec.set_log_tick_enabled(false);
    rec.set_log_time_enabled(false);
    log_styling(&rec, plan);
    Ok(Some(rec))
}

/// Parses `rerun+http://HOST:PORT/proxy`.
pub fn parse_url(url: &str) -> Result<ProxyUri, String> {
    match url.parse::<RedapUri>() {
        Ok(RedapUri::Proxy(uri)) => Ok(uri),
        Ok(_) => Err(format!(
            "--live {url}: not a viewer URL; use rerun+http://HOST:PORT/proxy"
        )),
        Err(e) => Err(format!(
            "--live {url}: {e}; use rerun+http://HOST:PORT/proxy"
        )),
    }
}

/// A TCP connect to the viewer's port, so that a missing viewer is noticed
/// at once instead of by a stalled stream.
fn probe(uri: &ProxyUri) -> Result<(), String> {
    let host = format!("{}:{}", uri.origin.format_host(), uri.origin.port);
    let addrs = host.to_socket_addrs().map_err(|e| e.to_string())?;
    let mut last = String::from("no address");
    for a in addrs {
        match TcpStream::connect_timeout(&a, PROBE_TIMEOUT) {
            Ok(_) => return Ok(()),
            Err(e) => last = e.to_string(),
        }
    }
    Err(last)
}

/// The viewer layout: load against x_m and demand, command, error on the
/// left; gains, stress-strain and a tab of the rest on the right.
fn blueprint(plan: &LivePlan) -> Blueprint {
    let left = Vertical::new([
        TimeSeriesView::new("Load y, model x_m, demand r (kN)")
            .with_origin("/signals")
            .with_contents([
                "/signals/demand_kn",
                "/signals/model_kn",
                "/signals/load_kn",
            ])
            .into(),
        TimeSeriesView::new("Valve command u (V)")
            .with_origin("/command")
            .into(),
        TimeSeriesView::new("Tracking error x_m - y (V)")
            .with_origin("/error")
            .into(),
    ])
    .with_row_shares([2.0, 1.0, 1.0]);
    let mut right = Vec::new();
    if plan.mcs_order.is_some() {
        right.push(
            TimeSeriesView::new("MCS gains K, K_r")
                .with_origin("/gains")
                .into(),
        );
    }
    right.push(
        Spatial2DView::new("Stress-strain (x: strain %, y: stress MPa)")
            .with_origin("/stress_strain")
            .into(),
    );
    let mut tabs = Vec::new();
    if plan.freq_hz.is_some() {
        tabs.push(
            TimeSeriesView::new("Per cycle: peak and valley (kN; timeline `cycle`)")
                .with_origin("/cycles")
                .with_contents(["/cycles/peak_kn", "/cycles/valley_kn"])
                .into(),
        );
        tabs.push(
            TimeSeriesView::new("Per cycle: stiffness (N/mm)")
                .with_origin("/cycles")
                .with_contents(["/cycles/stiffness_n_per_mm"])
                .into(),
        );
        tabs.push(
            TimeSeriesView::new("Per cycle: amplitude errors (kN)")
                .with_origin("/cycles")
                .with_contents([
                    "/cycles/peak_error_kn",
                    "/cycles/valley_error_kn",
                    "/cycles/amplitude_kn",
                ])
                .into(),
        );
    }
    tabs.push(
        TimeSeriesView::new("Stroke (mm)")
            .with_origin("/signals")
            .with_contents(["/signals/stroke_mm"])
            .into(),
    );
    tabs.push(
        TimeSeriesView::new("Strain (m/m)")
            .with_origin("/signals")
            .with_contents(["/signals/strain"])
            .into(),
    );
    tabs.push(
        TextDocumentView::new("Test")
            .with_origin("/meta")
            .with_contents(["/meta"])
            .into(),
    );
    tabs.push(
        TextDocumentView::new("Live view")
            .with_origin("/meta/live")
            .into(),
    );
    right.push(Tabs::new(tabs).into());
    Blueprint::new(Horizontal::new([left.into(), Vertical::new(right).into()]))
        .with_time_panel(TimePanel::new().with_timeline("time"))
}

/// Static series names and colours, and the stress-strain display transform.
fn log_styling(rec: &RecordingStream, plan: &LivePlan) {
    for e in SIGNALS.iter().map(|s| &s.entity).chain(CYCLES.iter()) {
        if !wanted(e.shown, plan) {
            continue;
        }
        let [r, g, b] = e.rgb;
        let _ = rec.log_static(
            e.path,
            &SeriesLines::new()
                .with_names([e.name])
                .with_colors([Color::from_rgb(r, g, b)]),
        );
    }
    // Data stay in strain % and MPa (hover shows them); the view stretches x
    // so that the elastic line runs at 45 degrees and flips y to point up.
    let sx = (plan.modulus_mpa / 100.0).max(1.0) as f32;
    // (On each entity, not on the view's origin: the origin's own transform
    // is the view's frame and is not applied.)
    for path in ["stress_strain/curve", "stress_strain/now"] {
        let _ = rec.log_static(path, &Transform3D::from_scale([sx, -1.0, 1.0]));
    }
}

/// Logs the test's identity (static `meta` and `meta/live`).
pub(super) fn log_meta_start(
    rec: &RecordingStream,
    record_id: i64,
    h: &TestHeader,
    plan: &LivePlan,
) {
    let md = format!(
        "# servotest record {record_id}\n\n\
         | key | value |\n|---|---|\n\
         | record id | {record_id} |\n\
         | specimen | {} |\n\
         | procedure | {} |\n\
         | controller | {} |\n\
         | rig | {} |\n\
         | seed | {} |\n\
         | interval | {} s |\n\
         | status | running |\n",
        h.specimen, h.procedure, h.controller, h.rig, h.seed, plan.interval_s
    );
    let _ = rec.log_static("meta", &TextDocument::from_markdown(md));
    let _ = rec.log_static(
        "meta/live",
        &TextDocument::from_markdown(format!(
            "# Live view\n\n{}\n\nThe loop never waits for the viewer: samples the logger cannot take \
             at once are dropped and counted here at the end of the test.\n",
            plan.decimation_note()
        )),
    );
}

/// Column batch of the signals.
struct Batch {
    tick: Vec<i64>,
    time: Vec<f64>,
    cols: [Vec<f64>; 10],
}

impl Batch {
    fn new() -> Batch {
        Batch {
            tick: Vec::with_capacity(BATCH_ROWS),
            time: Vec::with_capacity(BATCH_ROWS),
            cols: std::array::from_fn(|_| Vec::with_capacity(BATCH_ROWS)),
        }
    }
    fn push(&mut self, s: &Sample, load_unit_kn: f64) {
        self.tick.push(s.tick as i64);
        self.time.push(s.t_s);
        for (c, sig) in self.cols.iter_mut().zip(&SIGNALS) {
            c.push((sig.value)(s, load_unit_kn));
        }
    }
    fn len(&self) -> usize {
        self.tick.len()
    }
    fn send(&mut self, rec: &RecordingStream, plan: &LivePlan, errors: &mut u64) {
        if self.tick.is_empty() {
            return;
        }
        for (i, sig) in SIGNALS.iter().enumerate() {
            if !wanted(sig.entity.shown, plan) {
                continue;
            }
            let path = sig.entity.path;
            let sent = Scalars::new(self.cols[i].iter().copied())
                .columns_of_unit_batches()
                .map_err(|e| e.to_string())
                .and_then(|cols| {
                    rec.send_columns(
                        path,
                        [
                            TimeColumn::new_sequence("tick", self.tick.iter().copied()),
                            TimeColumn::new_duration_secs("time", self.time.iter().copied()),
                        ],
                        cols,
                    )
                    .map_err(|e| e.to_string())
                });
            if sent.is_err() {
                *errors += 1;
            }
        }
        self.tick.clear();
        self.time.clear();
        for c in &mut self.cols {
            c.clear();
        }
    }
}

/// Column batch of the per-cycle rows, on the `cycle`, `tick` and `time`
/// timelines.
struct CycleBatch {
    cycle: Vec<i64>,
    tick: Vec<i64>,
    time: Vec<f64>,
    cols: [Vec<f64>; 6],
}

impl CycleBatch {
    fn new() -> CycleBatch {
        CycleBatch {
            cycle: Vec::with_capacity(BATCH_ROWS),
            tick: Vec::with_capacity(BATCH_ROWS),
            time: Vec::with_capacity(BATCH_ROWS),
            cols: std::array::from_fn(|_| Vec::with_capacity(BATCH_ROWS)),
        }
    }
    fn push(&mut self, c: &CycleRow, interval_s: f64) {
        self.cycle.push(c.cycle as i64);
        self.tick.push((c.t_end_s / interval_s).round() as i64);
        self.time.push(c.t_end_s);
        for (col, v) in self.cols.iter_mut().zip(cycle_values(c)) {
            col.push(v);
        }
    }
    fn len(&self) -> usize {
        self.cycle.len()
    }
    fn send(&mut self, rec: &RecordingStream, errors: &mut u64) {
        if self.cycle.is_empty() {
            return;
        }
        for (e, col) in CYCLES.iter().zip(&self.cols) {
            let sent = Scalars::new(col.iter().copied())
                .columns_of_unit_batches()
                .map_err(|e| e.to_string())
                .and_then(|cols| {
                    rec.send_columns(
                        e.path,
                        [
                            TimeColumn::new_sequence("cycle", self.cycle.iter().copied()),
                            TimeColumn::new_sequence("tick", self.tick.iter().copied()),
                            TimeColumn::new_duration_secs("time", self.time.iter().copied()),
                        ],
                        cols,
                    )
                    .map_err(|e| e.to_string())
                });
            if sent.is_err() {
                *errors += 1;
            }
        }
        self.cycle.clear();
        self.tick.clear();
        self.time.clear();
        for c in &mut self.cols {
            c.clear();
        }
    }
}

/// The stress-strain curve, thinned to at most [`CURVE_POINTS`] points.
struct Curve {
    pts: Vec<[f32; 2]>,
    every: u64,
    n: u64,
    last: Option<(i64, f64, [f32; 2])>,
    dirty: bool,
}

impl Curve {
    fn push(&mut self, s: &Sample, area_mm2: f64) {
        let p = [
            (s.strain * 100.0) as f32,
            (s.load_kn * 1e3 / area_mm2) as f32,
        ];
        self.last = Some((s.tick as i64, s.t_s, p));
        self.dirty = true;
        if self.n.is_multiple_of(self.every) {
            if self.pts.len() >= CURVE_POINTS {
                let mut i = 0;
                self.pts.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
                self.every *= 2;
            }
            self.pts.push(p);
        }
        self.n += 1;
    }
    fn send(&mut self, rec: &RecordingStream, errors: &mut u64) {
        let Some((tick, t, p)) = self.last else {
            return;
        };
        if !self.dirty {
            return;
        }
        self.dirty = false;
        rec.set_time_sequence("tick", tick);
        rec.set_duration_secs("time", t);
        let mut strip = self.pts.clone();
        if strip.last() != Some(&p) {
            strip.push(p);
        }
        let a = rec.log(
            "stress_strain/curve",
            &LineStrips2D::new([strip])
                .with_colors([Color::from_rgb(31, 119, 180)])
                .with_radii([Radius::new_ui_points(1.0)]),
        );
        let b = rec.log(
            "stress_strain/now",
            &Points2D::new([p])
                .with_colors([Color::from_rgb(214, 39, 40)])
                .with_radii([Radius::new_ui_points(4.0)]),
        );
        if a.is_err() || b.is_err() {
            *errors += 1;
        }
    }
}

/// The logger thread: drains the channel into column batches until the
/// sender is dropped, then sends what is left. Batches go out when full or
/// at least every [`FLUSH_EVERY`], so a closed cycle reaches the viewer
/// within about 0.1 s, while the test runs.
pub(super) fn worker(rx: Receiver<Msg>, rec: RecordingStream, plan: LivePlan) -> WorkerReport {
    let mut batch = Batch::new();
    let mut cycle_batch = CycleBatch::new();
    let mut cycles_logged = Vec::new();
    let mut curve = Curve {
        pts: Vec::with_capacity(CURVE_POINTS + 1),
        every: 1,
        n: 0,
        last: None,
        dirty: false,
    };
    let mut errors = 0u64;
    let mut last_send = Instant::now();
    let mut last_curve = Instant::now();
    loop {
        let msg = rx.recv_timeout(FLUSH_EVERY);
        let end = matches!(msg, Err(RecvTimeoutError::Disconnected));
        match msg {
            Ok(Msg::Sample(s)) => {
                batch.push(&s, plan.load_unit_kn);
                curve.push(&s, plan.area_mm2);
            }
            Ok(Msg::Cycle(c)) => {
                cycle_batch.push(&c, plan.interval_s);
                cycles_logged.push(c.cycle);
            }
            Err(_) => {}
        }
        let full = batch.len() >= BATCH_ROWS || cycle_batch.len() >= BATCH_ROWS;
        if end || full || last_send.elapsed() >= FLUSH_EVERY {
            batch.send(&rec, &plan, &mut errors);
            cycle_batch.send(&rec, &mut errors);
            last_send = Instant::now();
        }
        if end || last_curve.elapsed() >= CURVE_EVERY {
            curve.send(&rec, &mut errors);
            last_curve = Instant::now();
        }
        if end {
            break;
        }
    }
    let mut report = WorkerReport {
        warnings: Vec::new(),
        cycles_logged,
    };
    if errors > 0 {
        warn(
            &mut report.warnings,
            format!("live view: {errors} batch(es) could not be logged"),
        );
    }
    report
}

/// Logs the cycle rows the live stream did not deliver (the channel was
/// full when they closed), the final status, results and drop counts.
pub(super) fn log_end(
    rec: &RecordingStream,
    stored: &StoredTest,
    cycles: &[CycleRow],
    plan: &LivePlan,
    report: &WorkerReport,
    counts: &Counts,
) {
    let mut late = CycleBatch::new();
    for c in cycles.iter().filter(|c| {
        (c.cycle.max(1) - 1).is_multiple_of(plan.cycle_stride)
            && report.cycles_logged.binary_search(&c.cycle).is_err()
    }) {
        late.push(c, plan.interval_s);
    }
    let late_rows = late.len();
    late.send(rec, &mut 0);
    let mut md = format!(
        "# servotest record {id}\n\n\
         | key | value |\n|---|---|\n\
         | record id | {id} |\n\
         | specimen | {} |\n\
         | procedure | {} |\n\
         | controller | {} |\n\
         | rig | {} |\n\
         | seed | {} |\n\
         | interval | {} s |\n\
         | status | {} |\n\
         | reason | {} |\n\
         | ticks | {} |\n\
         | duration | {} s |\n\n\
         ## Results\n\n| name | value | unit |\n|---|---|---|\n",
        stored.specimen,
        stored.procedure,
        stored.controller,
        stored.rig,
        stored.seed,
        plan.interval_s,
        stored.status.as_str(),
        stored.reason,
        stored.ticks,
        stored.duration_s,
        id = stored.id,
    );
    for r in &stored.results {
        md.push_str(&format!("| {} | {} | {} |\n", r.name, r.value, r.unit));
    }
    let _ = rec.log_static("meta", &TextDocument::from_markdown(md));
    let _ = rec.log_static(
        "meta/live",
        &TextDocument::from_markdown(format!(
            "# Live view\n\n{}\n\nRows logged: {}. Rows dropped (logger behind, channel of {} samples full): {}.\n\
             Per-cycle rows (peak, valley, stiffness, amplitude errors; timeline `cycle`) are logged live as each cycle \
             closes, one every {} cycles: {} of the test's {} cycles logged live, {} dropped by the full channel and \
             logged at the end ({late_rows}).\n",
            plan.decimation_note(),
            counts.rows,
            super::CHANNEL_CAPACITY,
            counts.rows_dropped,
            plan.cycle_stride,
            counts.cycles,
            cycles.len(),
            counts.cycles_dropped,
        )),
    );
}

/// Flushes and closes the stream; the `.rrd` footer is written before this returns.
pub(super) fn close(rec: RecordingStream) -> Result<(), String> {
    let flushed = rec.flush_with_timeout(CLOSE_TIMEOUT);
    rec.finalize_deferred_sinks();
    drop(rec);
    flushed.map_err(|e| format!("live view: the viewer did not take all data: {e}"))
}
