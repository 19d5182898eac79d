//! An experiment: `runs` independent Monte Carlo runs of one configuration.
//!
//! Run `i` is a pure function of the configuration and `keys::run_seed(seed, i)`. The in-process
//! engine spreads runs over all cores and collects them in run order, so the result does not
//! depend on the thread count; the multi-process engine runs them one after the other on one
//! fleet of agent processes. Both give identical `runs`.

#[cfg(feature = "process")]
use arson_transport::zenoh_link::{Refusals, refused_links};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde::Serialize;

use crate::config::RunConfig;
#[cfg(feature = "process")]
use crate::config::Transport;
use crate::engine::incident::Incident;
use crate::engine::inproc::{InprocError, InprocFleet};
#[cfg(feature = "process")]
use crate::engine::ipc::flight::run_in_flight;
#[cfg(feature = "process")]
use crate::engine::ipc::{IpcError, IpcFleet, IpcOptions};
use crate::engine::run_one;
#[cfg(feature = "process")]
use crate::engine::{TraceEvent, run_one_traced};
#[cfg(feature = "process")]
use crate::scoring::summarize;
use crate::scoring::{RunRecord, Summary};

/// Everything an experiment produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExperimentResult {
    /// The effective configuration.
    pub config: RunConfig,
    /// One record per run, in run order.
    pub runs: Vec<RunRecord>,
    /// Statistics over the runs.
    pub summary: Summary,
    /// Agents that hung or crashed (ipc only; none in the JSON when there were none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub incidents: Vec<RunIncident>,
    /// Why the experiment ended before its last run, if it did (`runs` holds the runs that
    /// finished before it; not in the JSON when every run finished).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped: Option<Stopped>,
    /// Under `--transport zenoh`: the connections the orchestrator refused because they did
    /// not hold the experiment's secret (not in the JSON under other transports, or when the
    /// process counts no refusals: see [`arson_transport::zenoh_link::refusal_layer`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strangers: Option<Strangers>,
}

/// Connections refused during an experiment over Zenoh.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Strangers {
    /// How many TLS handshakes the orchestrator's listener refused.
    pub refused: u64,
    /// Zenoh's reasons, distinct (the first few of the process).
    pub reasons: Vec<String>,
}

#[cfg(feature = "process")]
/// Counts what the Zenoh listener refuses from its creation to [`StrangerCount::finish`].
struct StrangerCount(Option<Refusals>);

#[cfg(feature = "process")]
impl StrangerCount {
    fn start(cfg: &RunConfig) -> Self {
        Self(if cfg.transport == Transport::Zenoh {
            let counted = refused_links();
            if counted.is_none() {
                tracing::warn!(
                    "refused connections are not counted: this process installs no refusal layer"
                );
            }
            counted
        } else {
            None
        })
    }

    fn finish(self) -> Option<Strangers> {
        let before = self.0?;
        let now = refused_links()?;
        Some(Strangers {
            refused: now.count - before.count,
            reasons: now
                .reasons
                .into_iter()
                .filter(|r| !before.reasons.contains(r))
                .collect(),
        })
    }
}

/// An [`Incident`] of one run.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct RunIncident {
    /// The run (0-based).
    pub run: u64,
    /// What happened.
    #[serde(flatten)]
    pub incident: Incident,
}

/// Why an experiment ended before its last run.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Stopped {
    /// The run that did not finish (0-based): every run before it did.
    pub run: u64,
    /// Ended by Ctrl-C or SIGTERM (else by an error).
    pub interrupted: bool,
    /// What happened, in words.
    pub reason: String,
}

#[cfg(feature = "process")]
impl ExperimentResult {
    fn new(
        cfg: &RunConfig,
        runs: Vec<RunRecord>,
        incidents: Vec<RunIncident>,
        stopped: Option<Stopped>,
        strangers: Option<Strangers>,
    ) -> Self {
        let summary = summarize(&runs);
        ExperimentResult {
            config: cfg.clone(),
            runs,
            summary,
            incidents,
            stopped,
            strangers,
        }
    }
}

#[cfg(feature = "process")]
/// What [`run_ipc`] ran: the finished runs, the incidents, and why it stopped early if it did.
pub type IpcRuns = (Vec<RunRecord>, Vec<RunIncident>, Option<Stopped>);

