//! The agent state machine: one UAV's belief, policy and random streams.
//!
//! Both engines drive it through the same four calls:
//! 1. [`Agent::new`] from the experiment's
//!    [`Setup`](arson_protocol::orchestrator_to_agent::Setup) (validated into an [`AgentConfig`]);
//! 2. [`Agent::begin_run`] with a [`RunStart`]: back to the prior, streams reseeded;
//! 3. [`Agent::deliver`] for every message another UAV broadcast; the agent's radio holds it;
//! 4. [`Agent::decide`] at `t = 0` (no sample) and at every arrival (with the sample), which
//!    applies the held messages the channel has delivered by then, in send order (time, sender,
//!    sequence number, whatever order a transport handed them in), then the UAV's own sample, then
//!    lets the policy choose and returns the [`Outbox`]: the evidence to share, the
//!    confirmations, and the announced plan (the remaining route, the next waypoint first).
//!
//! The radio (MODEL section 7) is part of the state machine, so it is the same in every engine:
//! a held message from `s` made at `t_c` is judged once this UAV's own track is known up to
//! `(t_c, s)` in event order (every own decision before it), by
//! [`arson_protocol::channel::delivery_time`] with the distance between the sender's cell (in the
//! message) and this UAV's cell at that point; it is applied at the first decision at or after its
//! delivery time, and forgotten when the channel drops it. The agent's own messages leave through
//! its [`SendQueue`] and carry their release times.

use std::collections::VecDeque;

use arson_protocol::agent_to_agent::{Evidence, PeerMessage, Plan};
use arson_protocol::agent_to_orchestrator::Confirmation;
use arson_protocol::channel::SendQueue;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart, sample};
use arson_protocol::{Header, MAX_PLAN_LEN, PROTOCOL_VERSION};

use crate::belief::{Belief, UpdateOutcome};
use crate::config::AgentConfig;
use crate::fee::FutureEvidence;
use crate::grid::OffsetTable;
use crate::policy::odds_time::CLAIM_DEPTH;
use crate::policy::{DecisionContext, DynPolicy, RunInfo};

/// What a policy is shown, made from the agent's fields one by one: a macro, not a method, so
/// that the agent's policy and route can be borrowed mutably beside it (`decide_checked`).
macro_rules! context_of {
    ($agent:expr) => {
        DecisionContext {
            grid: &$agent.config.grid,
            offsets: &$agent.offsets,
            belief: &$agent.belief,
            fee: $agent.fee.as_ref(),
            claims: &$agent.claims,
            circle_m: $agent.config.circle_m,
            position: $agent.position,
            arrived: $agent.pending.is_some_and(|p| p.arrived),
            t_s: $agent.pending.map_or(0.0, |p| p.t_s),
        }
    };
}

pub mod checkpoint;
mod radio;

/// Why a call on a running agent was refused. The agent's state is unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArrivalError {
    /// No run has begun.
    #[error("no run has begun")]
    NotRunning,
    /// The message belongs to another run.
    #[error("message of run {got}, the current run is {expected}")]
    WrongRun {
        /// The current run.
        expected: u32,
        /// The message's run.
        got: u32,
    },
    /// The observation is not of the waypoint the UAV is flying to.
    #[error("observation of cell {got}, the UAV flies to cell {expected}")]
    UnexpectedCell {
        /// The cell the UAV flies to.
        expected: u32,
        /// The observed cell.
        got: u32,
    },
    /// The observation's sample code is not one of [`Observation`]'s constants.
    #[error("sample code {0} is not 0 (none), 1 (negative) or 2 (positive)")]
    BadSample(u32),
    /// A decision without a sample is only taken at the start of a run.
    #[error("the decision without a sample is taken once, at the start of the run")]
    AlreadyStarted,
    /// A resume decision is only taken after the start of a run.
    #[error("a resume decision needs a run that has started")]
    NotStarted,
    /// The channel delivered another number of messages by this decision than the orchestrator
    /// counted (see [`Agent::decide_expecting`]).
    #[error(
        "the channel delivered {due} held messages by now, the orchestrator counted {expected}"
    )]
    Undelivered {
        /// Messages the radio finds delivered.
        due: u64,
        /// Messages the orchestrator counted.
        expected: u64,
    },
    /// [`Agent::arrive`] was called again before [`Agent::complete`] ended the decision it
    /// began.
    #[error("a decision is under way: it must be completed before the next arrival")]
    Undecided,
    /// [`Agent::complete`] was called without a decision begun by [`Agent::arrive`].
    #[error("no decision is under way")]
    NotArrived,
    /// [`Agent::choose`] was called when no policy is asked (no decision under way, or a
    /// resumed UAV going on along its route).
    #[error("no route is to be chosen now")]
    NotAsked,
    /// [`Agent::choose`] was given a cell that is not one of the grid's.
    #[error("cell {0} is not on the grid")]
    OffTheGrid(u32),
}

/// Whether a decision [`Agent::arrive`] began asks for a route.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turn {
    /// The policy (or whoever decides for the UAV) chooses the route.
    Asks,
    /// A resumed UAV goes on along the route it had: nobody is asked.
    Goes,
}

/// A decision between [`Agent::arrive`] and [`Agent::complete`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    t_s: f64,
    arrived: bool,
    turn: Turn,
}

pub use arson_protocol::rejection::Rejection;

/// What became of a delivered message that was not refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Held by the radio; applied at the first decision after the channel delivers it (or
    /// forgotten if the channel drops it).
    Accepted,
    /// Dropped without harm: sent by a lost UAV in a decision the orchestrator never saw
    /// complete (see [`Agent::peer_lost`]).
    Ignored,
    /// Numbered from a lost UAV's first invalid number on: kept aside until its return is
    /// told, which says whether it is the restarted process's (taken then, see
    /// [`Agent::peer_back`]) or the dead one's (dropped).
    Aside,
}

/// Most messages of lost UAVs kept aside at once ([`Delivery::Aside`]); past it, the oldest
/// goes (a dead process sent at most one packet that counts for nothing; the rest are copies).
pub const MAX_ASIDE: usize = 64;

