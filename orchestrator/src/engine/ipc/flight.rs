//! Runs in flight: up to `in_flight` runs of the experiment under way at once on one fleet of
//! agent processes, each agent holding its UAV's state in each of them.
//!
//! Each run is the event loop of [`crate::engine::drive_run`], as a future over a [`SlotFleet`]
//! (its slot of the shared [`IpcFleet`]). The runs are polled in turn on this thread; a run that
//! needs an agent's decision queues the command and waits (`Pending`). When no run can go on,
//! `IpcFleet::pump` sends every queued command, each agent's batch with one wake-up, and
//! waits until some run's answer is back. The agents answer every command of a batch before
//! they wake the orchestrator, once. So the wake-ups of the machine are paid once per batch of
//! up to `in_flight` decisions, not once per decision, while each run's own order of events is
//! that of one run at a time: its results are the same, run for run.

use std::cell::RefCell;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::Ordering;
use std::task::{Context, Poll, Waker};
use std::time::{Duration, Instant};

use arson_agents::Outbox;
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart};
use arson_protocol::rejection::KINDS;
use arson_transport::link::OrchestratorLink;

use super::{INTERRUPTED, Incident, IpcError, IpcFleet, Phase};
use crate::config::RunConfig;
use crate::engine::{Fleet, Outcome, Resume, drive_run};
use crate::scoring::RunRecord;

/// One run's view of a fleet shared by the runs in flight: its slot.
pub struct SlotFleet<'f> {
    fleet: &'f RefCell<IpcFleet>,
    slot: usize,
}

impl Fleet for SlotFleet<'_> {
    type Error = IpcError;

    fn begin_run(&mut self, start: &RunStart) -> Result<(), IpcError> {
        self.fleet.borrow_mut().begin_run_in(self.slot, start)
    }

    fn broadcast(&mut self, _msg: &PeerMessage) -> Result<(), IpcError> {
        // The sender published it on the peer topic itself; every radio hears it there.
        Ok(())
    }

    fn prepare(&mut self, _uav: u32) -> Result<(), IpcError> {
        // No hint: with runs in flight an agent's next command comes in a batch, and an agent
        // woken ahead would poll for it while the others work (one run at a time takes it).
        Ok(())
    }

    fn keep_from(&mut self, t_s: f64) {
        self.fleet.borrow_mut().keep_from_in(self.slot, t_s);
    }

    fn dispatch(
        &mut self,
        uav: u32,
        obs: &Observation,
        expected: u64,
    ) -> Result<Outcome, IpcError> {
        self.fleet
            .borrow_mut()
            .dispatch_in(self.slot, uav, obs, expected)
    }

    async fn collect(&mut self, uav: u32, out: &mut Outbox) -> Result<Outcome, IpcError> {
        std::future::poll_fn(
            |_| match self.fleet.borrow_mut().take_decision(self.slot, uav, out) {
                Ok(Some(outcome)) => Poll::Ready(Ok(outcome)),
                Ok(None) => Poll::Pending,
                Err(e) => Poll::Ready(Err(e)),
            },
        )
        .await
    }

    fn kill(&mut self, uav: u32) -> Result<(), IpcError> {
        self.fleet.borrow_mut().kill_in(self.slot, uav)
    }

    fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), IpcError> {
        self.fleet
            .borrow_mut()
            .peer_lost_in(self.slot, lost, first_invalid_seq)
    }

    async fn restart(&mut self, uav: u32, resume: &Resume) -> Result<Outcome, IpcError> {
        self.fleet.borrow_mut().restart_in(self.slot, uav, resume)
    }

    fn peer_back(&mut self, uav: u32, incarnation: u32) -> Result<(), IpcError> {
        self.fleet
            .borrow_mut()
            .peer_back_in(self.slot, uav, incarnation)
    }

    fn incarnation(&self, uav: u32) -> u32 {
        self.fleet.borrow().told_incarnation(uav).unwrap_or(0)
    }

    fn take_lost(&mut self) -> Vec<u32> {
        self.fleet.borrow_mut().take_lost_in(self.slot)
    }

    fn take_rejected(&mut self) -> [u64; KINDS] {
        self.fleet.borrow_mut().take_rejected_in(self.slot)
    }
}

/// How the runs in flight ended: every run's outcome that was taken, by run index, and the
/// incidents with the run they are reported for.
pub type InFlightOutcome = (
    std::collections::BTreeMap<u64, Result<RunRecord, IpcError>>,
    Vec<(u64, Incident)>,
);

/// A run under way: its index and its event loop.
type RunFuture<'a> = Pin<Box<dyn Future<Output = Result<RunRecord, IpcError>> + 'a>>;

