//! # servotest
//!
//! A test executive for servohydraulic materials-testing machines, built
//! from a PhD thesis on reduced-order Minimal Control Synthesis (MCS) of
//! electrohydraulic servos (see `docs/reference/thesis.md`).
//!
//! Modules, one per concept:
//! * [`rig`]: the machine behind one interface (identified linear plant, nonlinear physical model).
//! * [`control`]: MCS (orders 1 and 2) and P+I controllers.
//! * [`specimen`]: specimen definitions, stiffness and the constitutive law.
//! * [`procedure`]: procedure definitions, waveforms, limits and end criteria.
//! * [`exec`]: the executive: the loop that runs one test and its stages.
//! * [`session`]: one test from request to stored record (prepares, runs the executive, finishes); campaigns.
//! * [`analysis`]: results computed from a record (tracking error, ...).
//! * [`identify`]: the swept-sine identification of the machine and its output-error fit.
//! * [`tune`]: P+I gains designed from an identified model (thesis 6.11.1).
//! * [`reduce`]: model reduction of transfer functions by the methods of thesis ch. 3 (tables 3.3-3.6).
//! * [`record`]: the test-record types every output shares, and the sink they go to.
//! * [`results`]: the declared results: name, unit, group, source, flags, rounding, checks.
//! * [`linalg`]: the Lyapunov equation and the ZOH, shared by controllers and rig models.
//! * [`store`]: the SQLite test record and the background recorder.
//! * [`plot`]: PNG and SVG figures (plotters).
//! * [`report`]: the HTML reports of a test and of a series, and the S-N campaign's fit inputs.
//! * [`live`]: the live view while a test runs (Rerun stream and recording, progress bar).
//! * [`locate`]: where files are: the definition search path and the default database.
//!
//! Each module is a façade: its files are private and it re-exports what a
//! user of the library needs, so `cargo build` reports anything unused as
//! dead code. The one public submodule is [`rig::protocol`], the wire format
//! a front end implements (its constants would collide at `rig` level).
//!
//! The command line is the binary (`src/main.rs`, `src/cli/`), a user of this library like any other.
#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose: it also rejects NaN, which `x <= 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod control;
pub mod error;
pub mod exec;
pub mod identify;
pub mod linalg;
pub mod live;
pub mod locate;
pub mod output;
pub mod plot;
pub mod procedure;
pub mod record;
pub mod reduce;
pub mod report;
pub mod results;
pub mod rig;
pub mod session;
pub mod specimen;
pub mod store;
pub mod tune;