/// What a decision produced.
#[derive(Debug, Clone)]
pub struct Outbox {
    /// The sample this UAV took at its arrival, to share (none at `t = 0`).
    pub evidence: Option<Evidence>,
    /// Cells confirmed by this decision's updates, in the order they were confirmed.
    pub confirmations: Vec<Confirmation>,
    /// The announced plan: the remaining route, the next waypoint first.
    pub plan: Plan,
    /// The posterior of the observed cell after this decision's updates (none at `t = 0`).
    pub posterior: Option<f64>,
    /// A digest of the whole belief after this decision (see [`Agent::belief_digest`]).
    pub belief_digest: u64,
}

impl Outbox {
    /// An empty outbox from `header`.
    pub fn empty(header: Header) -> Self {
        Self {
            evidence: None,
            confirmations: Vec::new(),
            plan: Plan::empty(header),
            posterior: None,
            belief_digest: 0,
        }
    }

    /// The waypoint the UAV flies to next.
    pub fn next_cell(&self) -> u32 {
        self.plan.cells[0]
    }
}

/// One UAV.
#[derive(Debug, Clone)]
pub struct Agent {
    config: AgentConfig,
    offsets: OffsetTable,
    belief: Belief,
    fee: Option<FutureEvidence>,
    policy: Box<dyn DynPolicy>,
    run: Option<u32>,
    started: bool,
    position: u32,
    route: VecDeque<u32>,
    /// Messages heard and not yet applied or dropped by the channel.
    held: Vec<PeerMessage>,
    /// The run's seed (the channel's drop draws derive from it).
    run_seed: u64,
    /// This UAV's decisions of the run `(t_s, cell)`, in order: where it was when. Kept only
    /// under a finite radio range, the one use of it, and only back to what a message not yet
    /// judged can ask (see `prune_track`).
    track: Vec<(f64, u32)>,
    /// Its own messages under a bandwidth limit.
    send_queue: SendQueue,
    /// Scratch of a decision: the held messages it applies, as `(t_s, sender, seq, index)`.
    order: Vec<(f64, u32, u64, usize)>,
    /// Scratch of a decision: per held message, whether it is applied or dropped now.
    settled: Vec<bool>,
    /// Per sender: the last sequence number accepted in this run.
    last_seq: Vec<Option<u64>>,
    /// Per sender: lost, with the first of its sequence numbers that no longer counts.
    lost: Vec<Option<u64>>,
    /// Per sender that was lost and is back: the first of its sequence numbers that no longer
    /// counted, and the incarnation of the process that took its run up. A message numbered
    /// from there on from an earlier process is one of a decision that never completed,
    /// brought back by a replay: ignored.
    back: Vec<Option<(u64, u32)>>,
    /// Messages of lost UAVs numbered from their first invalid number on, received before
    /// their return was told (oldest first, at most [`MAX_ASIDE`]).
    aside: VecDeque<PeerMessage>,
    /// Per UAV, [`CLAIM_DEPTH`] slots: the first waypoints of the last plan applied from it
    /// (`None` before any, past its length, and once it is lost): the claims of the odds-time
    /// policies.
    claims: Vec<Option<u32>>,
    digest: u64,
    seq: u64,
    out: Outbox,
    /// A decision begun and not completed (never in a checkpoint: one is taken between
    /// decisions).
    pending: Option<Pending>,
}

/// The digest term of one sample: the digest is the wrapping sum of these over every sample the
/// belief holds, so it depends on the multiset of samples (which fixes the belief exactly), not on
/// their order.
pub fn digest_term(cell: u32, positive: bool) -> u64 {
    arson_protocol::keys::mix64((u64::from(cell) << 1 | u64::from(positive)) ^ 0x6469_6765_7374)
}

impl Agent {
    /// A UAV with the given configuration, at the start cell, before its first run.
    pub fn new(config: AgentConfig) -> Self {
        let belief =
            Belief::with_prior_map(config.model, config.grid.cells(), config.prior_map.clone());
        let agents = config.agents as usize;
        let fee = (config.policy.uses_fee())
            .then(|| FutureEvidence::new(config.agents as usize, &belief));
        let header = Header::new(config.uav_id, config.experiment_id, 0, 0);
        Self {
            offsets: OffsetTable::new(&config.grid),
            policy: config.policy.make(&config.policy_params()),
            config,
            belief,
            fee,
            run: None,
            started: false,
            position: 0,
            route: VecDeque::new(),
            held: Vec::new(),
            run_seed: 0,
            track: Vec::new(),
            send_queue: SendQueue::default(),
            order: Vec::new(),
            settled: Vec::new(),
            last_seq: vec![None; agents],
            lost: vec![None; agents],
            back: vec![None; agents],
            aside: VecDeque::new(),
            claims: vec![None; CLAIM_DEPTH * agents],
            digest: 0,
            seq: 0,
            out: Outbox::empty(header),
            pending: None,
        }
    }

    /// [`Agent::new`], keeping future evidence estimates of the other UAVs' plans whatever its
    /// own policy: for a program that asks other policies than the UAV's own (some of which
    /// read them) what they would choose. Decides as [`Agent::new`]'s agent does.
    pub fn keeping_fee(config: AgentConfig) -> Self {
        let mut agent = Self::new(config);
        if agent.fee.is_none() {
            agent.fee = Some(FutureEvidence::new(
                agent.config.agents as usize,
                &agent.belief,
            ));
        }
        agent
    }

    /// A digest of the belief: equal for two UAVs exactly when (up to a 2^-64 chance) they hold
    /// the same samples, in whatever order they got them.
    pub fn belief_digest(&self) -> u64 {
        self.digest
    }

    /// The run in progress, if any.
    pub fn run(&self) -> Option<u32> {
        self.run
    }

    /// The configuration.
    pub fn config(&self) -> &AgentConfig {
        &self.config
    }

    /// The belief.
    pub fn belief(&self) -> &Belief {
        &self.belief
    }

    /// The cell the UAV is at (its last waypoint).
    pub fn position(&self) -> u32 {
        self.position
    }

    /// The first fire of `start` off this agent's grid, if any: such a run start is refused
    /// ([`Agent::begin_run`] must not be given it; the psychic policy steers to its fires).
    pub fn fire_off_the_grid(&self, start: &RunStart) -> Option<u32> {
        let cells = self.config.grid.cells() as u32;
        start.fires().iter().copied().find(|&c| c >= cells)
    }

