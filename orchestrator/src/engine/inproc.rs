//! The in-process engine: every agent state machine lives in this process.

use arson_agents::agent::{ArrivalError, Rejection};
use arson_agents::{Agent, Outbox};
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart};

use super::Fleet;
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
}

impl InprocFleet {
    /// The agents of experiment `cfg`.
    pub fn new(cfg: &RunConfig) -> Self {
        let id = cfg.experiment_id();
        Self {
            agents: (0..cfg.agents)
                .map(|u| Agent::new(cfg.agent_config(u, id)))
                .collect(),
        }
    }

    /// The agents.
    pub fn agents(&self) -> &[Agent] {
        &self.agents
    }
}

impl Fleet for InprocFleet {
    type Error = InprocError;

    fn begin_run(&mut self, start: &RunStart) -> Result<(), InprocError> {
        self.agents.iter_mut().for_each(|a| a.begin_run(start));
        Ok(())
    }

    fn deliver(&mut self, receiver: u32, msg: &PeerMessage) -> Result<(), InprocError> {
        self.agents[receiver as usize]
            .deliver(*msg)
            .map_err(|source| InprocError::Deliver {
                uav: receiver,
                source,
            })
    }

    fn decide(&mut self, uav: u32, obs: &Observation, out: &mut Outbox) -> Result<(), InprocError> {
        let outbox = self.agents[uav as usize]
            .decide(obs)
            .map_err(|source| InprocError::Decide { uav, source })?;
        out.clone_from(outbox);
        Ok(())
    }
}
