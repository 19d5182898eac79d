//! The engine stepped from outside: one run of the in-process engine whose decisions are taken
//! by the caller, one turn at a time (a program learning a policy, ARSOn's Python
//! environments).
//!
//! It is the event loop of every engine ([`super::drive_run`]) over agents in this process, as
//! [`super::inproc`]; only the policy's choice is left out. At each turn the loop stops where
//! the UAV's policy would be asked: the UAV has sampled its cell and applied every message the
//! channel delivered to it by then ([`Agent::arrive`]). The caller looks at it
//! ([`Stepped::agent`], [`Agent::context`]), may ask any registered policy what it would choose
//! ([`Stepped::suggest`]), and gives the route ([`Stepped::choose`]); the loop then goes on to
//! the next turn, in the loop's event order (the model's: time, ties by UAV id). A turn chosen as a
//! policy would choose gives that policy's run, run for run.
//!
//! The run's future is polled by hand with a no-op waker: it is pending exactly while a turn
//! waits for its choice.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::collections::VecDeque;
use std::future::Future;
use std::pin::Pin;
use std::rc::Rc;
use std::task::{Context, Poll, Waker};

use arson_agents::agent::{ArrivalError, Turn};
use arson_agents::policy::{DynPolicy, Policy, RunInfo};
use arson_agents::{Agent, Outbox};
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart};
use arson_protocol::rejection::KINDS;

use super::inproc::{InprocError, InprocFleet};
use super::{Fleet, Outcome, Resume, drive_run};
use crate::config::RunConfig;
use crate::scoring::RunRecord;

/// Why a call on a stepped run was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// No run was started ([`Stepped::start`]).
    #[error("no run has been started: reset the environment first")]
    NotStarted,
    /// The run is over: nothing waits for a choice.
    #[error("the run is over: reset the environment for the next one")]
    Over,
    /// The route given cannot be flown.
    #[error("UAV {uav}: {source}")]
    Choice {
        /// The UAV whose turn it is.
        uav: u32,
        /// Why.
        source: ArrivalError,
    },
    /// The engine failed: a bug, never the caller's input.
    #[error(transparent)]
    Engine(#[from] InprocError),
}

/// A turn: the UAV whose decision waits for its route, and the time of the decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Due {
    /// The UAV.
    pub uav: u32,
    /// Simulation time of its decision, seconds.
    pub t_s: f64,
}

/// What the loop and the caller share between two polls.
#[derive(Debug)]
struct Shared {
    fleet: InprocFleet,
    due: Option<Due>,
    /// Set by [`Stepped::choose`], taken by the waiting turn.
    chosen: bool,
    /// Per UAV: the cells its last completed decision confirmed, in order.
    confirmed: Vec<Vec<u32>>,
}

/// The fleet of a stepped run: the in-process fleet, whose turns wait for the caller's
/// choice instead of asking the UAVs' policies.
struct SteppedFleet {
    shared: Rc<RefCell<Shared>>,
}

/// Pending until the caller has chosen.
struct Chosen<'a>(&'a RefCell<Shared>);

impl Future for Chosen<'_> {
    type Output = ();

    fn poll(self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<()> {
        let mut s = self.0.borrow_mut();
        if std::mem::take(&mut s.chosen) {
            Poll::Ready(())
        } else {
            Poll::Pending
        }
    }
}

impl Fleet for SteppedFleet {
    type Error = InprocError;

    fn begin_run(&mut self, start: &RunStart) -> Result<(), InprocError> {
        let mut s = self.shared.borrow_mut();
        s.confirmed.iter_mut().for_each(Vec::clear);
        s.fleet.begin_run(start)
    }

    fn broadcast(&mut self, msg: &PeerMessage) -> Result<(), InprocError> {
        self.shared.borrow_mut().fleet.broadcast(msg)
    }

    fn dispatch(
        &mut self,
        uav: u32,
        obs: &Observation,
        expected: u64,
    ) -> Result<Outcome, InprocError> {
        self.shared.borrow_mut().fleet.dispatch(uav, obs, expected)
    }

