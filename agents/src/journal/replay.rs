//! The replay of a journal's records on a fresh agent: the restart of an agent process.

use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart};
use arson_protocol::{Header, MAX_FIRES, ORCHESTRATOR_ID};

use super::Record;
use crate::agent::{Agent, ArrivalError, Delivery};
use crate::config::AgentConfig;
use crate::journaled::JournaledMessage;

/// Why a journal could not be replayed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The journal does not start with the run's start.
    #[error("the journal is not of experiment {experiment_id:#x}, run {run}")]
    OtherRun {
        /// The experiment expected.
        experiment_id: u64,
        /// The run expected.
        run: u32,
    },
    /// The journal's run start tells a fire off the agent's grid (a journal not of this
    /// agent, or written by hand).
    #[error("the journal's run start tells fire cell {cell}, off the grid")]
    FireOffTheGrid {
        /// The cell.
        cell: u32,
    },
    /// Fewer decisions are journaled than the orchestrator saw completed.
    #[error("the journal holds {found} decisions, the orchestrator saw {expected} complete")]
    MissingDecisions {
        /// Journaled.
        found: u64,
        /// Completed.
        expected: u64,
    },
    /// A checkpoint could not be restored, or is of more decisions than completed.
    #[error("checkpoint of {decisions} decisions: {why}")]
    Checkpoint {
        /// The checkpoint's decisions.
        decisions: u64,
        /// Why it cannot be used.
        why: String,
    },
    /// A journaled decision was refused on replay (the journal does not fit this agent).
    #[error("decision {index} of the journal was refused on replay: {source}")]
    Refused {
        /// Which decision (0-based).
        index: u64,
        /// Why.
        source: ArrivalError,
    },
}

/// An agent rebuilt from its journal.
#[derive(Debug)]
pub struct Replayed {
    /// The agent, as after its last completed decision, with the messages delivered since then
    /// waiting in its inbox.
    pub agent: Agent,
    /// The records that remain true (the run start, every delivery and notice, and the completed
    /// decisions); the journal is rewritten with them.
    pub records: Vec<Record>,
    /// What the agent published in the replayed decisions after its last checkpoint (or all
    /// of them), in order (it serves them to others).
    pub published: Vec<PeerMessage>,
    /// The messages delivered to it after its last checkpoint (or all of them), in order.
    pub received: Vec<PeerMessage>,
    /// The messages its last checkpoint kept for others (every sender).
    pub kept: Vec<PeerMessage>,
    /// Decisions of its last checkpoint (0 without one).
    pub checkpoint_decisions: u64,
    /// Time of its last completed decision, seconds (0 before any).
    pub last_decision_t_s: f64,
}

/// Starts the replay's run: from the journal's run start, which must be of `start`'s run (its
/// fires as the journal has them), or from `start` when the journal is empty and no decision
/// completed.
fn begin(
    agent: &mut Agent,
    out: &mut Replayed,
    start: &RunStart,
    first: Option<&Record>,
    completed_decisions: u64,
) -> Result<(), ReplayError> {
    let (experiment_id, run) = (start.header.experiment_id, start.header.run);
    let rs = match first {
        Some(
            record @ Record::RunStart {
                experiment_id: e,
                run: r,
                run_seed,
                fires,
            },
        ) if *e == experiment_id && *r == run && *run_seed == start.run_seed => {
            let mut rs = *start;
            let n = fires.len().min(MAX_FIRES);
            rs.n_fires = n as u32;
            rs.fires[..n].copy_from_slice(&fires[..n]);
            out.records.push(record.clone());
            rs
        }
        None if completed_decisions == 0 => {
            out.records.push(Record::run_start(start));
            *start
        }
        _ => return Err(ReplayError::OtherRun { experiment_id, run }),
    };
    if let Some(cell) = agent.fire_off_the_grid(&rs) {
        return Err(ReplayError::FireOffTheGrid { cell });
    }
    agent.begin_run(&rs);
    Ok(())
}

impl Replayed {
    /// The state after the checkpoint `record` of `at` decisions: what was published and
    /// received before it is in it, its store is what the UAV kept, and of the records only the
    /// run start, the checkpoint before this one and this one stay true.
    fn take_checkpoint(
        &mut self,
        record: &Record,
        at: u64,
        t_s: f64,
        store: &[JournaledMessage],
        experiment_id: u64,
        run: u32,
    ) {
        self.last_decision_t_s = t_s;
        self.published.clear();
        self.received.clear();
        self.kept = store
            .iter()
            .map(|m| m.message(experiment_id, run))
            .collect();
        self.checkpoint_decisions = at;
        let previous = self
            .records
            .iter()
            .rposition(|r| matches!(r, Record::Checkpoint { .. }))
            .map(|i| self.records[i].clone());
        self.records.truncate(1);
        self.records.extend(previous);
        self.records.push(record.clone());
    }
}

