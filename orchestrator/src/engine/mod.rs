//! The event loop of one run (MODEL section 6), written once for every engine.
//!
//! An engine is a [`Fleet`]: something that holds the M agent state machines (in this process,
//! or one per OS process) and lets the loop call them. The loop owns the world, the sensor, the
//! exact clock, the channel, the fault schedule and the score; agents own their beliefs and
//! policies. Because every engine runs this same loop over the same agent code, their results are
//! identical.
//!
//! Order of events: all UAVs start at `W(1,1)` and decide at `t = 0` in id order; then arrivals
//! (and restarts) are processed in order of time, ties by UAV id. At its arrival a UAV samples,
//! applies every message the channel delivered to it by then and its own sample, decides, and
//! broadcasts its evidence and plan; it reports its confirmations.
//!
//! The channel (MODEL section 7) is applied by each receiving agent's radio (see
//! [`arson_agents::agent`]); the loop applies the same function to the same arguments to know how
//! many messages each decision takes (the multi-process engine checks every agent against it), to
//! count what the channel did, and to know which samples each UAV holds (for the spread between
//! their beliefs).
//!
//! Faults: a scheduled loss at `t` takes effect before any event at `t` or later; a loss the fleet
//! noticed by itself (a process killed from outside) is recorded at the time of the last event.
//! A lost UAV flies no more: the leg it was flying does not count, its queued messages are dropped,
//! the others are told to drop its plan. With `--restart-after D` it is started again `D` later
//! at its last waypoint: it first takes every message sent to it meanwhile, then either decides
//! again on the sample it was given when it died in the middle of a decision, or goes on along its
//! route (a `RESUME` decision). The run ends censored when no UAV is left and none will come back.

pub mod incident;
pub mod inproc;
#[cfg(feature = "process")]
pub mod ipc;
mod spread;
pub mod stepped;
mod trace;

pub use trace::{MessageKind, TraceEvent};

use std::collections::VecDeque;

use arson_agents::{Grid, Outbox};
use arson_protocol::agent_to_agent::{DROPPED_AT_SENDER, PeerMessage};
use arson_protocol::channel::{ChannelParams, Transmission, delivery_time};
use arson_protocol::orchestrator_to_agent::{
    Notice, Observation, RunStart, checkpoint_every, notice, sample, set_insert,
};
use arson_protocol::rejection::KINDS;
use arson_protocol::{AGENT_SET_WORDS, Header, MAX_FIRES, ORCHESTRATOR_ID};

use crate::clock::{Kinematics, TravelLedger};
use crate::config::RunConfig;
use crate::faults::ScheduledKill;
use crate::scoring::{LostUav, MessageCounts, RejectedMessages, RunRecord, Score};
use crate::world::{Sensor, World};
use spread::Knowledge;

/// Whether a UAV answered a call, or was found lost during it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// It answered.
    Done,
    /// Its agent died before it answered; the call had no effect on the run.
    Lost,
}

/// What a restarted UAV needs to take up its run.
#[derive(Debug, Clone)]
pub struct Resume {
    /// The run's start message.
    pub start: RunStart,
    /// Decisions of the run the UAV completed before it was lost.
    pub completed_decisions: u64,
    /// The UAVs alive now (itself excluded), a bit set over UAV ids.
    pub alive: [u64; AGENT_SET_WORDS],
    /// The UAVs lost now, each with the first of its sequence numbers that no longer counts.
    pub lost: Vec<(u32, u64)>,
    /// Every loss and return the live UAVs were told of in this run so far, in order (a UAV
    /// whose journal is gone rebuilds its run with them).
    pub notices: Vec<Notice>,
}

/// A check the event loop makes of every decision failed: the run's result cannot be trusted,
/// so the run fails (in every build).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoopError {
    /// A UAV's reported belief digest is not the digest of the samples the loop knows it holds
    /// (its own, and those the channel delivered to it): evidence was lost, doubled or invented.
    #[error(
        "UAV {uav}, decision {decision} of run {run} (t = {t_s} s): its belief digest {reported:#018x} \
         is not that of the samples it holds ({expected:#018x}): evidence was lost or altered"
    )]
    BeliefDigest {
        /// The UAV.
        uav: u32,
        /// Its decision, counted from 0 in the run.
        decision: u64,
        /// The run.
        run: u32,
        /// Simulation time of the decision, seconds.
        t_s: f64,
        /// The digest of the samples the loop knows it holds.
        expected: u64,
        /// The digest it reported.
        reported: u64,
    },
    /// [`run_one`] drove a fleet that did not answer at once (one shared by runs in flight,
    /// which only `engine::flight` drives): a bug of the caller.
    #[error("run {run} waited for a fleet that only runs in flight can drive")]
    WouldWait {
        /// The run.
        run: u64,
    },
}

/// The M agents of an experiment, however they are hosted.
///
/// The two calls that wait for an agent's answer ([`Fleet::collect`], [`Fleet::restart`]) are
/// `async`: a fleet that answers at once (in-process, or one run at a time over ipc) completes
/// them in their first poll ([`run_one`]), and a fleet shared by several runs in flight returns
/// `Pending` until the batch that carries the answer has come back, while the other runs go on
/// (`engine::flight`).
#[expect(
    async_fn_in_trait,
    reason = "a run's future is polled on the thread that made it: no fleet future crosses threads"
)]
pub trait Fleet {
    /// What can go wrong talking to an agent, or in the loop's own checks of what it said.
    type Error: std::error::Error + Send + Sync + 'static + From<LoopError>;

    /// Starts a run on every agent (every UAV alive again).
    fn begin_run(&mut self, start: &RunStart) -> Result<(), Self::Error>;

    /// Hands a message of `msg.header().sender`'s decision to every other UAV's radio (agents in
    /// their own processes hear it on their peer topic by themselves).
    fn broadcast(&mut self, msg: &PeerMessage) -> Result<(), Self::Error>;

    /// A hint: `uav` is likely to be the next to be dispatched (the earliest arrival of those not
    /// deciding now). An engine may get it ready; nothing may depend on it. Does nothing by
    /// default.
    fn prepare(&mut self, _uav: u32) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Messages made before `t_s` will never be asked for again by a restarted UAV (see
    /// [`arson_protocol::orchestrator_to_agent::checkpoint_every`]): agents that keep messages
    /// for catch-ups may forget them. Never decreases within a run. Does nothing by default.
    fn keep_from(&mut self, _t_s: f64) {}

    /// Lets `uav` decide on `obs`, applying the `expected` messages the channel delivered to it
    /// by then; the decision is taken with [`Fleet::collect`]. Other UAVs may be dispatched in
    /// between, when the clock's lookahead says their decisions cannot influence each other.
    fn dispatch(
        &mut self,
        uav: u32,
        obs: &Observation,
        expected: u64,
    ) -> Result<Outcome, Self::Error>;

    /// Takes the decision `uav` was dispatched for; its outbox is copied into `out` when it is
    /// `Done`.
    async fn collect(&mut self, uav: u32, out: &mut Outbox) -> Result<Outcome, Self::Error>;

    /// Loses `uav` now (a scheduled fault: under ipc its process is killed).
    fn kill(&mut self, uav: u32) -> Result<(), Self::Error>;

    /// Tells the live UAVs that `lost` is lost; its messages numbered `first_invalid_seq` or above
    /// no longer count.
    fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), Self::Error>;