    async fn collect(&mut self, uav: u32, out: &mut Outbox) -> Result<Outcome, InprocError> {
        let turn = {
            let mut s = self.shared.borrow_mut();
            let (obs, expected) = s
                .fleet
                .take_dispatched(uav)
                .ok_or(InprocError::NotDispatched { uav })?;
            let agent = s
                .fleet
                .agent_mut(uav)
                .ok_or(InprocError::NotDispatched { uav })?;
            let turn = agent
                .arrive(&obs, Some(expected))
                .map_err(|source| decide_error(uav, source))?;
            if turn == Turn::Asks {
                s.due = Some(Due { uav, t_s: obs.t_s });
            }
            turn
        };
        if turn == Turn::Asks {
            Chosen(&self.shared).await;
        }
        let mut s = self.shared.borrow_mut();
        s.due = None;
        let agent = s
            .fleet
            .agent_mut(uav)
            .ok_or(InprocError::NotDispatched { uav })?;
        let outbox = agent
            .complete()
            .map_err(|source| decide_error(uav, source))?;
        out.clone_from(outbox);
        let confirmed = &mut s.confirmed[uav as usize];
        confirmed.clear();
        confirmed.extend(out.confirmations.iter().map(|c| c.cell));
        Ok(Outcome::Done)
    }

    fn kill(&mut self, uav: u32) -> Result<(), InprocError> {
        self.shared.borrow_mut().fleet.kill(uav)
    }

    fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), InprocError> {
        self.shared
            .borrow_mut()
            .fleet
            .peer_lost(lost, first_invalid_seq)
    }

    /// In-process a restart completes at once (as [`InprocFleet`]'s).
    async fn restart(&mut self, _uav: u32, _resume: &Resume) -> Result<Outcome, InprocError> {
        Ok(Outcome::Done)
    }

    fn peer_back(&mut self, uav: u32, incarnation: u32) -> Result<(), InprocError> {
        self.shared.borrow_mut().fleet.peer_back(uav, incarnation)
    }

    fn incarnation(&self, uav: u32) -> u32 {
        self.shared.borrow().fleet.incarnation(uav)
    }

    fn take_lost(&mut self) -> Vec<u32> {
        self.shared.borrow_mut().fleet.take_lost()
    }

    fn take_rejected(&mut self) -> [u64; KINDS] {
        self.shared.borrow_mut().fleet.take_rejected()
    }

    fn batches(&self) -> bool {
        false
    }
}

fn decide_error(uav: u32, source: ArrivalError) -> InprocError {
    match source {
        ArrivalError::Undelivered { due, expected } => InprocError::Channel { uav, due, expected },
        source => InprocError::Decide { uav, source },
    }
}

type RunFuture = Pin<Box<dyn Future<Output = Result<RunRecord, InprocError>>>>;

/// One world of an experiment, stepped turn by turn (see the module's documentation).
pub struct Stepped {
    cfg: Rc<RunConfig>,
    shared: Rc<RefCell<Shared>>,
    future: Option<RunFuture>,
    record: Option<RunRecord>,
    run: u64,
    run_seed: u64,
    fires: Vec<u32>,
    /// The policies [`Stepped::suggest`] asked, per `(UAV, name)`, each started on this run.
    advisers: BTreeMap<(u32, &'static str), Box<dyn DynPolicy>>,
}

impl std::fmt::Debug for Stepped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stepped")
            .field("run", &self.run)
            .field("due", &self.due())
            .field("over", &self.record.is_some())
            .finish_non_exhaustive()
    }
}

impl Stepped {
    /// The experiment `cfg`, no run started. With more than one UAV its agents keep future
    /// evidence estimates, so that every policy can be asked ([`Stepped::suggest`]); alone, a
    /// UAV hears no plans and its policies read the belief (as in `arson run`, where one UAV's
    /// future evidence estimate is its belief).
    pub fn new(cfg: RunConfig) -> Self {
        let id = cfg.experiment_id();
        let m = cfg.agents as usize;
        let agents = (0..cfg.agents)
            .map(|u| {
                let config = cfg.agent_config(u, id);
                if m > 1 {
                    Agent::keeping_fee(config)
                } else {
                    Agent::new(config)
                }
            })
            .collect();
        Self {
            shared: Rc::new(RefCell::new(Shared {
                fleet: InprocFleet::of_agents(agents),
                due: None,
                chosen: false,
                confirmed: vec![Vec::new(); m],
            })),
            cfg: Rc::new(cfg),
            future: None,
            record: None,
            run: 0,
            run_seed: 0,
            fires: Vec::new(),
            advisers: BTreeMap::new(),
        }
    }

