//! An experiment: `runs` independent Monte Carlo runs of one configuration, spread over all
//! cores. Run `i` is a pure function of the configuration and `keys::run_seed(seed, i)`, and the
//! records are collected in run order, so the result does not depend on the thread count.

use rayon::prelude::*;
use serde::Serialize;

use crate::config::{RunConfig, Transport};
use crate::engine::inproc::{InprocError, InprocFleet};
use crate::engine::run_one;
use crate::scoring::{RunRecord, Summary, summarize};

/// Everything an experiment produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExperimentResult {
    /// The effective configuration.
    pub config: RunConfig,
    /// One record per run, in run order.
    pub runs: Vec<RunRecord>,
    /// Statistics over the runs.
    pub summary: Summary,
}

/// Why an experiment failed.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The in-process engine failed (a bug).
    #[error(transparent)]
    Inproc(#[from] InprocError),
}

/// Runs the experiment on the engine `cfg.transport` names.
pub fn run_experiment(cfg: &RunConfig) -> Result<ExperimentResult, ExperimentError> {
    let runs = match cfg.transport {
        Transport::Inproc => run_inproc(cfg)?,
    };
    let summary = summarize(&runs);
    Ok(ExperimentResult {
        config: cfg.clone(),
        runs,
        summary,
    })
}

/// Every run of `cfg` on the in-process engine, in parallel.
pub fn run_inproc(cfg: &RunConfig) -> Result<Vec<RunRecord>, InprocError> {
    (0..cfg.runs)
        .into_par_iter()
        .map_init(
            || InprocFleet::new(cfg),
            |fleet, run| run_one(cfg, fleet, run),
        )
        .collect()
}