    /// Starts `uav` again after a loss.
    async fn restart(&mut self, uav: u32, resume: &Resume) -> Result<Outcome, Self::Error>;

    /// Tells the live UAVs that `uav` is back, its run taken up by its process of
    /// `incarnation` ([`Fleet::incarnation`]).
    fn peer_back(&mut self, uav: u32, incarnation: u32) -> Result<(), Self::Error>;

    /// The incarnation of `uav`'s process, which its messages' headers carry (0 in-process,
    /// and for an agent started by hand, which is told none).
    fn incarnation(&self, uav: u32) -> u32;

    /// UAVs whose agents the fleet found dead by itself since the last call (killed from
    /// outside), in id order.
    fn take_lost(&mut self) -> Vec<u32>;

    /// Messages the fleet's receivers refused since the last call, per kind.
    fn take_rejected(&mut self) -> [u64; KINDS];

    /// Whether the loop may dispatch the arrivals its clock's lookahead finds independent
    /// together, collecting them after (true by default). A fleet whose decisions are taken
    /// from outside, one turn at a time (`engine::stepped`), says no: a batch may hold an
    /// arrival that never happens (the search ended at an earlier one of it), and nobody
    /// outside is to be asked for it. The results are the same either way.
    fn batches(&self) -> bool {
        true
    }
}

/// Whether a UAV flies.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
enum Status {
    #[default]
    Flying,
    /// Lost; back at `resume_t_s` if it restarts, then deciding on `sample_code`.
    Down {
        resume_t_s: Option<f64>,
        sample_code: u32,
    },
}

/// Where one UAV is in the run.
#[derive(Debug, Clone)]
struct Flight {
    /// Legs flown since `base_t_s` (the run's start, or the last restart).
    ledger: TravelLedger,
    base_t_s: f64,
    /// Distance flown before `base_t_s`, metres.
    earlier_m: f64,
    position: u32,
    /// The cell of its last completed decision: where its own radio places it.
    radio_cell: u32,
    target: u32,
    /// Whether the leg to `target` is in the ledger (it is, from a decision to the arrival).
    in_flight: bool,
    arrival_t_s: f64,
    status: Status,
    /// Decisions completed in this run.
    decisions: u64,
    /// Time of the last of them, seconds.
    decided_t_s: f64,
    /// Times of the decisions of its agent's two last checkpoints, older first (`-inf` for
    /// one not taken yet).
    checkpoints_t_s: [f64; 2],
    /// Sequence number of its last message the loop saw.
    last_seq: Option<u64>,
}

impl Default for Flight {
    fn default() -> Self {
        Self {
            ledger: TravelLedger::default(),
            base_t_s: 0.0,
            earlier_m: 0.0,
            position: 0,
            radio_cell: 0,
            target: 0,
            in_flight: false,
            arrival_t_s: 0.0,
            status: Status::default(),
            decisions: 0,
            decided_t_s: 0.0,
            checkpoints_t_s: [f64::NEG_INFINITY; 2],
            last_seq: None,
        }
    }
}

impl Flight {
    /// The next event of this UAV: its arrival, or its restart.
    fn next_event_t_s(&self) -> Option<f64> {
        match self.status {
            Status::Flying => Some(self.arrival_t_s),
            Status::Down { resume_t_s, .. } => resume_t_s,
        }
    }
}

/// A message on its way to one receiver.
#[derive(Debug, Clone, Copy)]
struct InFlight {
    t_due_s: f64,
    t_sent_s: f64,
    /// The sample it carries, if it is evidence: `(cell, positive)`.
    sample: Option<(u32, bool)>,
}

/// The orchestrator's state during one run: the world, the sensor, the clocks, the channel's
/// queues, the fault schedule and the score. The agents' state lives in the fleet.
struct Run<'c> {
    cfg: &'c RunConfig,
    grid: Grid,
    kin: Kinematics,
    channel: ChannelParams,
    run: u32,
    run_seed: u64,
    experiment_id: u64,
    world: World,
    sensor: Sensor,
    score: Score,
    flights: Vec<Flight>,
    /// Messages on their way to each UAV.
    queues: Vec<Vec<InFlight>>,
    /// What each UAV knows: for the belief spread and the check of every reported digest.
    knowledge: Knowledge,
    /// Scheduled losses still to come, by time then UAV id.
    kills: VecDeque<ScheduledKill>,
    lost: Vec<LostUav>,
    restarted: Vec<LostUav>,
    /// The losses and returns told to the live UAVs, in order.
    notices: Vec<Notice>,
    messages: MessageCounts,
    /// Per cell: the latest samples by two different UAVs `(t_s, uav)`, newest first. Empty for
    /// one UAV, which cannot look twice with another.
    looks: Vec<[(f64, u32); 2]>,
    duplicate_looks: u64,
    /// One step: the time of a move to a neighbouring cell, seconds.
    step_s: f64,
    /// Time of the last event, seconds.
    now_t_s: f64,
    start: Option<RunStart>,
    out: Outbox,
    seq: u64,
    /// Arrivals whose sample was drawn but which never happened (dispatched in a batch after the
    /// arrival that ended the search).
    unsampled: u64,
    /// The clock's lookahead: arrivals less than this apart cannot influence each other, seconds
    /// (0: one at a time).
    window_s: f64,
    /// Messages made before this time are never asked for again ([`Fleet::keep_from`]).
    keep_from_t_s: f64,
    /// With a trace: the messages shared since the last trace event, as events.
    traced_messages: Option<Vec<TraceEvent>>,
}