    /// Starts a run: prior belief, no plans, policy streams reseeded, at the start cell `W(1,1)`.
    pub fn begin_run(&mut self, start: &RunStart) {
        self.belief.reset();
        if let Some(fee) = &mut self.fee {
            fee.reset(&self.belief);
        }
        self.policy.start_run(&RunInfo {
            run_seed: start.run_seed,
            fires: start.fires(),
        });
        self.run = Some(start.header.run);
        self.started = false;
        self.position = 0;
        self.route.clear();
        self.held.clear();
        self.run_seed = start.run_seed;
        self.track.clear();
        self.send_queue.clear();
        self.last_seq.fill(None);
        self.lost.fill(None);
        self.back.fill(None);
        self.aside.clear();
        self.claims.fill(None);
        self.digest = 0;
        self.seq = 0;
        self.pending = None;
    }

    /// The claim slots of `uav`, if it is one of the experiment's.
    fn claims_of(&mut self, uav: u32) -> Option<&mut [Option<u32>]> {
        let start = CLAIM_DEPTH * uav as usize;
        self.claims.get_mut(start..start + CLAIM_DEPTH)
    }

    /// UAV `uav` is lost: its plan no longer counts in the future evidence estimate, and its
    /// messages numbered `first_invalid_seq` or above (sent in a decision that never completed)
    /// are dropped, queued or still to come; the next one taken from it is numbered
    /// `first_invalid_seq` again (the one its restarted process sends). What it sent before
    /// stays.
    pub fn peer_lost(&mut self, uav: u32, first_invalid_seq: u64) {
        let Some(slot) = self.lost.get_mut(uav as usize) else {
            return;
        };
        if uav == self.config.uav_id {
            return;
        }
        *slot = Some(first_invalid_seq);
        // Regression (issue 33's flake of `hostile_messages_during_kills_and_restarts_change_
        // nothing`, "peer messages lost due=4 expected=5"): a message of the decision that
        // never completed, taken before the loss was told, left its number as the last one
        // taken, and the restarted process's message of that number was refused as a repeat.
        let last = &mut self.last_seq[uav as usize];
        if last.is_some_and(|seq| seq >= first_invalid_seq) {
            *last = first_invalid_seq.checked_sub(1);
        }
        self.held
            .retain(|m| m.header().sender != uav || m.header().seq < first_invalid_seq);
        if let Some(claims) = self.claims_of(uav) {
            claims.fill(None);
        }
        if let Some(fee) = &mut self.fee {
            fee.set_plan(uav, &[], &self.belief);
        }
    }

    /// Whether UAV `uav` is marked lost.
    pub fn is_lost(&self, uav: u32) -> bool {
        self.lost.get(uav as usize).is_some_and(Option::is_some)
    }

    /// UAV `uav` is back, its run taken up by the process of `incarnation` (0 in-process): its
    /// plans count again, and its messages from the loss's first invalid number on count only
    /// from that process or a later one. Returns its messages kept aside while it was lost
    /// (the restarted process may publish before a receiver reads its return), by number:
    /// the caller delivers them again ([`Agent::deliver`]), which takes those of
    /// that process and ignores the dead one's.
    pub fn peer_back(&mut self, uav: u32, incarnation: u32) -> Vec<PeerMessage> {
        let Some(slot) = self.lost.get_mut(uav as usize) else {
            return Vec::new();
        };
        if let Some(first_invalid_seq) = slot.take()
            && let Some(back) = self.back.get_mut(uav as usize)
        {
            *back = Some((first_invalid_seq, incarnation));
        }
        let mut mine = Vec::new();
        self.aside.retain(|m| {
            let of_uav = m.header().sender == uav;
            if of_uav {
                mine.push(*m);
            }
            !of_uav
        });
        // In its numbers' order (stable: copies of one number stay in the order they came).
        mine.sort_by_key(|m| m.header().seq);
        mine
    }

    /// Takes a message another UAV broadcast; the radio holds it until the channel delivers it.
    /// Refused (and counted by the caller) when it is not a well-formed message of this run from
    /// another UAV, or is not the next of that UAV's sequence numbers (a repeat, an earlier
    /// one, or one past a gap).
    pub fn deliver(&mut self, msg: PeerMessage) -> Result<Delivery, Rejection> {
        let h = *msg.header();
        if h.version != PROTOCOL_VERSION {
            return Err(Rejection::Version);
        }
        if h.experiment_id != self.config.experiment_id || Some(h.run) != self.run {
            return Err(Rejection::Run);
        }
        if h.sender >= self.config.agents || h.sender == self.config.uav_id {
            return Err(Rejection::Uav);
        }
        let sender = h.sender as usize;
        match self.last_seq[sender] {
            Some(last) if h.seq == last => return Err(Rejection::Duplicate),
            Some(last) if h.seq < last => return Err(Rejection::OutOfOrder),
            _ => {}
        }
        let cells = self.config.grid.cells() as u32;
        match &msg {
            PeerMessage::Evidence(e) if e.cell >= cells || e.positive > 1 => {
                return Err(Rejection::Cell);
            }
            PeerMessage::Plan(p) if p.len as usize > MAX_PLAN_LEN => {
                return Err(Rejection::PlanLength);
            }
            PeerMessage::Plan(p) if p.cells().iter().any(|&c| c >= cells) => {
                return Err(Rejection::Cell);
            }
            _ => {}
        }
        if self.lost[sender].is_some_and(|first_invalid| h.seq >= first_invalid) {
            // Regression (the flake's third way, found after the first two were fixed): the
            // restarted process's first message reached a receiver, woken by a spurious
            // wake-up, before the return it had been sent; taken for the dead process's, it
            // was dropped. Only well-formed messages come this far, so a flood of malformed
            // ones cannot push it out.
            if !self.aside.contains(&msg) {
                if self.aside.len() == MAX_ASIDE {
                    self.aside.pop_front();
                }
                self.aside.push_back(msg);
            }
            return Ok(Delivery::Aside);
        }
        // Regression (the same flake, the other way): a replay of a message of the decision
        // that never completed, reaching a receiver after the return was told and before the
        // restarted process's message of that number, was taken in its place.
        if self.back[sender].is_some_and(|(first_invalid, incarnation)| {
            h.seq >= first_invalid && h.incarnation < incarnation
        }) {
            return Ok(Delivery::Ignored);
        }
        // Each UAV numbers its messages of a run 0, 1, 2, ... (a restarted one goes on where the
        // last decision it completed left off), and every receiver takes them in that order
        // (a batch is sorted first), so a gap is never the sender's: it is a replayed later
        // message reaching a receiver that missed the earlier ones (a process that started
        // after they were sent, and catches up from the others). Taking it would make the
        // catch-up skip them.
        if h.seq != self.last_seq[sender].map_or(0, |last| last + 1) {
            return Err(Rejection::OutOfOrder);
        }
        self.last_seq[sender] = Some(h.seq);
        self.held.push(msg);
        Ok(Delivery::Accepted)
    }