#[cfg(feature = "process")]
/// Runs `run` for each run index on `fleet` in order, until one fails, or `side_failure` says
/// why what is written beside the results failed during it: that run and the reason become
/// [`Stopped`].
fn runs_in_order(
    cfg: &RunConfig,
    fleet: &mut IpcFleet,
    runs: Range<u64>,
    on_run: OnRun<'_>,
    run: &mut dyn FnMut(&RunConfig, &mut IpcFleet, u64) -> Result<RunRecord, IpcError>,
    side_failure: &dyn Fn() -> Option<String>,
) -> IpcRuns {
    let mut records = Vec::with_capacity(runs.end.saturating_sub(runs.start) as usize);
    let mut incidents = Vec::new();
    let mut stopped = None;
    for index in runs {
        let outcome = run(cfg, fleet, index);
        incidents.extend(
            fleet
                .take_incidents()
                .into_iter()
                .map(|incident| RunIncident {
                    run: index,
                    incident,
                }),
        );
        let stop = match outcome {
            Ok(record) => match side_failure() {
                None => {
                    records.push(record);
                    on_run();
                    continue;
                }
                Some(reason) => Stopped {
                    run: index,
                    interrupted: false,
                    reason,
                },
            },
            Err(e) => Stopped {
                run: index,
                interrupted: matches!(e, IpcError::Interrupted),
                reason: e.to_string(),
            },
        };
        stopped = Some(stop);
        break;
    }
    (records, incidents, stopped)
}