impl<'c> Run<'c> {
    fn new(cfg: &'c RunConfig, run: u64) -> Self {
        let grid = cfg.grid();
        let run_seed = arson_protocol::keys::run_seed(cfg.seed, run);
        let world = cfg.draw_world(run_seed);
        let m = cfg.agents as usize;
        Self {
            cfg,
            grid,
            kin: cfg.kinematics(),
            channel: cfg.channel,
            run: run as u32,
            run_seed,
            experiment_id: cfg.experiment_id(),
            sensor: Sensor::new(run_seed, cfg.sensor.p_tp, cfg.sensor.p_fp, grid.cells()),
            score: Score::new(&world),
            world,
            flights: vec![Flight::default(); m],
            queues: vec![Vec::new(); m],
            knowledge: Knowledge::new(m, grid.cells()),
            kills: cfg.faults.schedule(run_seed, cfg.agents).into(),
            lost: Vec::new(),
            restarted: Vec::new(),
            notices: Vec::new(),
            messages: MessageCounts::default(),
            looks: vec![[(f64::NEG_INFINITY, u32::MAX); 2]; if m < 2 { 0 } else { grid.cells() }],
            duplicate_looks: 0,
            step_s: cfg.cell_m / cfg.speed_mps,
            now_t_s: 0.0,
            start: None,
            out: Outbox::empty(Header::default()),
            seq: 0,
            unsampled: 0,
            window_s: cfg.lookahead_s(),
            keep_from_t_s: f64::NEG_INFINITY,
            traced_messages: None,
        }
    }

    /// Moves the [`Fleet::keep_from`] mark: a restarted UAV restores its last checkpoint (or,
    /// when that one is damaged, the one before) and asks for what it had not taken by then,
    /// all made at most the lookahead before its decision. So the oldest of the checkpoints of
    /// the UAVs that may come back, less the lookahead, is the mark; without restarts nobody
    /// asks.
    fn update_keep_from<F: Fleet>(&mut self, fleet: &mut F) {
        let mark = if self.cfg.faults.restart_after_s.is_some() {
            let may_come_back = |f: &&Flight| match f.status {
                Status::Flying => true,
                Status::Down { resume_t_s, .. } => resume_t_s.is_some(),
            };
            self.flights
                .iter()
                .filter(may_come_back)
                .map(|f| f.checkpoints_t_s[0])
                .fold(f64::INFINITY, f64::min)
                - self.window_s
        } else {
            f64::INFINITY
        };
        if mark > self.keep_from_t_s {
            self.keep_from_t_s = mark;
            fleet.keep_from(mark);
        }
    }

    fn header(&mut self) -> Header {
        let h = Header::new(ORCHESTRATOR_ID, self.experiment_id, self.run, self.seq);
        self.seq += 1;
        h
    }

    fn start_message(&mut self) -> RunStart {
        let mut start = RunStart {
            header: self.header(),
            run_seed: self.run_seed,
            n_fires: 0,
            slot: 0,
            fires: [0; MAX_FIRES],
        };
        // Only a policy that declares it (the psychic oracle) is told where the fires are.
        if self.cfg.policy.needs_fires() {
            let fires = self.world.fires();
            start.n_fires = fires.len() as u32;
            start.fires[..fires.len()].copy_from_slice(fires);
        }
        self.start = Some(start);
        start
    }

    /// The flying UAV with the earliest arrival among those not in `batch` (which decide now):
    /// likely the next to decide, unless one of the batch arrives again before it.
    fn next_after(&self, batch: &[(usize, f64)]) -> Option<usize> {
        (0..self.flights.len())
            .filter(|i| batch.iter().all(|&(u, _)| u != *i))
            .filter(|&i| self.flights[i].status == Status::Flying)
            .filter_map(|i| self.flights[i].next_event_t_s().map(|t| (i, t)))
            .min_by(|&(i, ti), &(j, tj)| ti.total_cmp(&tj).then(i.cmp(&j)))
            .map(|(i, _)| i)
    }

    /// The next event: earliest time, ties by UAV id.
    fn next_event(&self) -> Option<(usize, f64)> {
        (0..self.flights.len())
            .filter_map(|i| self.flights[i].next_event_t_s().map(|t| (i, t)))
            .min_by(|&(i, ti), &(j, tj)| ti.total_cmp(&tj).then(i.cmp(&j)))
    }

    /// The arrival of `uav` at `t_s` (the next event), and the arrivals after it, in event
    /// order, that are less than the lookahead after it: a message sent at one of them reaches no
    /// UAV before the last of them (the latency is at least the lookahead), and no UAV of them
    /// arrives again before the last (the lookahead is at most the shortest leg). So they are
    /// exactly the next events of the one-at-a-time order, and independent. The batch ends
    /// before a restart, a scheduled loss, and `max_time`.
    fn batch(&self, uav: usize, t_s: f64) -> Vec<(usize, f64)> {
        let mut batch = vec![(uav, t_s)];
        if self.window_s <= 0.0 {
            return batch;
        }
        let horizon_s = (t_s + self.window_s)
            .min(self.kills.front().map_or(f64::INFINITY, |k| k.t_s))
            .min(self.cfg.max_time_s() + self.window_s);
        let mut taken = vec![false; self.flights.len()];
        taken[uav] = true;
        loop {
            let next = (0..self.flights.len())
                .filter(|&i| !taken[i])
                .filter_map(|i| self.flights[i].next_event_t_s().map(|t| (i, t)))
                .min_by(|&(i, ti), &(j, tj)| ti.total_cmp(&tj).then(i.cmp(&j)));
            match next {
                Some((i, t))
                    if t < horizon_s
                        && t <= self.cfg.max_time_s()
                        && self.flights[i].status == Status::Flying =>
                {
                    taken[i] = true;
                    batch.push((i, t));
                }
                _ => return batch,
            }
        }
    }

    /// Notes that `uav` samples `cell` at `t_s`; counts a duplicate look when another UAV sampled
    /// it within one step before.
    fn look(&mut self, uav: u32, cell: u32, t_s: f64) {
        if self.looks.is_empty() {
            return;
        }
        let entry = &mut self.looks[cell as usize];
        let other = entry.iter().find(|(_, u)| *u != uav && *u != u32::MAX);
        if other.is_some_and(|(t, _)| t_s - *t <= self.step_s) {
            self.duplicate_looks += 1;
        }
        if entry[0].1 == uav {
            entry[0].0 = t_s;
        } else {
            entry[1] = entry[0];
            entry[0] = (t_s, uav);
        }
    }

    fn is_flying(&self, uav: usize) -> bool {
        self.flights[uav].status == Status::Flying
    }