    /// The last sequence number accepted from `sender` in this run.
    pub fn last_seq_from(&self, sender: u32) -> Option<u64> {
        self.last_seq.get(sender as usize).copied().flatten()
    }

    /// Decides at the start (`obs.sample == sample::NONE`, `t = 0`) or at an arrival.
    pub fn decide(&mut self, obs: &Observation) -> Result<&Outbox, ArrivalError> {
        self.decide_checked(obs, None)
    }

    /// [`Agent::decide`], refused with [`ArrivalError::Undelivered`] (the state unchanged) unless
    /// the channel delivered exactly `expected` of the held messages by `obs.t_s`: what the
    /// orchestrator counted with the same function.
    pub fn decide_expecting(
        &mut self,
        obs: &Observation,
        expected: u64,
    ) -> Result<&Outbox, ArrivalError> {
        self.decide_checked(obs, Some(expected))
    }

    fn decide_checked(
        &mut self,
        obs: &Observation,
        expected: Option<u64>,
    ) -> Result<&Outbox, ArrivalError> {
        if self.arrive(obs, expected)? == Turn::Asks {
            let ctx = context_of!(self);
            self.policy.decide(&ctx, &mut self.route);
        }
        self.complete()
    }

    /// The first half of a decision taken by someone else than the UAV's policy (a program
    /// stepping the world, see `arson_orchestrator::engine::stepped`): everything a decision
    /// does before the policy is asked (the checks of [`Agent::decide_expecting`], the radio,
    /// the sample). Then, if it returns [`Turn::Asks`], [`Agent::context`] is what a policy
    /// would be shown and [`Agent::choose`] sets the route; [`Agent::complete`] ends the
    /// decision as [`Agent::decide`] does. [`Agent::decide`] is these three steps with the
    /// policy choosing.
    pub fn arrive(
        &mut self,
        obs: &Observation,
        expected: Option<u64>,
    ) -> Result<Turn, ArrivalError> {
        if self.pending.is_some() {
            return Err(ArrivalError::Undecided);
        }
        let run = self.run.ok_or(ArrivalError::NotRunning)?;
        if obs.header.run != run {
            return Err(ArrivalError::WrongRun {
                expected: run,
                got: obs.header.run,
            });
        }
        let resume = obs.sample == sample::RESUME;
        let positive = match obs.sample {
            sample::NONE if self.started => return Err(ArrivalError::AlreadyStarted),
            sample::NONE => None,
            sample::RESUME if !self.started => return Err(ArrivalError::NotStarted),
            sample::RESUME => None,
            sample::NEGATIVE => Some(false),
            sample::POSITIVE => Some(true),
            other => return Err(ArrivalError::BadSample(other)),
        };
        let arrived = positive.is_some();
        if arrived {
            let waypoint = self
                .route
                .front()
                .copied()
                .ok_or(ArrivalError::AlreadyStarted)?;
            if obs.cell != waypoint {
                return Err(ArrivalError::UnexpectedCell {
                    expected: waypoint,
                    got: obs.cell,
                });
            }
        }
        // The radio: what the channel delivered by now is applied, what it dropped is forgotten.
        self.judge(obs.t_s);
        let due = self.order.len() as u64;
        if let Some(expected) = expected.filter(|&e| e != due) {
            return Err(ArrivalError::Undelivered { due, expected });
        }
        if arrived {
            self.route.pop_front();
            self.position = obs.cell;
        }
        self.started = true;
        self.out.evidence = None;
        self.out.posterior = None;
        self.out.confirmations.clear();

        let held = std::mem::take(&mut self.held);
        let order = std::mem::take(&mut self.order);
        let settled = std::mem::take(&mut self.settled);
        for &(_, _, _, i) in &order {
            match &held[i] {
                PeerMessage::Evidence(e) => self.apply_sample(e.cell, e.positive != 0, obs.t_s),
                // A lost UAV flies no plan.
                PeerMessage::Plan(p) if self.lost[p.header.sender as usize].is_none() => {
                    if let Some(fee) = &mut self.fee {
                        fee.set_plan(p.header.sender, p.cells(), &self.belief);
                    }
                    if let Some(claims) = self.claims_of(p.header.sender) {
                        for (k, claim) in claims.iter_mut().enumerate() {
                            *claim = p.cells().get(k).copied();
                        }
                    }
                }
                PeerMessage::Plan(_) => {}
            }
        }
        self.held = held;
        let mut i = 0;
        self.held.retain(|_| {
            i += 1;
            !settled[i - 1]
        });
        self.order = order;
        self.settled = settled;

        if let Some(positive) = positive {
            self.apply_sample(obs.cell, positive, obs.t_s);
            let mut evidence = Evidence::new(self.next_header(run), obs.t_s, obs.cell, positive);
            evidence.released_t_s = self.release(obs.t_s);
            self.out.evidence = Some(evidence);
            self.out.posterior = Some(self.belief.posterior(obs.cell));
        }

        // A resumed UAV goes on along its route from its last waypoint; the policy is asked
        // only if nothing is left of it.
        let turn = if !resume || self.route.is_empty() {
            Turn::Asks
        } else {
            Turn::Goes
        };
        self.pending = Some(Pending {
            t_s: obs.t_s,
            arrived,
            turn,
        });
        Ok(turn)
    }

