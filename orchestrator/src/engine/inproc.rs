//! The in-process engine: every agent state machine lives in this process.
//!
//! Every broadcast reaches every other agent object's radio at once (as every agent process hears
//! the peer topic); the radios apply the channel. A lost UAV's agent object is kept as it was, as
//! the journal of an agent process would keep it; a restart just lets it decide again, after every
//! message sent to it meanwhile. The multi-process engine rebuilds the same state from the
//! journal and the catch-up, so both engines agree.

use arson_agents::agent::{ArrivalError, Rejection};
use arson_agents::{Agent, Outbox};
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart};

use arson_protocol::rejection::KINDS;

use super::{Fleet, Outcome, Resume};
use crate::config::RunConfig;

/// What went wrong inside the in-process engine: always a bug, never bad input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InprocError {
    /// An agent refused a decision call.
    #[error("UAV {uav} refused to decide: {source}")]
    Decide {
        /// The UAV.
        uav: u32,
        /// Why.
        source: ArrivalError,
    },
    /// An agent's radio and the event loop disagree about what the channel delivered.
    #[error("UAV {uav} holds {due} delivered messages, the channel delivered {expected}")]
    Channel {
        /// The UAV.
        uav: u32,
        /// Messages its radio counts as delivered.
        due: u64,
        /// Messages the loop counts as delivered.
        expected: u64,
    },
    /// A decision was collected that was not dispatched.
    #[error("UAV {uav}: a decision was taken that was never asked for")]
    NotDispatched {
        /// The UAV.
        uav: u32,
    },
    /// A check of the event loop failed.
    #[error(transparent)]
    Loop(#[from] crate::engine::LoopError),
    /// An agent refused a delivered message.
    #[error("UAV {uav} refused a message: {source}")]
    Deliver {
        /// The UAV.
        uav: u32,
        /// Why.
        source: Rejection,
    },
}

/// M agents in this process.
#[derive(Debug, Clone)]
pub struct InprocFleet {
    agents: Vec<Agent>,
    /// Per UAV: the observation it was dispatched for and the messages it is to take.
    dispatched: Vec<Option<(Observation, u64)>>,
}

impl InprocFleet {
    /// The agents of experiment `cfg`.
    pub fn new(cfg: &RunConfig) -> Self {
        let id = cfg.experiment_id();
        Self {
            agents: (0..cfg.agents)
                .map(|u| Agent::new(cfg.agent_config(u, id)))
                .collect(),
            dispatched: vec![None; cfg.agents as usize],
        }
    }

    /// The fleet of these agents (one per UAV, in id order).
    pub(crate) fn of_agents(agents: Vec<Agent>) -> Self {
        Self {
            dispatched: vec![None; agents.len()],
            agents,
        }
    }

    /// The agents.
    pub fn agents(&self) -> &[Agent] {
        &self.agents
    }

    /// UAV `uav`'s agent, to change.
    pub(crate) fn agent_mut(&mut self, uav: u32) -> Option<&mut Agent> {
        self.agents.get_mut(uav as usize)
    }

    /// The observation `uav` was dispatched for and the messages it is to take, taken.
    pub(crate) fn take_dispatched(&mut self, uav: u32) -> Option<(Observation, u64)> {
        self.dispatched.get_mut(uav as usize).and_then(Option::take)
    }

    /// Forgets every decision dispatched and not collected.
    pub(crate) fn forget_dispatched(&mut self) {
        self.dispatched.fill(None);
    }
}

impl Fleet for InprocFleet {
    type Error = InprocError;

    fn begin_run(&mut self, start: &RunStart) -> Result<(), InprocError> {
        self.agents.iter_mut().for_each(|a| a.begin_run(start));
        Ok(())
    }

    fn broadcast(&mut self, msg: &PeerMessage) -> Result<(), InprocError> {
        let sender = msg.header().sender;
        for (receiver, agent) in self.agents.iter_mut().enumerate() {
            if receiver as u32 == sender {
                continue;
            }
            // Accepted or ignored (a lost UAV's unacknowledged messages; in this engine every
            // decision completes, so there are none) alike: only a refusal is an error.
            agent.deliver(*msg).map_err(|source| InprocError::Deliver {
                uav: receiver as u32,
                source,
            })?;
        }
        Ok(())
    }

    fn dispatch(
        &mut self,
        uav: u32,
        obs: &Observation,
        expected: u64,
    ) -> Result<Outcome, InprocError> {
        self.dispatched[uav as usize] = Some((*obs, expected));
        Ok(Outcome::Done)
    }

    async fn collect(&mut self, uav: u32, out: &mut Outbox) -> Result<Outcome, InprocError> {
        let Some((obs, expected)) = self.dispatched[uav as usize].take() else {
            return Err(InprocError::NotDispatched { uav });
        };
        let obs = &obs;
        // The agent's radio and the loop's view of the channel must agree, as under ipc.
        let outbox = self.agents[uav as usize]
            .decide_expecting(obs, expected)
            .map_err(|source| match source {
                ArrivalError::Undelivered { due, expected } => {
                    InprocError::Channel { uav, due, expected }
                }
                source => InprocError::Decide { uav, source },
            })?;
        out.clone_from(outbox);
        Ok(Outcome::Done)
    }

    fn kill(&mut self, _uav: u32) -> Result<(), InprocError> {
        Ok(())
    }

    fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), InprocError> {
        for (i, a) in self.agents.iter_mut().enumerate() {
            if i as u32 != lost {
                a.peer_lost(lost, first_invalid_seq);
            }
        }
        Ok(())
    }

    async fn restart(&mut self, _uav: u32, _resume: &Resume) -> Result<Outcome, InprocError> {
        Ok(Outcome::Done)
    }

    fn peer_back(&mut self, uav: u32, incarnation: u32) -> Result<(), InprocError> {
        for (i, a) in self.agents.iter_mut().enumerate() {
            if i as u32 != uav {
                // In-process nothing comes before its return is told: nothing is aside.
                for msg in a.peer_back(uav, incarnation) {
                    let _ = a.deliver(msg);
                }
            }
        }
        Ok(())
    }

    /// One process, never restarted: 0.
    fn incarnation(&self, _uav: u32) -> u32 {
        0
    }

    fn take_lost(&mut self) -> Vec<u32> {
        Vec::new()
    }

    fn take_rejected(&mut self) -> [u64; KINDS] {
        [0; KINDS]
    }
}