/// Replays `records` on a fresh agent of `config` for run `start`: every delivery and notice, and
/// the first `completed_decisions` decisions (a journaled decision beyond those never completed:
/// its inputs stay, the decision itself is taken again).
pub fn replay(
    config: AgentConfig,
    start: &RunStart,
    records: &[Record],
    completed_decisions: u64,
) -> Result<Replayed, ReplayError> {
    let (experiment_id, run) = (start.header.experiment_id, start.header.run);
    let other_run = ReplayError::OtherRun { experiment_id, run };
    let mut agent = Agent::new(config.clone());
    let mut out = Replayed {
        agent: Agent::new(config.clone()),
        records: Vec::with_capacity(records.len()),
        published: Vec::new(),
        received: Vec::new(),
        kept: Vec::new(),
        checkpoint_decisions: 0,
        last_decision_t_s: 0.0,
    };
    begin(
        &mut agent,
        &mut out,
        start,
        records.first(),
        completed_decisions,
    )?;
    let mut decisions = 0u64;
    // Past a decision that did not complete: what it published is dropped (taken again, it
    // publishes the same).
    let mut incomplete = false;
    // The first record was the run start, unless the journal was empty.
    let rest = records.get(1..).unwrap_or(&[]);
    for r in rest {
        match r {
            Record::RunStart { .. } => return Err(other_run),
            Record::Delivered(m) => {
                let msg = m.message(experiment_id, run);
                if agent.deliver(msg) == Ok(Delivery::Accepted) {
                    out.received.push(msg);
                    out.records.push(r.clone());
                }
            }
            Record::PeerLost {
                uav,
                first_invalid_seq,
            } => {
                agent.peer_lost(*uav, *first_invalid_seq);
                out.records.push(r.clone());
            }
            Record::PeerBack { uav, incarnation } => {
                // Nothing is aside in a replayed agent: what the live one took was journaled.
                agent.peer_back(*uav, *incarnation);
                out.records.push(r.clone());
            }
            Record::Published(m) => {
                if !incomplete {
                    // The state machine stamps no incarnation: what the decision published
                    // is kept as its process sent it, so that what others are given of it
                    // again is what they were given then.
                    let sent = m.message(experiment_id, run);
                    let h = *sent.header();
                    if let Some(p) = out
                        .published
                        .iter_mut()
                        .rev()
                        .take(2)
                        .find(|p| p.header().sender == h.sender && p.header().seq == h.seq)
                    {
                        *p = p.sent_by(h.incarnation);
                    }
                    out.records.push(r.clone());
                }
            }
            Record::Checkpoint {
                decisions: at,
                t_s,
                state,
                store,
            } => {
                if *at > completed_decisions {
                    return Err(ReplayError::Checkpoint {
                        decisions: *at,
                        why: format!(
                            "the orchestrator saw only {completed_decisions} decisions complete"
                        ),
                    });
                }
                agent =
                    Agent::restore(config.clone(), state).map_err(|e| ReplayError::Checkpoint {
                        decisions: *at,
                        why: e.to_string(),
                    })?;
                decisions = *at;
                incomplete = false;
                out.take_checkpoint(r, *at, *t_s, store, experiment_id, run);
            }
            Record::Decide {
                seq,
                t_s,
                cell,
                sample,
            } => {
                if decisions == completed_decisions {
                    incomplete = true;
                    continue;
                }
                let obs = Observation {
                    header: Header::new(ORCHESTRATOR_ID, experiment_id, run, *seq),
                    t_s: *t_s,
                    cell: *cell,
                    sample: *sample,
                };
                let outbox = agent.decide(&obs).map_err(|source| ReplayError::Refused {
                    index: decisions,
                    source,
                })?;
                if let Some(e) = outbox.evidence {
                    out.published.push(PeerMessage::Evidence(e));
                }
                out.published.push(PeerMessage::Plan(outbox.plan));
                decisions += 1;
                out.last_decision_t_s = *t_s;
                out.records.push(r.clone());
            }
        }
    }
    if decisions < completed_decisions {
        return Err(ReplayError::MissingDecisions {
            found: decisions,
            expected: completed_decisions,
        });
    }
    out.agent = agent;
    Ok(out)
}