    /// What a policy deciding now would be shown: between [`Agent::arrive`] and
    /// [`Agent::complete`] (at other times, what it would be shown were it asked now).
    pub fn context(&self) -> DecisionContext<'_> {
        context_of!(self)
    }

    /// The route flown after this one's waypoint, as a policy finds it on entry (what is left
    /// of the last plan).
    pub fn route(&self) -> &VecDeque<u32> {
        &self.route
    }

    /// Between [`Agent::arrive`] (that returned [`Turn::Asks`]) and [`Agent::complete`]: the
    /// route to fly from here, the next waypoint first, as a policy would leave it (empty:
    /// loiter here). Cells off the grid are refused, the route unchanged.
    pub fn choose(&mut self, route: &[u32]) -> Result<(), ArrivalError> {
        match self.pending {
            Some(Pending {
                turn: Turn::Asks, ..
            }) => {}
            _ => return Err(ArrivalError::NotAsked),
        }
        let cells = self.config.grid.cells() as u32;
        if let Some(&cell) = route.iter().find(|&&c| c >= cells) {
            return Err(ArrivalError::OffTheGrid(cell));
        }
        self.route.clear();
        self.route.extend(route.iter().copied());
        Ok(())
    }

    /// Ends the decision [`Agent::arrive`] began: the plan announced and the outbox made, as
    /// [`Agent::decide`] ends.
    pub fn complete(&mut self) -> Result<&Outbox, ArrivalError> {
        let Some(pending) = self.pending.take() else {
            return Err(ArrivalError::NotArrived);
        };
        let run = self.run.ok_or(ArrivalError::NotRunning)?;
        let t_s = pending.t_s;
        if pending.turn == Turn::Asks && self.route.is_empty() {
            self.route.push_back(self.position);
        }
        self.out.belief_digest = self.digest;
        // Only a finite radio range asks where this UAV was (see `cell_at`): without one the
        // track is not kept, so a run's memory does not grow with its length; with one, only
        // the part a message can still be judged against.
        if self.config.channel.range_m.is_finite() {
            self.track.push((t_s, self.position));
            self.prune_track(t_s);
        }

        let header = self.next_header(run);
        let released_t_s = self.release(t_s);
        let plan = &mut self.out.plan;
        plan.header = header;
        plan.t_s = t_s;
        plan.from_cell = self.position;
        plan.released_t_s = released_t_s;
        plan.len = self.route.len().min(MAX_PLAN_LEN) as u32;
        for (slot, &cell) in plan.cells.iter_mut().zip(self.route.iter()) {
            *slot = cell;
        }
        // The slots past the plan are zero, so a plan's bytes do not depend on the earlier
        // ones (a plan taken again after a checkpoint equals the original).
        plan.cells[plan.len as usize..].fill(0);
        Ok(&self.out)
    }

    fn next_header(&mut self, run: u32) -> Header {
        let h = Header::new(self.config.uav_id, self.config.experiment_id, run, self.seq);
        self.seq += 1;
        h
    }

    fn apply_sample(&mut self, cell: u32, positive: bool, t_s: f64) {
        let outcome = self.belief.update(cell, positive);
        self.digest = self.digest.wrapping_add(digest_term(cell, positive));
        if let Some(fee) = &mut self.fee {
            fee.refresh(cell, &self.belief);
        }
        if outcome == UpdateOutcome::Confirmed {
            // A confirmation goes to the orchestrator, not to the other UAVs: it takes no number
            // of the peer sequence, whose numbers every receiver takes without a gap.
            let header = Header::new(
                self.config.uav_id,
                self.config.experiment_id,
                self.run.unwrap_or(0),
                self.seq,
            );
            self.out.confirmations.push(Confirmation {
                header,
                t_s,
                cell,
                reserved: 0,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Policy, registry};
    use arson_protocol::MAX_FIRES;
    use arson_protocol::channel::ChannelParams;
    use arson_protocol::orchestrator_to_agent::{PolicyName, Setup};

    fn named_policy(name: &str) -> Policy {
        registry::find(name).unwrap_or_else(|| panic!("no policy {name}"))
    }

    use crate::belief::SensorModel;
    use crate::config::{PlannerParams, PsoParams};
    use crate::grid::Grid;

    fn config(policy: Policy, agents: u32) -> AgentConfig {
        AgentConfig {
            experiment_id: 7,
            uav_id: 0,
            agents,
            grid: Grid {
                a: 5,
                b: 4,
                cell_m: 100.0,
            },
            model: SensorModel {
                p_tp: 0.9,
                p_fp: 0.05,
                prior: 0.05,
                p_sure: 0.95,
            },
            policy,
            planner: PlannerParams {
                plan_len: 4,
                replan_every: 2,
                pso: PsoParams {
                    particles: 10,
                    iterations: 10,
                    ..PsoParams::default()
                },
            },
            channel: ChannelParams::PERFECT,
            prior_map: None,
            circle_m: 100.0,
        }
    }

    fn start(run: u32) -> RunStart {
        RunStart {
            header: Header::new(arson_protocol::ORCHESTRATOR_ID, 7, run, 0),
            run_seed: 11,
            n_fires: 0,
            slot: 0,
            fires: [0; MAX_FIRES],
        }
    }

    fn obs(run: u32, t_s: f64, cell: u32, sample: u32) -> Observation {
        Observation {
            header: Header::new(arson_protocol::ORCHESTRATOR_ID, 7, run, 1),
            t_s,
            cell,
            sample,
        }
    }

    #[test]
    fn setup_round_trips_and_bad_setups_are_refused() {
        let c = config(named_policy("greedy-fee"), 3);
        let s = c.to_setup(arson_protocol::ORCHESTRATOR_ID);
        assert_eq!(AgentConfig::from_setup(&s), Ok(c));
        let bad = [
            Setup {
                policy: PolicyName::new("smart").unwrap_or_else(|e| panic!("{e}")),
                ..s
            },
            Setup {
                policy: PolicyName::NONE,
                ..s
            },
            Setup { uav_id: 3, ..s },
            Setup {
                sensor: SensorModel {
                    p_tp: 0.01,
                    ..s.sensor
                },
                ..s
            },
            Setup {
                sensor: SensorModel {
                    prior: 0.0,
                    ..s.sensor
                },
                ..s
            },
            Setup {
                sensor: SensorModel {
                    p_sure: f64::NAN,
                    ..s.sensor
                },
                ..s
            },
            Setup {
                planner: PlannerParams {
                    plan_len: 65,
                    ..s.planner
                },
                ..s
            },
            Setup {
                planner: PlannerParams {
                    replan_every: 5,
                    ..s.planner
                },
                ..s
            },
            Setup {
                channel: ChannelParams {
                    queue_len: 0,
                    ..s.channel
                },
                ..s
            },
            Setup { grid_a: 0, ..s },
            Setup {
                header: Header {
                    version: arson_protocol::PROTOCOL_VERSION + 1,
                    ..s.header
                },
                ..s
            },
        ];
        for b in bad {
            assert!(AgentConfig::from_setup(&b).is_err(), "{b:?}");
        }
    }

    #[test]
    fn decisions_follow_the_protocol() {
        let mut a = Agent::new(config(named_policy("greedy"), 2));
        assert_eq!(
            a.decide(&obs(0, 0.0, 0, sample::NONE)).err(),
            Some(ArrivalError::NotRunning)
        );
        a.begin_run(&start(3));
        assert_eq!(
            a.decide(&obs(2, 0.0, 0, sample::NONE)).err(),
            Some(ArrivalError::WrongRun {
                expected: 3,
                got: 2
            })
        );
        let first = a
            .decide(&obs(3, 0.0, 0, sample::NONE))
            .map(|o| (o.next_cell(), o.evidence));
        // Uniform prior: the greedy factor is largest at the current cell, a loiter.
        assert_eq!(first, Ok((0, None)));
        assert_eq!(
            a.decide(&obs(3, 0.0, 0, sample::NONE)).err(),
            Some(ArrivalError::AlreadyStarted)
        );
        assert_eq!(
            a.decide(&obs(3, 4.5, 1, sample::NEGATIVE)).err(),
            Some(ArrivalError::UnexpectedCell {
                expected: 0,
                got: 1
            })
        );
        assert_eq!(
            a.decide(&obs(3, 4.5, 0, 7)).err(),
            Some(ArrivalError::BadSample(7))
        );
        let out = a
            .decide(&obs(3, 4.5, 0, sample::NEGATIVE))
            .map(|o| (o.next_cell(), o.evidence.map(|e| e.cell)));
        assert_eq!(out, Ok((1, Some(0))));
        assert_eq!(a.belief().counts(0), [0, 1]);
    }

    #[test]
    fn delivered_messages_are_checked_and_applied_at_the_next_decision() {
        let mut a = Agent::new(config(named_policy("greedy-fee"), 3));
        a.begin_run(&start(0));
        let ev = |sender, run, cell| {
            PeerMessage::Evidence(Evidence::new(
                Header::new(sender, 7, run, 0),
                0.0,
                cell,
                true,
            ))
        };
        assert_eq!(a.deliver(ev(0, 0, 3)), Err(Rejection::Uav));
        assert_eq!(a.deliver(ev(5, 0, 3)), Err(Rejection::Uav));
        assert_eq!(a.deliver(ev(1, 1, 3)), Err(Rejection::Run));
        assert_eq!(a.deliver(ev(1, 0, 20)), Err(Rejection::Cell));
        let mut wrong_version = ev(1, 0, 3);
        if let PeerMessage::Evidence(e) = &mut wrong_version {
            e.header.version = 0;
        }
        assert_eq!(a.deliver(wrong_version), Err(Rejection::Version));
        let mut long_plan = Plan::empty(Header::new(2, 7, 0, 0));
        long_plan.len = 65;
        assert_eq!(
            a.deliver(PeerMessage::Plan(long_plan)),
            Err(Rejection::PlanLength)
        );
        assert_eq!(a.deliver(ev(1, 0, 3)), Ok(Delivery::Accepted));
        assert_eq!(a.deliver(ev(1, 0, 4)), Err(Rejection::Duplicate));
        assert_eq!(
            a.belief().counts(3),
            [0, 0],
            "applied only at the next decision"
        );
        let mut plan = Plan::empty(Header::new(2, 7, 0, 0));
        plan.len = 1;
        plan.cells[0] = 3;
        assert_eq!(a.deliver(PeerMessage::Plan(plan)), Ok(Delivery::Accepted));
        // Sent at t = 0 by UAVs 1 and 2, after UAV 0's turn at t = 0: heard at its decision at 1 s.
        let next = a
            .decide(&obs(0, 1.0, 0, sample::NONE))
            .map(|o| o.next_cell());
        assert_eq!(a.belief().counts(3), [1, 0]);
        // Cell 3 holds a positive, but UAV 2 plans to sample it: FEE looks elsewhere.
        assert_eq!(next, Ok(0));
    }

    /// Issue 32: a restarted agent's subscriber took a replayed copy of a peer's latest message
    /// (it had missed the earlier ones while it was down), and its catch-up then asked for what
    /// came after it: the messages in between were never heard ("peer messages lost").
    #[test]
    fn a_message_past_a_gap_is_refused_so_a_catch_up_skips_nothing() {
        let mut a = Agent::new(config(named_policy("greedy-fee"), 3));
        a.begin_run(&start(0));
        let ev =
            |seq| PeerMessage::Evidence(Evidence::new(Header::new(1, 7, 0, seq), 0.0, 3, true));
        assert_eq!(a.deliver(ev(2)), Err(Rejection::OutOfOrder));
        assert_eq!(a.last_seq_from(1), None, "the catch-up asks from #0");
        for seq in 0..3 {
            assert_eq!(a.deliver(ev(seq)), Ok(Delivery::Accepted), "#{seq}");
        }
        assert_eq!(a.deliver(ev(2)), Err(Rejection::Duplicate));
        assert_eq!(a.deliver(ev(1)), Err(Rejection::OutOfOrder));
        assert_eq!(a.deliver(ev(4)), Err(Rejection::OutOfOrder));
        assert_eq!(a.last_seq_from(1), Some(2));
    }

    #[test]
    fn a_lost_uavs_plan_no_longer_counts_and_its_unacknowledged_messages_are_dropped() {
        let positive_at_3 =
            PeerMessage::Evidence(Evidence::new(Header::new(1, 7, 0, 0), 0.0, 3, true));
        let mut plan = Plan::empty(Header::new(2, 7, 0, 0));
        plan.len = 1;
        plan.cells[0] = 3;
        let next = |lost: bool| {
            let mut a = Agent::new(config(named_policy("greedy-fee"), 3));
            a.begin_run(&start(0));
            assert_eq!(a.deliver(positive_at_3), Ok(Delivery::Accepted));
            assert_eq!(a.deliver(PeerMessage::Plan(plan)), Ok(Delivery::Accepted));
            if lost {
                // UAV 2's last acknowledged message was seq 0: its plan counts no more, and
                // what it sent from seq 1 on (a decision that never completed) is not applied:
                // kept aside until a return says whose it is.
                a.peer_lost(2, 1);
                let late =
                    PeerMessage::Evidence(Evidence::new(Header::new(2, 7, 0, 1), 1.0, 9, true));
                assert_eq!(a.deliver(late), Ok(Delivery::Aside));
            }
            let next = a
                .decide(&obs(0, 1.0, 0, sample::NONE))
                .map(|o| o.next_cell());
            (next, a.belief().counts(9))
        };
        // UAV 2 plans to sample cell 3, so FEE looks elsewhere; lost, it will not: go there.
        assert_eq!(next(false), (Ok(0), [0, 0]));
        assert_eq!(next(true), (Ok(3), [0, 0]));
    }

    /// Regression of the flake of `hostile_messages_during_kills_and_restarts_change_nothing`
    /// ("peer messages lost due=4 expected=5"): the message of a decision that never completed
    /// shut out the restarted process's message of the same number, whether it came before the
    /// loss was told or was replayed after the return; and the restarted process's message
    /// was dropped when it came before its return was told.
    #[test]
    fn a_restarted_peers_messages_are_taken_and_its_dead_processs_are_not() {
        let evidence = |seq, incarnation, cell| {
            let header = Header {
                incarnation,
                ..Header::new(1, 7, 0, seq)
            };
            PeerMessage::Evidence(Evidence::new(header, 0.5, cell, true))
        };
        // The orphan (#1 of the first process) is taken before the loss is told.
        let mut a = Agent::new(config(named_policy("greedy"), 3));
        a.begin_run(&start(0));
        assert_eq!(a.deliver(evidence(0, 0, 1)), Ok(Delivery::Accepted));
        assert_eq!(a.deliver(evidence(1, 0, 2)), Ok(Delivery::Accepted));
        a.peer_lost(1, 1);
        assert_eq!(a.last_seq_from(1), Some(0), "#1 no longer counts");
        a.peer_back(1, 1);
        assert_eq!(a.deliver(evidence(1, 1, 3)), Ok(Delivery::Accepted));
        // The orphan is replayed after the return, before the restarted process's #1.
        let mut a = Agent::new(config(named_policy("greedy"), 3));
        a.begin_run(&start(0));
        assert_eq!(a.deliver(evidence(0, 0, 1)), Ok(Delivery::Accepted));
        a.peer_lost(1, 1);
        assert_eq!(a.deliver(evidence(1, 0, 2)), Ok(Delivery::Aside));
        assert_eq!(a.deliver(evidence(1, 0, 2)), Ok(Delivery::Aside));
        let aside = a.peer_back(1, 1);
        assert_eq!(aside, vec![evidence(1, 0, 2)], "kept aside once");
        for m in aside {
            assert_eq!(a.deliver(m), Ok(Delivery::Ignored), "the dead process's");
        }
        assert_eq!(a.deliver(evidence(1, 0, 2)), Ok(Delivery::Ignored));
        assert_eq!(a.deliver(evidence(1, 1, 3)), Ok(Delivery::Accepted));
        assert_eq!(a.deliver(evidence(2, 1, 4)), Ok(Delivery::Accepted));
        // The restarted process's #1 comes before its return is told (a receiver woken early
        // reads it first): kept aside, and taken once the return is told.
        let mut a = Agent::new(config(named_policy("greedy"), 3));
        a.begin_run(&start(0));
        assert_eq!(a.deliver(evidence(0, 0, 1)), Ok(Delivery::Accepted));
        a.peer_lost(1, 1);
        assert_eq!(a.deliver(evidence(1, 0, 2)), Ok(Delivery::Aside));
        // A malformed one is refused, not kept aside, so no flood of them pushes the real
        // one out.
        assert_eq!(a.deliver(evidence(1, 1, 1 << 30)), Err(Rejection::Cell));
        assert_eq!(a.deliver(evidence(1, 1, 3)), Ok(Delivery::Aside));
        let taken: Vec<_> = a
            .peer_back(1, 1)
            .into_iter()
            .map(|m| a.deliver(m))
            .collect();
        assert_eq!(taken, [Ok(Delivery::Ignored), Ok(Delivery::Accepted)]);
        assert_eq!(a.last_seq_from(1), Some(1));
        // What the first process sent before its loss still counts when it comes late (a
        // receiver that missed it): only numbers from the loss on are its orphans.
        let mut a = Agent::new(config(named_policy("greedy"), 3));
        a.begin_run(&start(0));
        a.peer_lost(1, 1);
        a.peer_back(1, 1);
        assert_eq!(a.deliver(evidence(0, 0, 1)), Ok(Delivery::Accepted));
    }

    #[test]
    fn the_radio_drops_what_is_out_of_range_and_holds_the_rest_until_it_is_due() {
        let mut c = config(named_policy("greedy"), 3);
        c.channel = ChannelParams {
            range_m: 250.0,
            latency_s: 10.0,
            ..ChannelParams::PERFECT
        };
        let mut a = Agent::new(c);
        a.begin_run(&start(0));
        // UAV 1 sends from cell 1 (100 m from this UAV at cell 0) and from cell 4 (400 m).
        let near = PeerMessage::Evidence(Evidence::new(Header::new(1, 7, 0, 0), 0.5, 1, true));
        let far = PeerMessage::Evidence(Evidence::new(Header::new(1, 7, 0, 1), 0.5, 4, true));
        // UAV 2 sends at 10.5 s, after this UAV's turn at 10.5 s: not heard by then.
        let later = PeerMessage::Evidence(Evidence::new(Header::new(2, 7, 0, 0), 10.5, 1, true));
        for m in [near, far, later] {
            assert_eq!(a.deliver(m), Ok(Delivery::Accepted));
        }
        assert_eq!(a.due_messages(1.0), 0, "held for the latency");
        assert_eq!(a.due_messages(10.5), 1, "the near one only");
        assert_eq!(
            a.due_messages(20.5),
            2,
            "and the later one 10 s after it was sent"
        );
        assert!(a.decide_expecting(&obs(0, 1.0, 0, sample::NONE), 0).is_ok());
        assert_eq!(a.belief().counts(1), [0, 0]);
        // A count other than the radio's is refused, and the refusal changes nothing.
        let resume = obs(0, 10.5, 0, sample::RESUME);
        assert_eq!(
            a.decide_expecting(&resume, 2).err(),
            Some(ArrivalError::Undelivered {
                due: 1,
                expected: 2
            })
        );
        assert_eq!(a.belief().counts(1), [0, 0]);
        assert_eq!(a.due_messages(10.5), 1);
        assert!(a.decide_expecting(&resume, 1).is_ok());
        assert_eq!(a.belief().counts(1), [1, 0]);
        assert_eq!(a.belief().counts(4), [0, 0]);
        assert_eq!(a.due_messages(1000.0), 1, "the later one, still held");
    }

    /// Regression: the multi-process engine drained peer messages queue by queue, so a batch came
    /// in another order than it was sent, and a cell that crossed p_sure in send order did not
    /// (ipc and inproc then disagreed on false confirmations). The agent now sorts each batch.
    #[test]
    fn a_batch_is_applied_in_send_order_whatever_the_delivery_order() {
        let sample = |sender: u32, seq: u64, t_s: f64, positive: u32| {
            PeerMessage::Evidence(Evidence::new(
                Header::new(sender, 7, 0, seq),
                t_s,
                3,
                positive != 0,
            ))
        };
        // Sent: three positives by UAV 1 (t = 1, 2, 3), then two negatives by UAV 2 (t = 4, 5).
        // In that order the posterior reaches 0.997 after the third positive, then falls to 0.77.
        let sent = [
            sample(1, 0, 1.0, 1),
            sample(1, 1, 2.0, 1),
            sample(1, 2, 3.0, 1),
            sample(2, 0, 4.0, 0),
            sample(2, 1, 5.0, 0),
        ];
        let mut confirmed = Vec::new();
        // A transport keeps each sender's order (iceoryx2 is FIFO per publisher) but may interleave
        // senders in any way.
        for order in [[0, 1, 2, 3, 4], [3, 4, 0, 1, 2], [3, 0, 4, 1, 2]] {
            let mut a = Agent::new(config(named_policy("greedy"), 3));
            a.begin_run(&start(0));
            for i in order {
                a.deliver(sent[i]).unwrap_or_else(|e| panic!("{e}"));
            }
            let cells: Vec<u32> = a
                .decide(&obs(0, 6.0, 0, sample::NONE))
                .map(|o| o.confirmations.iter().map(|c| c.cell).collect())
                .unwrap_or_default();
            confirmed.push(cells);
        }
        assert_eq!(confirmed, vec![vec![3], vec![3], vec![3]]);
    }

    /// Issue 15: odds-time-pair announces its pair, and both cells of another UAV's pair are
    /// left to it (with only the first claimed, UAV 1 would fly to cell 1).
    #[test]
    fn a_pair_is_announced_and_both_of_its_cells_are_claims_until_its_uav_is_lost() {
        let uav = |id| {
            let mut a = Agent::new(AgentConfig {
                uav_id: id,
                ..config(named_policy("odds-time-pair"), 2)
            });
            a.begin_run(&start(0));
            a
        };
        let mut a0 = uav(0);
        // Uniform prior from cell 0 (5 x 4): the loiter, 1 and 5 tie on one sample; the loiter
        // (first candidate) then 1.
        let plan0 = a0
            .decide(&obs(0, 0.0, 0, sample::NONE))
            .map(|o| o.plan)
            .unwrap_or_else(|e| panic!("{e:?}"));
        assert_eq!(plan0.cells(), [0, 1]);
        let mut a1 = uav(1);
        assert!(a1.deliver(PeerMessage::Plan(plan0)).is_ok());
        let plan1 = a1
            .decide(&obs(0, 0.0, 0, sample::NONE))
            .map(|o| o.plan.cells().to_vec())
            .unwrap_or_default();
        assert_eq!(plan1, [5, 6]);
        // UAV 0 lost after that plan: its claims are released. From 5 (0, 1) after a negative
        // there, 0, 6 and 10 tie on one sample: 0 then 1 (with the claims kept: 6 then 7).
        a1.peer_lost(0, plan0.header.seq + 1);
        let plan1 = a1
            .decide(&obs(0, 4.5, 5, sample::NEGATIVE))
            .map(|o| o.plan.cells().to_vec())
            .unwrap_or_default();
        assert_eq!(plan1, [0, 1]);
    }

    #[test]
    fn planned_announces_its_remaining_route_and_replans_every_n() {
        let mut a = Agent::new(config(named_policy("planned"), 1));
        a.begin_run(&start(0));
        let plan0: Vec<u32> = a
            .decide(&obs(0, 0.0, 0, sample::NONE))
            .map(|o| o.plan.cells().to_vec())
            .unwrap_or_default();
        assert_eq!(plan0.len(), 4);
        let plan1: Vec<u32> = a
            .decide(&obs(0, 1.0, plan0[0], sample::NEGATIVE))
            .map(|o| o.plan.cells().to_vec())
            .unwrap_or_default();
        assert_eq!(plan1, plan0[1..], "after one waypoint the rest of the plan");
        let plan2: Vec<u32> = a
            .decide(&obs(0, 2.0, plan0[1], sample::NEGATIVE))
            .map(|o| o.plan.cells().to_vec())
            .unwrap_or_default();
        assert_eq!(plan2.len(), 4, "replanned after replan_every = 2 waypoints");
    }
}
