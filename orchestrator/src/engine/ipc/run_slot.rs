//! What the fleet knows of the run in one slot of the agents' runs in flight.

use std::collections::VecDeque;
use std::time::Instant;

use arson_protocol::agent_to_orchestrator::{Reply, reply};
use arson_protocol::rejection::KINDS;

/// What the fleet knows of the run in one slot of the agents' runs in flight.
#[derive(Debug)]
pub(super) struct RunSlot {
    /// The run (0-based).
    pub(super) run: u32,
    /// Per UAV: the time of the decision it was dispatched for and has not been collected.
    pub(super) dispatched: Vec<Option<f64>>,
    /// Per UAV: this run's replies read and not yet taken.
    pub(super) early: Vec<VecDeque<Reply>>,
    /// The run's [`Fleet::keep_from`] mark, told with every `DECIDE`.
    pub(super) keep_from_t_s: f64,
    /// Agents found dead that this run's loop has not yet been told of.
    pub(super) noticed: Vec<u32>,
    /// UAVs lost in this run, until a restart takes them up again or the run ends: by a
    /// scheduled loss in this run alone (their processes kept for the other runs in flight,
    /// told to `FORGET` it), or found dead (a process started again for another run holds
    /// nothing of this one, and is told to `FORGET` it too).
    pub(super) lost: Vec<u32>,
    /// What the agents reported refusing with this run's decisions, not yet taken.
    pub(super) rejected: [u64; KINDS],
    /// The UAV whose decision the run waits for, and since when.
    pub(super) waiting: Option<(u32, Instant)>,
}

impl RunSlot {
    pub(super) fn new(agents: usize) -> Self {
        Self {
            run: 0,
            dispatched: vec![None; agents],
            early: vec![VecDeque::new(); agents],
            keep_from_t_s: f64::NEG_INFINITY,
            noticed: Vec::new(),
            lost: Vec::new(),
            rejected: [0; KINDS],
            waiting: None,
        }
    }

    /// Whether `early[uav]` holds a whole answer: a decision's last reply, or a refusal.
    pub(super) fn has_answer(&self, uav: u32) -> bool {
        self.early
            .get(uav as usize)
            .is_some_and(|q| q.iter().any(|r| r.kind != reply::DECISION || r.more == 0))
    }
}
