//! servotest's integration tests, one binary with a module per topic
//! (ripgrep's layout): the thesis numbers (`core`, `independent`), MCS at
//! every load (`mcs`), the executive on a scripted rig (`executive`), the
//! command line end to end (`cli`, `campaign`, `figures`, `analyze`, `exports`,
//! `analysis_sim`, `golden`; `reproduction` regenerates the tables of
//! docs/reproduction.md), the record (`store`, `recorder`, `kill`),
//! safety (`safety`), the hardware link (`link`), the live view (`live`),
//! identification and tuning (`identify`), fatigue's amplitude control
//! (`fatigue`), rainflow counting (`rainflow`), block and spectrum loading
//! with the Miner sum (`blocks`), the actuator rig and its
//! controllers against the digest's equations (`actuator`),
//! the central PostgreSQL store (`central`, against a real server),
//! and hostile input (`hostile`, `fuzz`). `common` holds the command
//! helper and the counting allocator.

mod common;

mod actuator;
mod analysis_sim;
mod analyze;
mod blocks;
mod campaign;
mod central;
mod cli;
mod cli_rules;
mod concurrency;
mod core;
mod executive;
mod exports;
mod fatigue;
mod figures;
mod frame_store;
mod frames;
mod fuzz;
mod golden;
mod headers;
mod hostile;
mod identify;
mod independent;
mod integrity;
mod kill;
mod link;
mod link_v2;
mod live;
mod locations;
mod matrix;
mod mcs;
mod outputs;
mod program;
mod rainflow;
mod recorder;
mod reduce;
mod reproduction;
mod safety;
mod signals;
mod sn;
mod stdout;
mod store;
mod tensile;
mod verdict;