    /// The experiment.
    pub fn config(&self) -> &RunConfig {
        &self.cfg
    }

    /// Starts run number `run` of the experiment (its seed is the one `arson run` gives run
    /// `run`), dropping the run under way, and goes to its first turn.
    pub fn start(&mut self, run: u64) -> Result<(), StepError> {
        self.future = None;
        self.record = None;
        self.advisers.clear();
        {
            let mut s = self.shared.borrow_mut();
            s.due = None;
            s.chosen = false;
            s.fleet.forget_dispatched();
        }
        self.run = run;
        self.run_seed = arson_protocol::keys::run_seed(self.cfg.seed, run);
        self.fires = self.cfg.draw_world(self.run_seed).fires().to_vec();
        let cfg = Rc::clone(&self.cfg);
        let mut fleet = SteppedFleet {
            shared: Rc::clone(&self.shared),
        };
        self.future = Some(Box::pin(async move {
            drive_run(&cfg, &mut fleet, run, None).await
        }));
        self.advance()
    }

    /// Polls the run to its next turn or its end.
    fn advance(&mut self) -> Result<(), StepError> {
        let Some(future) = self.future.as_mut() else {
            return Err(StepError::NotStarted);
        };
        let mut context = Context::from_waker(Waker::noop());
        match future.as_mut().poll(&mut context) {
            Poll::Pending => Ok(()),
            Poll::Ready(record) => {
                self.future = None;
                self.record = Some(record?);
                Ok(())
            }
        }
    }

    /// The run under way (or the last one).
    pub fn run(&self) -> u64 {
        self.run
    }

    /// Its seed.
    pub fn run_seed(&self) -> u64 {
        self.run_seed
    }

    /// Its fire cells, in the order the world drew them.
    pub fn fires(&self) -> &[u32] {
        &self.fires
    }

    /// The turn waiting for its route; `None` before a run and once it is over.
    pub fn due(&self) -> Option<Due> {
        self.shared.borrow().due
    }

    /// The run's record, once it is over.
    pub fn record(&self) -> Option<&RunRecord> {
        self.record.as_ref()
    }