    /// Records `uav` as lost at `t_s`; it decides on `sample_code` if it comes back.
    fn lose<F: Fleet>(
        &mut self,
        fleet: &mut F,
        uav: usize,
        t_s: f64,
        sample_code: u32,
    ) -> Result<(), F::Error> {
        if !self.is_flying(uav) {
            return Ok(());
        }
        let kin = self.kin;
        let grid = self.grid;
        let f = &mut self.flights[uav];
        if f.in_flight {
            // The leg it was flying does not count.
            let (dx, dy) = grid.offset(f.position, f.target);
            f.ledger.remove_leg(dx, dy);
            f.in_flight = false;
        }
        f.earlier_m += f.ledger.distance_m(&kin);
        f.ledger = TravelLedger::default();
        let resume_t_s = self.cfg.faults.restart_after_s.map(|d| t_s + d);
        // Lost before its first decision: that decision (at the start cell) is still to take.
        let sample_code = if f.decisions == 0 {
            sample::NONE
        } else {
            sample_code
        };
        f.status = Status::Down {
            resume_t_s,
            sample_code,
        };
        let first_invalid_seq = f.last_seq.map_or(0, |s| s + 1);
        if resume_t_s.is_none() {
            self.queues[uav].clear();
        }
        self.update_keep_from(fleet);
        self.lost.push(LostUav {
            uav: uav as u32,
            t_s,
        });
        self.notices.push(Notice {
            t_s,
            first_invalid_seq,
            uav: uav as u32,
            kind: notice::LOST,
            incarnation: 0,
            reserved: 0,
        });
        fleet.peer_lost(uav as u32, first_invalid_seq)
    }

    /// Loses, at the current time, every UAV the fleet found dead since it was last asked.
    fn apply_noticed<F: Fleet>(&mut self, fleet: &mut F) -> Result<(), F::Error> {
        for uav in fleet.take_lost() {
            if (uav as usize) < self.flights.len() && self.is_flying(uav as usize) {
                tracing::warn!(uav, t_s = self.now_t_s, "agent found dead: UAV lost");
                self.lose(fleet, uav as usize, self.now_t_s, sample::RESUME)?;
            }
        }
        Ok(())
    }

    /// Applies the scheduled losses due at or before `t_s`, and those the fleet noticed.
    fn apply_faults<F: Fleet>(&mut self, fleet: &mut F, t_s: f64) -> Result<(), F::Error> {
        self.apply_noticed(fleet)?;
        while self.kills.front().is_some_and(|k| k.t_s <= t_s) {
            let Some(k) = self.kills.pop_front() else {
                break;
            };
            let uav = k.uav as usize;
            if uav < self.flights.len() && self.is_flying(uav) {
                fleet.kill(k.uav)?;
                self.lose(fleet, uav, k.t_s, sample::RESUME)?;
            }
        }
        Ok(())
    }

    /// Starts `uav` again at `t_s` and lets it take up its route.
    async fn resume<F: Fleet>(
        &mut self,
        fleet: &mut F,
        uav: usize,
        t_s: f64,
        sample_code: u32,
    ) -> Result<(), F::Error> {
        let mut alive = [0; AGENT_SET_WORDS];
        let mut lost = Vec::new();
        for (i, f) in self.flights.iter().enumerate() {
            if i == uav {
                continue;
            }
            if f.status == Status::Flying {
                set_insert(&mut alive, i as u32);
            } else {
                lost.push((i as u32, f.last_seq.map_or(0, |s| s + 1)));
            }
        }
        let Some(start) = self.start else {
            return Ok(());
        };
        let resume = Resume {
            start,
            completed_decisions: self.flights[uav].decisions,
            alive,
            lost,
            notices: self.notices.clone(),
        };
        let f = &mut self.flights[uav];
        f.status = Status::Flying;
        f.base_t_s = t_s;
        if fleet.restart(uav as u32, &resume).await? == Outcome::Lost {
            // Died again while starting: lost again at the same point.
            return self.lose(fleet, uav, t_s, sample_code);
        }
        self.restarted.push(LostUav {
            uav: uav as u32,
            t_s,
        });
        let incarnation = fleet.incarnation(uav as u32);
        self.notices.push(Notice {
            t_s,
            first_invalid_seq: 0,
            uav: uav as u32,
            kind: notice::BACK,
            incarnation,
            reserved: 0,
        });
        fleet.peer_back(uav as u32, incarnation)?;
        self.turn(fleet, uav, t_s, sample_code).await
    }

    /// One UAV's turn at its current cell: decide, score, share, schedule its next arrival.
    async fn turn<F: Fleet>(
        &mut self,
        fleet: &mut F,
        uav: usize,
        t_s: f64,
        sample_code: u32,
    ) -> Result<(), F::Error> {
        let cell = self.flights[uav].position;
        let dispatched = self.dispatch(fleet, uav, t_s, cell, sample_code)?;
        self.finish(fleet, uav, t_s, sample_code, dispatched).await
    }

    /// The first half of a turn: `uav` decides at `cell` on what the channel delivered to it by
    /// `t_s`.
    fn dispatch<F: Fleet>(
        &mut self,
        fleet: &mut F,
        uav: usize,
        t_s: f64,
        cell: u32,
        sample_code: u32,
    ) -> Result<Outcome, F::Error> {
        let expected = self.queues[uav].iter().filter(|m| m.t_due_s <= t_s).count() as u64;
        let obs = Observation {
            header: self.header(),
            t_s,
            cell,
            sample: sample_code,
        };
        fleet.dispatch(uav as u32, &obs, expected)
    }

    /// The second half of a turn: takes the decision, scores it, shares it and schedules the
    /// UAV's next arrival.
    async fn finish<F: Fleet>(
        &mut self,
        fleet: &mut F,
        uav: usize,
        t_s: f64,
        sample_code: u32,
        dispatched: Outcome,
    ) -> Result<(), F::Error> {
        let outcome = match dispatched {
            Outcome::Done => fleet.collect(uav as u32, &mut self.out).await?,
            Outcome::Lost => Outcome::Lost,
        };
        if outcome == Outcome::Lost {
            // What it was to take waits for its restart.
            tracing::warn!(uav, t_s, "agent died while deciding: UAV lost");
            return self.lose(fleet, uav, t_s, sample_code);
        }
        let knowledge = &mut self.knowledge;
        let messages = &mut self.messages;
        self.queues[uav].retain(|m| {
            if m.t_due_s > t_s {
                return true;
            }
            messages.delivered += 1;
            if m.t_due_s > m.t_sent_s {
                messages.delayed += 1;
            }
            if let Some((cell, positive)) = m.sample {
                knowledge.sample(uav, cell, positive);
            }
            false
        });
        let k = &mut self.knowledge;
        if let Some(e) = &self.out.evidence {
            k.sample(uav, e.cell, e.positive != 0);
        }
        for c in &self.out.confirmations {
            k.confirm(uav, c.cell);
        }
        if k.digest(uav) != self.out.belief_digest {
            return Err(LoopError::BeliefDigest {
                uav: uav as u32,
                decision: self.flights[uav].decisions,
                run: self.run,
                t_s,
                expected: k.digest(uav),
                reported: self.out.belief_digest,
            }
            .into());
        }
        for c in &self.out.confirmations {
            self.score.confirm(c.cell, c.t_s);
        }
        if self.flights.len() > 1 {
            if let Some(e) = self.out.evidence {
                self.share(fleet, uav, PeerMessage::Evidence(e))?;
            }
            self.share(fleet, uav, PeerMessage::Plan(self.out.plan))?;
        }
        let every = checkpoint_every(self.cfg.agents);
        let f = &mut self.flights[uav];
        // Its agent checkpointed its previous decision when it took this one.
        let checkpointed = f.decisions > 0 && f.decisions.is_multiple_of(every);
        if checkpointed {
            f.checkpoints_t_s = [f.checkpoints_t_s[1], f.decided_t_s];
        }
        f.radio_cell = f.position;
        f.decisions += 1;
        f.decided_t_s = t_s;
        f.last_seq = Some(self.out.plan.header.seq);
        f.target = self.out.next_cell();
        let (dx, dy) = self.grid.offset(f.position, f.target);
        f.ledger.add_leg(dx, dy);
        f.in_flight = true;
        f.arrival_t_s = f.base_t_s + f.ledger.time_s(&self.kin);
        if checkpointed {
            self.update_keep_from(fleet);
        }
        Ok(())
    }