/// Why an experiment failed.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The in-process engine failed (a bug).
    #[error(transparent)]
    Inproc(#[from] InprocError),
    /// The multi-process engine failed.
    #[cfg(feature = "process")]
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// Called once for every run that finishes (from any worker thread, in no particular order):
/// what a progress bar counts. [`NO_PROGRESS`] does nothing.
pub type OnRun<'a> = &'a (dyn Fn() + Sync);

/// An [`OnRun`] that does nothing.
pub const NO_PROGRESS: OnRun<'static> = &|| {};

#[cfg(feature = "process")]
/// Runs the experiment on the engine `cfg.transport` names (`ipc` uses `ipc_options`), calling
/// `on_run` as each run finishes.
pub fn run_experiment(
    cfg: &RunConfig,
    ipc_options: &IpcOptions,
    on_run: OnRun<'_>,
) -> Result<ExperimentResult, ExperimentError> {
    let count = StrangerCount::start(cfg);
    let (runs, incidents, stopped) = match cfg.transport {
        Transport::Inproc => {
            let (runs, stopped) = run_inproc_interruptible(cfg, on_run)?;
            (runs, Vec::new(), stopped)
        }
        Transport::Ipc | Transport::Zenoh => run_ipc(cfg, ipc_options, on_run)?,
    };
    Ok(ExperimentResult::new(
        cfg,
        runs,
        incidents,
        stopped,
        count.finish(),
    ))
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Stops the experiment under way in this process (Ctrl-C in a program that goes on after
/// it, ARSOn's Python package): the in-process engine starts no more runs, the multi-process
/// engine stops as on Ctrl-C; the result keeps the runs finished before the first one that
/// did not, and says it was interrupted. Until [`clear_interrupt`], every experiment stops
/// at once.
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
    #[cfg(feature = "process")]
    crate::engine::ipc::interrupt();
}

/// Lets experiments run again after [`interrupt`].
pub fn clear_interrupt() {
    INTERRUPTED.store(false, Ordering::SeqCst);
    #[cfg(feature = "process")]
    crate::engine::ipc::clear_interrupt();
}

/// Every run of `cfg` on the in-process engine, in parallel, calling `on_run` as each run
/// finishes and starting no more runs once [`interrupt`] is called: the runs before the first
/// one not finished, and the stop.
pub fn run_inproc_interruptible(
    cfg: &RunConfig,
    on_run: OnRun<'_>,
) -> Result<(Vec<RunRecord>, Option<Stopped>), InprocError> {
    run_inproc_runs(cfg, 0..cfg.runs, on_run)
}

/// Runs `runs` of `cfg` (numbers of the experiment's runs: run `i` has the seed it has in the
/// whole experiment, so the runs of one machine split into ranges give the same records) on the
/// in-process engine, as [`run_inproc_interruptible`].
pub fn run_inproc_runs(
    cfg: &RunConfig,
    runs: Range<u64>,
    on_run: OnRun<'_>,
) -> Result<(Vec<RunRecord>, Option<Stopped>), InprocError> {
    let first = runs.start;
    let outcomes = runs
        .into_par_iter()
        .map_init(
            || InprocFleet::new(cfg),
            |fleet, run| {
                if INTERRUPTED.load(Ordering::Relaxed) {
                    return Ok(None);
                }
                let record = run_one(cfg, fleet, run)?;
                on_run();
                Ok(Some(record))
            },
        )
        .collect::<Result<Vec<Option<RunRecord>>, InprocError>>()?;
    let finished = outcomes.iter().take_while(|o| o.is_some()).count();
    let stopped = (finished < outcomes.len()).then(|| Stopped {
        run: first + finished as u64,
        interrupted: true,
        reason: "interrupted".to_string(),
    });
    Ok((outcomes.into_iter().map_while(|o| o).collect(), stopped))
}

/// Every run of `cfg` on the in-process engine, in parallel (never interrupted).
pub fn run_inproc(cfg: &RunConfig) -> Result<Vec<RunRecord>, InprocError> {
    (0..cfg.runs)
        .into_par_iter()
        .map_init(
            || InprocFleet::new(cfg),
            |fleet, run| run_one(cfg, fleet, run),
        )
        .collect()
}

#[cfg(feature = "process")]
/// Every run of `cfg` on one fleet of agent processes, in run order. An error once the fleet
/// has started ends the runs there: the finished ones are kept, with the reason. `on_run` is
/// called as each run finishes.
pub fn run_ipc(
    cfg: &RunConfig,
    options: &IpcOptions,
    on_run: OnRun<'_>,
) -> Result<IpcRuns, IpcError> {
    run_ipc_runs(cfg, options, 0..cfg.runs, on_run)
}

#[cfg(feature = "process")]
/// Runs `runs` of `cfg` (numbers of the experiment's runs, as [`run_inproc_runs`]) on one
/// fleet of agent processes, as [`run_ipc`].
pub fn run_ipc_runs(
    cfg: &RunConfig,
    options: &IpcOptions,
    runs: Range<u64>,
    on_run: OnRun<'_>,
) -> Result<IpcRuns, IpcError> {
    let mut fleet = IpcFleet::start(cfg, options.clone())?;
    if cfg.in_flight <= 1 {
        return Ok(runs_in_order(
            cfg,
            &mut fleet,
            runs,
            on_run,
            &mut |cfg, fleet, run| run_one(cfg, fleet, run),
            &|| None,
        ));
    }
    let count = runs.end.saturating_sub(runs.start);
    let (outcomes, incidents) = run_in_flight(cfg, fleet, runs, on_run);
    let mut records = Vec::with_capacity(count as usize);
    let mut stopped = None;
    for (run, outcome) in outcomes {
        match outcome {
            Ok(record) => records.push(record),
            Err(e) => {
                stopped = Some(Stopped {
                    run,
                    interrupted: matches!(e, IpcError::Interrupted),
                    reason: e.to_string(),
                });
                break;
            }
        }
    }
    let incidents = incidents
        .into_iter()
        .map(|(run, incident)| RunIncident { run, incident })
        .collect();
    Ok((records, incidents, stopped))
}

#[cfg(feature = "process")]
/// Runs the experiment one run after the other, handing every event to `trace` (for
/// `arson run --trace`). The records are those of [`run_experiment`]. When `trace` cannot take
/// an event (it says why: a full disk), it is given no more, and the experiment stops after
/// the run under way: the runs before it, whose traces are whole, are kept, and [`Stopped`]
/// names that run and the reason.
pub fn run_experiment_traced(
    cfg: &RunConfig,
    ipc_options: &IpcOptions,
    on_run: OnRun<'_>,
    trace: &mut dyn FnMut(TraceEvent) -> Result<(), String>,
) -> Result<ExperimentResult, ExperimentError> {
    let count = StrangerCount::start(cfg);
    let failure = std::cell::RefCell::new(None::<String>);
    let mut sink = |event: TraceEvent| {
        if failure.borrow().is_none()
            && let Err(why) = trace(event)
        {
            *failure.borrow_mut() = Some(format!("the trace could not be written: {why}"));
        }
    };
    let side_failure = || failure.borrow().clone();
    let (runs, incidents, stopped) = match cfg.transport {
        Transport::Inproc => {
            let mut fleet = InprocFleet::new(cfg);
            let mut runs = Vec::with_capacity(cfg.runs as usize);
            let mut stopped = None;
            for run in 0..cfg.runs {
                let record = run_one_traced(cfg, &mut fleet, run, Some(&mut sink))?;
                if let Some(reason) = side_failure() {
                    stopped = Some(Stopped {
                        run,
                        interrupted: false,
                        reason,
                    });
                    break;
                }
                runs.push(record);
                on_run();
            }
            (runs, Vec::new(), stopped)
        }
        Transport::Ipc | Transport::Zenoh => {
            let mut fleet = IpcFleet::start(cfg, ipc_options.clone())?;
            runs_in_order(
                cfg,
                &mut fleet,
                0..cfg.runs,
                on_run,
                &mut |cfg, fleet, run| run_one_traced(cfg, fleet, run, Some(&mut sink)),
                &side_failure,
            )
        }
    };
    Ok(ExperimentResult::new(
        cfg,
        runs,
        incidents,
        stopped,
        count.finish(),
    ))
}
