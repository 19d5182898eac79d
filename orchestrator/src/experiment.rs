//! An experiment: `runs` independent Monte Carlo runs of one configuration.
//!
//! Run `i` is a pure function of the configuration and `keys::run_seed(seed, i)`. The in-process
//! engine spreads runs over all cores and collects them in run order, so the result does not
//! depend on the thread count; the multi-process engine runs them one after the other on one
//! fleet of agent processes. Both give identical `runs`.

use rayon::prelude::*;
use serde::Serialize;

use crate::config::{RunConfig, Transport};
use crate::engine::inproc::{InprocError, InprocFleet};
use crate::engine::ipc::{IpcError, IpcFleet, IpcOptions};
use crate::engine::{TraceEvent, run_one, run_one_traced};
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
    /// The multi-process engine failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Runs the experiment on the engine `cfg.transport` names (`ipc` uses `ipc_options`).
pub fn run_experiment(
    cfg: &RunConfig,
    ipc_options: &IpcOptions,
) -> Result<ExperimentResult, ExperimentError> {
    let runs = match cfg.transport {
        Transport::Inproc => run_inproc(cfg)?,
        Transport::Ipc => run_ipc(cfg, ipc_options)?,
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

/// Every run of `cfg` on one fleet of agent processes, in run order.
pub fn run_ipc(cfg: &RunConfig, options: &IpcOptions) -> Result<Vec<RunRecord>, IpcError> {
    let mut fleet = IpcFleet::start(cfg, options.clone())?;
    (0..cfg.runs)
        .map(|run| run_one(cfg, &mut fleet, run))
        .collect()
}

/// Runs the experiment one run after the other, handing every event to `trace` (for
/// `arson run --trace`). The records are those of [`run_experiment`].
pub fn run_experiment_traced(
    cfg: &RunConfig,
    ipc_options: &IpcOptions,
    trace: &mut dyn FnMut(TraceEvent),
) -> Result<ExperimentResult, ExperimentError> {
    let mut runs = Vec::with_capacity(cfg.runs as usize);
    match cfg.transport {
        Transport::Inproc => {
            let mut fleet = InprocFleet::new(cfg);
            for run in 0..cfg.runs {
                runs.push(run_one_traced(cfg, &mut fleet, run, Some(&mut *trace))?);
            }
        }
        Transport::Ipc => {
            let mut fleet = IpcFleet::start(cfg, ipc_options.clone())?;
            for run in 0..cfg.runs {
                runs.push(run_one_traced(cfg, &mut fleet, run, Some(&mut *trace))?);
            }
        }
    }
    let summary = summarize(&runs);
    Ok(ExperimentResult {
        config: cfg.clone(),
        runs,
        summary,
    })
}