    /// Puts `msg` from `sender` on its way to every other UAV the channel delivers it to (and
    /// that flies, or will come back), as the receivers' radios judge it.
    fn share<F: Fleet>(
        &mut self,
        fleet: &mut F,
        sender: usize,
        msg: PeerMessage,
    ) -> Result<(), F::Error> {
        fleet.broadcast(&msg)?;
        let (t_s, t_send_s) = (msg.t_s(), msg.released_t_s());
        let mut traced = self.traced_messages.is_some().then(|| {
            let (kind, cell, positive) = match &msg {
                PeerMessage::Evidence(e) => (
                    MessageKind::Evidence,
                    Some(self.grid.one_based(e.cell).into()),
                    Some(e.positive != 0),
                ),
                PeerMessage::Plan(_) => (MessageKind::Plan, None, None),
            };
            TraceEvent::Message {
                run: u64::from(self.run),
                t_s,
                uav: sender as u32,
                kind,
                cell,
                positive,
                sent_s: (t_send_s != DROPPED_AT_SENDER).then_some(t_send_s),
                to: Vec::new(),
                due_s: Vec::new(),
                dropped: Vec::new(),
            }
        });
        if t_send_s == DROPPED_AT_SENDER {
            self.messages.queue_dropped += 1;
            if let (Some(log), Some(event)) = (self.traced_messages.as_mut(), traced) {
                log.push(event);
            }
            return Ok(());
        }
        if t_send_s > t_s {
            self.messages.queued += 1;
        }
        let sample = match &msg {
            PeerMessage::Evidence(e) => Some((e.cell, e.positive != 0)),
            PeerMessage::Plan(_) => None,
        };
        let sender_pos = self.grid.centre_m(msg.from_cell());
        for receiver in 0..self.queues.len() {
            if receiver == sender
                || matches!(
                    self.flights[receiver].status,
                    Status::Down {
                        resume_t_s: None,
                        ..
                    }
                )
            {
                continue;
            }
            let tx = Transmission {
                run_seed: self.run_seed,
                sender: sender as u32,
                seq: msg.header().seq,
                receiver: receiver as u32,
                // Only a finite range needs the distance; skip the square root otherwise.
                distance_m: if self.channel.range_m.is_finite() {
                    (self.grid.centre_m(self.flights[receiver].radio_cell) - sender_pos).norm()
                } else {
                    0.0
                },
                t_send_s,
            };
            self.messages.sent += 1;
            let due = delivery_time(&self.channel, &tx);
            match due {
                Some(t_due_s) => self.queues[receiver].push(InFlight {
                    t_due_s,
                    t_sent_s: t_s,
                    sample,
                }),
                None => self.messages.dropped += 1,
            }
            if let Some(TraceEvent::Message {
                to, due_s, dropped, ..
            }) = traced.as_mut()
            {
                match due {
                    Some(t_due_s) => {
                        to.push(receiver as u32);
                        due_s.push(t_due_s);
                    }
                    None => dropped.push(receiver as u32),
                }
            }
        }
        if let (Some(log), Some(mut event)) = (self.traced_messages.as_mut(), traced) {
            if let TraceEvent::Message { due_s, .. } = &mut event
                && due_s.iter().all(|&d| d == t_send_s)
            {
                due_s.clear();
            }
            log.push(event);
        }
        Ok(())
    }

    fn record(mut self, censored: bool, rejected: [u64; KINDS]) -> RunRecord {
        let flying: Vec<usize> = (0..self.flights.len())
            .filter(|&u| self.is_flying(u))
            .collect();
        let end_t_s = if censored {
            self.cfg.max_time_s()
        } else {
            self.score.last_found_t_s()
        };
        // The spread at the end, each UAV holding everything the channel delivered to it by then
        // (under the perfect channel: all the same).
        for &u in &flying {
            for m in self.queues[u].iter().filter(|m| m.t_due_s <= end_t_s) {
                if let Some((cell, positive)) = m.sample {
                    self.knowledge.sample(u, cell, positive);
                }
            }
        }
        let belief_spread = self.knowledge.spread(
            &self.cfg.sensor,
            self.cfg.prior_map.as_ref().map(|m| m.map.values()),
            &flying,
        );
        let grid = self.grid;
        let kin = self.kin;
        let distance_m = self
            .flights
            .iter_mut()
            .map(|f| {
                // The leg still in flight does not count.
                if f.in_flight {
                    let (dx, dy) = grid.offset(f.position, f.target);
                    f.ledger.remove_leg(dx, dy);
                }
                f.earlier_m + f.ledger.distance_m(&kin)
            })
            .collect();
        RunRecord {
            run: u64::from(self.run),
            run_seed: self.run_seed,
            fires: self
                .world
                .fires()
                .iter()
                .map(|&c| grid.one_based(c).into())
                .collect(),
            found: self.score.all_found(),
            fires_found: self.score.fires_found(),
            censored,
            search_time_s: if censored {
                self.cfg.max_time_s()
            } else {
                self.score.last_found_t_s()
            },
            errors: self.score.errors(),
            samples: self.sensor.total() - self.unsampled,
            distance_m,
            lost: self.lost,
            restarted: self.restarted,
            rejected_messages: RejectedMessages(rejected),
            messages: self.messages,
            duplicate_looks: self.duplicate_looks,
            belief_spread,
        }
    }
}