/// Runs `runs` of `cfg` on `fleet`, as many at once as it has slots, starting them in order.
/// Once a run fails, no later one starts; those under way go on, so that every run before the
/// failed one finishes (the experiment keeps those). `on_run` is called as each run finishes.
pub fn run_in_flight(
    cfg: &RunConfig,
    fleet: IpcFleet,
    runs: std::ops::Range<u64>,
    on_run: &dyn Fn(),
) -> InFlightOutcome {
    let slots = fleet.slots.len();
    let fleet = RefCell::new(fleet);
    let mut under_way: Vec<Option<(u64, RunFuture<'_>)>> = (0..slots).map(|_| None).collect();
    let mut outcomes = std::collections::BTreeMap::new();
    let mut incidents = Vec::new();
    let mut next = runs.start;
    let mut failed: Option<u64> = None;
    let mut context = Context::from_waker(Waker::noop());
    loop {
        for (slot, place) in under_way.iter_mut().enumerate() {
            if place.is_none() && next < runs.end && failed.is_none() {
                let fleet = &fleet;
                let run = next;
                let future: RunFuture<'_> = Box::pin(async move {
                    let mut view = SlotFleet { fleet, slot };
                    drive_run(cfg, &mut view, run, None).await
                });
                *place = Some((run, future));
                next += 1;
            }
        }
        let mut finished = false;
        for place in &mut under_way {
            let Some((run, future)) = place else {
                continue;
            };
            if let Poll::Ready(outcome) = future.as_mut().poll(&mut context) {
                let run = *run;
                if outcome.is_err() {
                    failed = Some(failed.map_or(run, |f| f.min(run)));
                } else {
                    on_run();
                }
                outcomes.insert(run, outcome);
                *place = None;
                finished = true;
            }
        }
        // The incidents of this round, reported for the earliest run under way (or just done).
        let earliest = under_way
            .iter()
            .flatten()
            .map(|(run, _)| *run)
            .min()
            .or_else(|| outcomes.keys().next_back().copied());
        if let Some(run) = earliest {
            incidents.extend(
                fleet
                    .borrow_mut()
                    .take_incidents()
                    .into_iter()
                    .map(|i| (run, i)),
            );
        }
        if under_way.iter().all(Option::is_none) {
            if next >= runs.end || failed.is_some() {
                break;
            }
            continue;
        }
        if finished {
            // A free slot takes the next run before anyone waits.
            continue;
        }
        let pumped = fleet.borrow_mut().pump();
        if let Err(e) = pumped {
            // The fleet cannot go on: the earliest run under way fails with it, and the later
            // ones end unfinished (the experiment keeps the runs before the failed one).
            let earliest = under_way.iter().flatten().map(|(run, _)| *run).min();
            under_way.iter_mut().for_each(|place| *place = None);
            if let Some(run) = earliest {
                outcomes.insert(run, Err(e));
            }
            break;
        }
    }
    (outcomes, incidents)
}

/// How long one wait of [`IpcFleet::pump`] sleeps at most before it checks the agents.
const PUMP_STEP: Duration = Duration::from_millis(20);

impl IpcFleet {
    /// Sends every queued command and waits until a run waiting for a decision can go on: its
    /// reply came, or its UAV died. An agent that does not answer a decision within the
    /// timeout is killed and lost, as with one run at a time.
    pub(super) fn pump(&mut self) -> Result<(), IpcError> {
        self.flush()?;
        let start = Instant::now();
        loop {
            while let Some(r) = self.try_reply()? {
                if !self.keep_for_its_run(&r) {
                    self.out_of_turn(&r);
                }
            }
            if self.some_run_can_go() {
                return Ok(());
            }
            if start.elapsed() < self.options.orchestrator_spin {
                std::hint::spin_loop();
                continue;
            }
            if INTERRUPTED.load(Ordering::SeqCst) {
                return Err(IpcError::Interrupted);
            }
            self.ports()?.wait(PUMP_STEP)?;
            while let Some(r) = self.try_reply()? {
                if !self.keep_for_its_run(&r) {
                    self.out_of_turn(&r);
                }
            }
            if self.some_run_can_go() {
                return Ok(());
            }
            self.check_children();
            if let Some(e) = self.take_failure() {
                return Err(e);
            }
            // A UAV that hangs is lost in every run, not the end of the experiment.
            let timeout = self.options.timeout;
            let hung: Vec<(u32, u32, f64)> = self
                .slots
                .iter()
                .filter_map(|s| {
                    let (uav, since) = s.waiting?;
                    let t_s = s.dispatched.get(uav as usize).copied().flatten()?;
                    (since.elapsed() >= timeout && self.is_alive(uav)).then_some((uav, s.run, t_s))
                })
                .collect();
            for (uav, run, t_s) in hung {
                if self.is_alive(uav) {
                    self.lose_hung(uav, &Phase::Deciding { t_s, run });
                }
            }
        }
    }
}
