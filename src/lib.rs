//! # servotest
//!
//! A test executive for servohydraulic materials-testing machines, built
//! from a PhD thesis on reduced-order Minimal Control Synthesis (MCS) of
//! electrohydraulic servos (docs/reference/thesis.md). One module per
//! concept, each listed below with what it owns; docs/architecture.md has
//! every file and the path of a sample from rig to record.
//!
//! Each module is a façade: its files are private and it re-exports what a
//! user of the library needs, so `cargo build` reports anything unused as
//! dead code. The one public submodule is [`rig::protocol`], the wire format
//! a front end implements (its constants would collide at `rig` level). The
//! command line is the binary (`src/main.rs`, `src/cli/`), a user of this
//! library like any other.
#![warn(missing_docs)]
// `!(x > 0.0)` is used on purpose: it also rejects NaN, which `x <= 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod control;
pub mod error;
pub mod exec;
pub mod fastmath;
pub mod frame;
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
pub mod settings;
pub mod specimen;
pub mod store;
pub mod tune;