/// Runs run number `run` of the experiment `cfg` on `fleet`, a fleet that answers every call at
/// once (in-process, or one run at a time over ipc).
pub fn run_one<F: Fleet>(cfg: &RunConfig, fleet: &mut F, run: u64) -> Result<RunRecord, F::Error> {
    run_one_traced(cfg, fleet, run, None)
}

/// [`run_one`], handing every event to `trace` as it happens.
pub fn run_one_traced<F: Fleet>(
    cfg: &RunConfig,
    fleet: &mut F,
    run: u64,
    trace: Option<&mut dyn FnMut(TraceEvent)>,
) -> Result<RunRecord, F::Error> {
    let future = std::pin::pin!(drive_run(cfg, fleet, run, trace));
    let mut context = std::task::Context::from_waker(std::task::Waker::noop());
    match future.poll(&mut context) {
        std::task::Poll::Ready(record) => record,
        std::task::Poll::Pending => Err(LoopError::WouldWait { run }.into()),
    }
}

/// Where a run's trace events go: nowhere, or to the caller's function.
type Trace<'t> = Option<&'t mut dyn FnMut(TraceEvent)>;

/// The event loop of run number `run` of `cfg` on `fleet`, handing every event to `trace`: it
/// waits where the fleet's answers are not there yet (see [`Fleet`]). All UAVs decide at
/// `t = 0` in id order, then each arrival in time order (a batch of those that cannot influence
/// each other at once), until every fire is confirmed or the time runs out.
pub async fn drive_run<F: Fleet>(
    cfg: &RunConfig,
    fleet: &mut F,
    run: u64,
    mut trace: Trace<'_>,
) -> Result<RunRecord, F::Error> {
    let mut r = Run::new(cfg, run);
    if !fleet.batches() {
        r.window_s = 0.0;
    }
    if trace.is_some() {
        r.traced_messages = Some(Vec::new());
    }
    let start = r.start_message();
    fleet.begin_run(&start)?;
    // Without restarts nobody asks for an old message: the mark is at infinity from the start.
    r.update_keep_from(fleet);
    if let Some(t) = trace.as_deref_mut() {
        t(start_event(cfg, &r));
    }
    for uav in 0..r.flights.len() {
        let (l0, r0) = (r.lost.len(), r.restarted.len());
        r.apply_faults(fleet, 0.0)?;
        let decided = if r.is_flying(uav) {
            r.turn(fleet, uav, 0.0, sample::NONE).await?;
            r.is_flying(uav).then_some((uav, 0.0, sample::NONE))
        } else {
            None
        };
        emit(&mut r, l0, r0, decided, &mut trace);
    }
    let max_time_s = cfg.max_time_s();
    let mut censored = false;
    while !r.score.all_found() {
        let (l0, r0) = (r.lost.len(), r.restarted.len());
        // Losses first: a scheduled one at t comes before any event at t.
        let next_t_s = r.next_event().map_or(f64::INFINITY, |(_, t)| t);
        r.apply_faults(fleet, next_t_s.min(max_time_s))?;
        let Some((uav, t_s)) = r.next_event().filter(|&(_, t_s)| t_s <= max_time_s) else {
            emit(&mut r, l0, r0, None, &mut trace);
            censored = true;
            break;
        };
        r.now_t_s = t_s;
        match r.flights[uav].status {
            Status::Down { sample_code, .. } => {
                r.resume(fleet, uav, t_s, sample_code).await?;
                let decided = r.is_flying(uav).then_some((uav, t_s, sample_code));
                emit(&mut r, l0, r0, decided, &mut trace);
            }
            Status::Flying => arrivals(&mut r, fleet, uav, t_s, (l0, r0), &mut trace).await?,
        }
    }
    // Regression (CI of stop 22): an agent found dead while the run's last decisions were
    // taken was dropped from the run's losses, although its crash was reported for that run.
    // It is lost at the time the search ended.
    let (l0, r0) = (r.lost.len(), r.restarted.len());
    r.apply_noticed(fleet)?;
    emit(&mut r, l0, r0, None, &mut trace);
    let record = r.record(censored, fleet.take_rejected());
    if let Some(t) = trace {
        t(TraceEvent::End {
            run,
            found: record.found,
            censored: record.censored,
            search_time_s: record.search_time_s,
            errors: record.errors,
        });
    }
    Ok(record)
}

/// The trace's first event of a run: its seed, fires, grid, fleet, sensor and prior map.
fn start_event(cfg: &RunConfig, r: &Run<'_>) -> TraceEvent {
    TraceEvent::Start {
        run: u64::from(r.run),
        run_seed: r.run_seed,
        fires: r
            .world
            .fires()
            .iter()
            .map(|&c| r.grid.one_based(c).into())
            .collect(),
        grid: [r.grid.a, r.grid.b].into(),
        agents: cfg.agents,
        sensor: (&cfg.sensor).into(),
        prior_map: cfg.prior_map.as_ref().map(|m| m.map.values().to_vec()),
    }
}

/// Hands `trace` what happened since the run held `lost_before` losses and `restarted_before`
/// returns: those losses and returns, the decision `decided` (UAV, time, sample) if one was
/// taken, then what it shared.
fn emit(
    r: &mut Run<'_>,
    lost_before: usize,
    restarted_before: usize,
    decided: Option<(usize, f64, u32)>,
    trace: &mut Trace<'_>,
) {
    let Some(t) = trace.as_deref_mut() else {
        return;
    };
    // Runs are at most `config::MAX_RUNS`, so the header's u32 is the run's index.
    let run = u64::from(r.run);
    for l in &r.lost[lost_before..] {
        t(TraceEvent::Lost {
            run,
            t_s: l.t_s,
            uav: l.uav,
        });
    }
    for l in &r.restarted[restarted_before..] {
        t(TraceEvent::Restarted {
            run,
            t_s: l.t_s,
            uav: l.uav,
        });
    }
    if let Some((uav, t_s, code)) = decided {
        t(TraceEvent::decision(
            r.run,
            &r.grid,
            uav,
            r.flights[uav].position,
            t_s,
            code,
            &r.out,
        ));
    }
    // What the decision shared, after it.
    if let Some(log) = r.traced_messages.as_mut() {
        for event in log.drain(..) {
            t(event);
        }
    }
}

