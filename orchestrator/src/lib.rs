//! The ARSOn orchestrator: it plays the fire world and the sensor, advances the event clock,
//! scores the search, and drives the agents through an engine.
//!
//! - [`config`]: raw options, validation, the resolved [`config::RunConfig`].
//! - [`world`]: fires and the common-random-number sensor.
//! - [`prior_map`]: per-cell maps of fire probability read from text (issue 19, under way).
//! - [`clock`]: exact travel times.
//! - [`faults`]: which UAVs are lost when, and their restarts.
//! - [`engine`]: the one event loop of a run, over any [`engine::Fleet`]; [`engine::inproc`] hosts
//!   every agent in this process; `engine::ipc` (feature `process`, on by default) each in its
//!   own `arson-agent` process, over `arson-transport`.
//! - [`ipc_limits`]: the multi-process engine's limits, read by the validation and the engine.
//! - [`scoring`]: per-run records and experiment statistics.
//! - [`experiment`]: Monte Carlo runs in parallel.
//!
//! The tables, figures and reports made from runs are `arson-lab`'s; the command line is
//! `arson-cli`'s. Everything but the engines' process and transport handling is pure: no I/O, no
//! wall clock.

pub mod bound;
pub mod clock;
pub mod config;
pub mod engine;
pub mod experiment;
pub mod faults;
pub mod input;
pub mod ipc_limits;
pub mod output;
pub mod prior_map;
pub mod scoring;
pub mod world;