    /// UAV `uav`'s agent: its belief, position and what a policy is shown
    /// ([`Agent::context`]); during its turn, as its policy would find them. `None` for a UAV
    /// not of the experiment.
    pub fn agent(&self, uav: u32) -> Option<std::cell::Ref<'_, Agent>> {
        std::cell::Ref::filter_map(self.shared.borrow(), |s| s.fleet.agents().get(uav as usize))
            .ok()
    }

    /// Reads what the UAV whose turn it is will read of its belief when it samples `cell`
    /// ([`arson_agents::belief::Belief::warm`]), so that a caller stepping many runs in turn
    /// can have their memory fetched together. Changes nothing.
    pub fn warm(&self, cell: u32) -> f64 {
        let s = self.shared.borrow();
        s.due
            .and_then(|due| s.fleet.agents().get(due.uav as usize))
            .map_or(0.0, |agent| agent.belief().warm(cell))
    }

    /// The cells UAV `uav`'s last completed decision confirmed, in order.
    pub fn confirmed(&self, uav: u32) -> Vec<u32> {
        self.shared
            .borrow()
            .confirmed
            .get(uav as usize)
            .cloned()
            .unwrap_or_default()
    }

    /// The route `policy` would choose for the UAV whose turn it is, the next waypoint first
    /// (never empty: to loiter is to stay). Each UAV has its own copy of each policy asked,
    /// started on this run; asked at every turn of its UAV, it chooses as it does in `arson
    /// run`.
    pub fn suggest(&mut self, policy: Policy) -> Result<Vec<u32>, StepError> {
        let due = self.due().ok_or(if self.record.is_some() {
            StepError::Over
        } else {
            StepError::NotStarted
        })?;
        let s = self.shared.borrow();
        let agent = &s.fleet.agents()[due.uav as usize];
        let run_seed = self.run_seed;
        let fires = if policy.needs_fires() {
            &self.fires[..]
        } else {
            &[]
        };
        let adviser = self
            .advisers
            .entry((due.uav, policy.name()))
            .or_insert_with(|| {
                let mut p = policy.make(&agent.config().policy_params());
                p.start_run(&RunInfo { run_seed, fires });
                p
            });
        let mut route: VecDeque<u32> = agent.route().clone();
        adviser.decide(&agent.context(), &mut route);
        if route.is_empty() {
            route.push_back(agent.position());
        }
        Ok(route.into())
    }

    /// Gives the UAV whose turn it is `route` (the next waypoint first; empty: loiter where it
    /// is) and goes on to the next turn or the end of the run.
    pub fn choose(&mut self, route: &[u32]) -> Result<(), StepError> {
        let due = self.due().ok_or(if self.record.is_some() {
            StepError::Over
        } else {
            StepError::NotStarted
        })?;
        {
            let mut s = self.shared.borrow_mut();
            s.fleet
                .agent_mut(due.uav)
                .ok_or(StepError::NotStarted)?
                .choose(route)
                .map_err(|source| StepError::Choice {
                    uav: due.uav,
                    source,
                })?;
            s.chosen = true;
        }
        self.advance()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{RawConfig, validate};
    use crate::engine::inproc::InprocFleet;
    use crate::engine::run_one;
    use arson_agents::policy::registry;

    fn config(policy: &str, agents: i64, latency: Option<f64>) -> RunConfig {
        let raw = RawConfig {
            policy: Some(policy.into()),
            agents: Some(agents),
            grid: Some("8x6".into()),
            runs: Some(12),
            seed: Some(5),
            latency_s: latency,
            ..RawConfig::default()
        };
        validate(&raw).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Steps every turn with `policy`'s suggestion: the same record as the engine's.
    fn stepped_as_engine(name: &str, agents: i64, latency: Option<f64>) {
        let cfg = config(name, agents, latency);
        let policy = registry::find(name).unwrap_or_else(|| panic!("{name}"));
        let mut fleet = InprocFleet::new(&cfg);
        let mut stepped = Stepped::new(cfg.clone());
        for run in 0..cfg.runs {
            let want = run_one(&cfg, &mut fleet, run).unwrap_or_else(|e| panic!("{e}"));
            stepped.start(run).unwrap_or_else(|e| panic!("{e}"));
            let mut turns = 0;
            while stepped.due().is_some() {
                let route = stepped.suggest(policy).unwrap_or_else(|e| panic!("{e}"));
                stepped.choose(&route).unwrap_or_else(|e| panic!("{e}"));
                turns += 1;
            }
            assert!(turns >= agents, "{name} run {run}: {turns} turns");
            assert_eq!(stepped.record(), Some(&want), "{name} M={agents} run {run}");
            assert_eq!(stepped.choose(&[0]), Err(StepError::Over));
        }
    }

    #[test]
    fn a_run_stepped_with_a_policys_suggestions_is_that_policys_run() {
        for name in [
            "greedy",
            "greedy-fee",
            "odds-time-claim",
            "random",
            "planned",
        ] {
            stepped_as_engine(name, 1, None);
            stepped_as_engine(name, 3, None);
        }
        // With a latency the engine dispatches batches; stepped, one turn at a time.
        stepped_as_engine("greedy-fee", 3, Some(3.0));
    }

    #[test]
    fn a_route_off_the_grid_is_refused_and_the_turn_still_waits() {
        let cfg = config("greedy", 2, None);
        let mut stepped = Stepped::new(cfg);
        assert_eq!(stepped.choose(&[1]), Err(StepError::NotStarted));
        stepped.start(0).unwrap_or_else(|e| panic!("{e}"));
        let due = stepped.due();
        assert_eq!(due.map(|d| d.uav), Some(0));
        assert!(matches!(
            stepped.choose(&[48]),
            Err(StepError::Choice {
                uav: 0,
                source: ArrivalError::OffTheGrid(48)
            })
        ));
        assert_eq!(stepped.due(), due);
        stepped.choose(&[47]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(stepped.due().map(|d| d.uav), Some(1));
    }
}