/// UAV `uav`'s arrival at `t_s` and the next ones that cannot influence it or each other: each
/// sampled and dispatched before any decision is taken (one at a time without lookahead), then
/// each taken in order. `before` is what the run held before this step (see [`emit`]).
async fn arrivals<F: Fleet>(
    r: &mut Run<'_>,
    fleet: &mut F,
    uav: usize,
    t_s: f64,
    before: (usize, usize),
    trace: &mut Trace<'_>,
) -> Result<(), F::Error> {
    let batch = r.batch(uav, t_s);
    let mut sent = Vec::with_capacity(batch.len());
    for &(u, t) in &batch {
        let cell = r.flights[u].target;
        let code = if r.sensor.sample(&r.world, cell) {
            sample::POSITIVE
        } else {
            sample::NEGATIVE
        };
        let outcome = r.dispatch(fleet, u, t, cell, code)?;
        sent.push((u, t, cell, code, outcome));
    }
    if let Some(next) = r.next_after(&batch) {
        fleet.prepare(next as u32)?;
    }
    for (k, (u, t, cell, code, outcome)) in sent.into_iter().enumerate() {
        if r.score.all_found() {
            // The search ended at an earlier arrival of the batch: this one never happened.
            // Its decision is taken (and dropped) to keep the fleet in step.
            r.unsampled += 1;
            if outcome == Outcome::Done {
                fleet.collect(u as u32, &mut r.out).await?;
            }
            continue;
        }
        let (l0, r0) = if k == 0 {
            before
        } else {
            (r.lost.len(), r.restarted.len())
        };
        r.now_t_s = t;
        let f = &mut r.flights[u];
        f.position = cell;
        f.in_flight = false;
        r.look(u as u32, cell, t);
        r.finish(fleet, u, t, code, outcome).await?;
        let decided = r.is_flying(u).then_some((u, t, code));
        emit(r, l0, r0, decided, trace);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::inproc::{InprocError, InprocFleet};
    use super::*;
    use crate::config::{RawConfig, validate};

    /// Records every call the event loop makes, and checks perfect sharing as it goes.
    struct Recorder {
        inner: InprocFleet,
        decisions: Vec<(u32, f64, u32)>,
        samples_so_far: u64,
        observations: Vec<Option<Observation>>,
        /// Most decisions dispatched and not yet collected at once.
        most_outstanding: usize,
        /// Whether the channel is perfect (then every decision holds every sample so far).
        perfect: bool,
        /// `(uav, decision)`: that decision of that UAV reports its belief digest one bit off.
        wrong_digest: Option<(u32, usize)>,
        /// `(collects, uav)`: `uav` is found dead once that many decisions were collected.
        dies_after: Option<(usize, u32)>,
        /// UAVs found dead and not yet taken by the loop.
        noticed: Vec<u32>,
    }

    impl Fleet for Recorder {
        type Error = InprocError;
        fn begin_run(&mut self, start: &RunStart) -> Result<(), InprocError> {
            self.decisions.clear();
            self.samples_so_far = 0;
            self.inner.begin_run(start)
        }
        fn broadcast(&mut self, msg: &PeerMessage) -> Result<(), InprocError> {
            self.inner.broadcast(msg)
        }
        fn kill(&mut self, uav: u32) -> Result<(), InprocError> {
            self.inner.kill(uav)
        }
        fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), InprocError> {
            self.inner.peer_lost(lost, first_invalid_seq)
        }
        async fn restart(&mut self, uav: u32, resume: &Resume) -> Result<Outcome, InprocError> {
            self.inner.restart(uav, resume).await
        }
        fn peer_back(&mut self, uav: u32, incarnation: u32) -> Result<(), InprocError> {
            self.inner.peer_back(uav, incarnation)
        }
        fn incarnation(&self, uav: u32) -> u32 {
            self.inner.incarnation(uav)
        }
        fn take_lost(&mut self) -> Vec<u32> {
            let mut lost = self.inner.take_lost();
            lost.append(&mut self.noticed);
            lost
        }
        fn take_rejected(&mut self) -> [u64; KINDS] {
            self.inner.take_rejected()
        }
        fn dispatch(
            &mut self,
            uav: u32,
            obs: &Observation,
            expected: u64,
        ) -> Result<Outcome, InprocError> {
            self.observations[uav as usize] = Some(*obs);
            let outstanding = self.observations.iter().flatten().count();
            self.most_outstanding = self.most_outstanding.max(outstanding);
            self.inner.dispatch(uav, obs, expected)
        }
        async fn collect(&mut self, uav: u32, out: &mut Outbox) -> Result<Outcome, InprocError> {
            self.inner.collect(uav, out).await?;
            let decision = self.decisions.iter().filter(|d| d.0 == uav).count();
            if self.wrong_digest == Some((uav, decision)) {
                out.belief_digest ^= 1;
            }
            let Some(obs) = self.observations[uav as usize].take() else {
                panic!("UAV {uav} collected without a dispatch");
            };
            if obs.sample != sample::NONE {
                self.samples_so_far += 1;
            }
            // Perfect channel: at its decision a UAV has applied every sample taken so far.
            let belief = self.inner.agents()[uav as usize].belief();
            let seen: u64 = (0..belief.cells() as u32)
                .map(|c| belief.counts(c).iter().map(|&n| u64::from(n)).sum::<u64>())
                .sum();
            if self.perfect {
                assert_eq!(seen, self.samples_so_far, "UAV {uav} at t = {}", obs.t_s);
            }
            self.decisions.push((uav, obs.t_s, obs.sample));
            if let Some((collects, dead)) = self.dies_after
                && self.decisions.len() == collects
            {
                self.noticed.push(dead);
            }
            Ok(Outcome::Done)
        }
    }

    fn cfg(policy: &str, agents: i64) -> RunConfig {
        let raw = RawConfig {
            policy: Some(policy.into()),
            agents: Some(agents),
            runs: Some(1),
            ..RawConfig::default()
        };
        validate(&raw).unwrap_or_else(|e| panic!("{e}"))
    }

    fn recorder(c: &RunConfig) -> Recorder {
        Recorder {
            inner: InprocFleet::new(c),
            decisions: Vec::new(),
            samples_so_far: 0,
            observations: vec![None; c.agents as usize],
            most_outstanding: 0,
            perfect: c.channel.is_perfect(),
            wrong_digest: None,
            dies_after: None,
            noticed: Vec::new(),
        }
    }

    fn recorded(c: &RunConfig, run: u64) -> (RunRecord, Recorder) {
        let mut fleet = recorder(c);
        let rec = run_one(c, &mut fleet, run).unwrap_or_else(|e| panic!("{e}"));
        (rec, fleet)
    }

    /// Regression (stop 22's CI): an agent found dead while the last decisions of a run were
    /// collected was dropped from the run's losses, while its crash was reported for that run.
    /// It is now lost at the time the search ended; the search itself is unchanged.
    #[test]
    fn a_uav_found_dead_at_the_last_decision_is_lost_at_the_end_of_the_search() {
        let c = cfg("greedy-fee", 3);
        let (plain, fleet) = recorded(&c, 5);
        let collects = fleet.decisions.len();
        assert!(plain.lost.is_empty());
        let last_uav = fleet.decisions[collects - 1].0;
        let dead = (last_uav + 1) % 3;
        let mut dying = recorder(&c);
        dying.dies_after = Some((collects, dead));
        let rec = run_one(&c, &mut dying, 5).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(rec.search_time_s, plain.search_time_s);
        assert_eq!(rec.samples, plain.samples);
        assert_eq!(
            rec.lost,
            vec![LostUav {
                uav: dead,
                t_s: plain.search_time_s
            }]
        );
    }

    /// Regression: the check of each reported belief digest was a `debug_assert`, off in release
    /// builds. A wrong digest now fails the run, naming the UAV and the decision, at every M.
    #[test]
    fn a_wrong_belief_digest_fails_the_run_naming_the_uav_and_the_decision() {
        for (agents, uav) in [(1, 0), (3, 1)] {
            let c = cfg("greedy-fee", agents);
            let mut fleet = recorder(&c);
            fleet.wrong_digest = Some((uav, 2));
            match run_one(&c, &mut fleet, 0) {
                Err(InprocError::Loop(LoopError::BeliefDigest {
                    uav: u, decision, ..
                })) => {
                    assert_eq!((u, decision), (uav, 2), "M = {agents}");
                }
                other => panic!("M = {agents}: a wrong digest was not caught: {other:?}"),
            }
            // The same fleet without the fault runs through.
            assert!(run_one(&c, &mut recorder(&c), 0).is_ok());
        }
    }

    fn record(c: &RunConfig, run: u64) -> (RunRecord, Vec<(u32, f64, u32)>) {
        let (rec, fleet) = recorded(c, run);
        (rec, fleet.decisions)
    }

    #[test]
    fn with_latency_independent_arrivals_are_dispatched_together_with_the_same_result() {
        let with = |latency_s: f64, lockstep: bool| {
            let raw = RawConfig {
                policy: Some("greedy-fee".into()),
                agents: Some(6),
                grid: Some("12x12".into()),
                latency_s: Some(latency_s),
                lockstep: Some(lockstep),
                runs: Some(1),
                ..RawConfig::default()
            };
            validate(&raw).unwrap_or_else(|e| panic!("{e}"))
        };
        for run in 0..4 {
            let (batched, b) = recorded(&with(10.0, false), run);
            let (one_by_one, o) = recorded(&with(10.0, true), run);
            assert_eq!(batched, one_by_one, "run {run}");
            // The same decisions; those dispatched after the one that ended the search were taken
            // and dropped (they are of the same time window).
            let n = o.decisions.len();
            assert_eq!(b.decisions[..n], o.decisions[..], "run {run}");
            let end_t_s = o.decisions[n - 1].1;
            assert!(
                b.decisions[n..]
                    .iter()
                    .all(|d| d.1 >= end_t_s && d.1 < end_t_s + 10.0)
            );
            assert_eq!(o.most_outstanding, 1);
            assert!(
                b.most_outstanding > 1,
                "run {run}: nothing was dispatched together"
            );
            // Without latency there is no lookahead.
            let (_, none) = recorded(&with(0.0, false), run);
            assert_eq!(none.most_outstanding, 1);
        }
    }

    #[test]
    fn first_decisions_at_zero_in_id_order_then_time_order_ties_by_id() {
        for policy in ["greedy", "greedy-fee", "random", "planned-fee", "coverage"] {
            let c = cfg(policy, 4);
            for run in 0..5 {
                let (rec, d) = record(&c, run);
                assert!(d.len() >= 4);
                for (i, &(uav, t, s)) in d[..4].iter().enumerate() {
                    assert_eq!((uav, t, s), (i as u32, 0.0, sample::NONE));
                }
                for w in d[4..].windows(2) {
                    let ((u0, t0, _), (u1, t1, _)) = (w[0], w[1]);
                    assert!(
                        t0 < t1 || (t0 == t1 && u0 < u1),
                        "{policy}: {:?} then {:?}",
                        w[0],
                        w[1]
                    );
                }
                assert!(d[4..].iter().all(|&(_, _, s)| s != sample::NONE));
                assert_eq!(rec.samples as usize, d.len() - 4);
                if rec.found {
                    assert_eq!(rec.search_time_s, d[d.len() - 1].1);
                }
            }
        }
    }

    #[test]
    fn psychic_uavs_arrive_together_and_take_turns_by_id() {
        let c = cfg("psychic", 3);
        let (rec, d) = record(&c, 2);
        let ids: Vec<u32> = d[3..].iter().map(|x| x.0).collect();
        for (k, &id) in ids.iter().enumerate() {
            assert_eq!(id, (k % 3) as u32);
        }
        for chunk in d[3..].chunks(3) {
            assert!(chunk.iter().all(|x| x.1 == chunk[0].1));
        }
        // Every UAV flew the same legs; the run ends in a round, so lower ids may have one more.
        let d_m = &rec.distance_m;
        assert!(
            d_m[0] >= d_m[1] && d_m[1] >= d_m[2] && d_m[0] - d_m[2] <= 100.0,
            "{d_m:?}"
        );
    }

    #[test]
    fn censoring_at_max_time() {
        let raw = RawConfig {
            policy: Some("coverage".into()),
            ptp: Some(0.3),
            pfp: Some(0.29),
            max_time_h: Some(0.05),
            runs: Some(1),
            ..RawConfig::default()
        };
        let c = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
        let (rec, d) = record(&c, 0);
        assert!(rec.censored && !rec.found);
        assert_eq!(rec.search_time_s, 180.0);
        assert!(d.iter().all(|x| x.1 <= 180.0));
        // Coverage moves one cell (or loiters 100 m) per 100/22 s: 39 arrivals fit in 180 s.
        assert_eq!(rec.samples, 39);
        assert_eq!(rec.distance_m, vec![3900.0]);
    }

    /// Regression: a UAV lost before its first decision was restarted with a `RESUME` decision,
    /// which its agent refused (it had never started); it now takes its first decision then.
    #[test]
    fn a_uav_lost_before_its_first_decision_takes_it_when_it_comes_back() {
        let raw = RawConfig {
            agents: Some(3),
            kill: Some("2@0s".into()),
            // Back before anyone's first arrival (100 m / 22 m/s): the restart always happens.
            restart_after: Some(crate::config::TimeValue::Seconds(1.0)),
            runs: Some(1),
            ..RawConfig::default()
        };
        let c = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
        let mut fleet = InprocFleet::new(&c);
        let rec = run_one(&c, &mut fleet, 1).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(rec.lost, vec![LostUav { uav: 2, t_s: 0.0 }]);
        assert_eq!(rec.restarted, vec![LostUav { uav: 2, t_s: 1.0 }]);
        assert!(rec.distance_m[2] > 0.0, "the restarted UAV flew on");
    }
}
