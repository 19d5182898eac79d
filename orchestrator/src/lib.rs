//! The ARSOn orchestrator: it plays the fire world and the sensor, advances the event clock,
//! scores the search, and drives the agents through an engine.
//!
//! - [`config`]: raw options, validation, the resolved [`config::RunConfig`].
//! - [`world`]: fires and the common-random-number sensor.
//! - [`clock`]: exact travel times.
//! - [`faults`]: which UAVs are lost when, and their restarts.
//! - [`engine`]: the one event loop of a run, over any [`engine::Fleet`]; [`engine::inproc`] hosts
//!   every agent in this process.
//! - [`scoring`]: per-run records and experiment statistics.
//! - [`experiment`]: Monte Carlo runs in parallel.
//! - [`figures`]: boxplots and mean plots of a sweep (SVG).
//! - [`sweep`]: sweeps over axes of configurations, their output folder, shards and merges.
//! - [`report`], [`cli`]: what `arson` prints and how it is called.
//!
//! Everything but `cli` and `report` is pure: no I/O, no wall clock.

pub mod cli;
pub mod cli_coverage;
mod cli_sweep;
pub mod clock;
pub mod config;
pub mod coverage;
pub mod coverage_plots;
pub mod engine;
pub mod experiment;
pub mod faults;
pub mod figures;
pub mod report;
pub mod scoring;
pub mod sweep;
pub mod world;
