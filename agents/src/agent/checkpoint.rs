//! The agent's state as bytes, for the checkpoints of its journal: everything a run changes
//! (belief, future evidence, policy and its random stream, route, radio, sequence numbers), not
//! what the configuration rebuilds (grid, offset table) nor a decision's scratch.

use std::collections::VecDeque;

use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::channel::SendQueue;
use serde::{Deserialize, Serialize};

use super::Agent;
use crate::belief::Belief;
use crate::config::AgentConfig;
use crate::fee::FutureEvidence;
use crate::journaled::JournaledMessage;
use crate::policy::odds_time::CLAIM_DEPTH;

/// Why checkpoint bytes could not be made into an agent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    /// The bytes do not decode.
    #[error("the checkpoint does not decode: {0}")]
    Decode(String),
    /// The checkpoint is of another UAV, experiment or configuration.
    #[error("the checkpoint is not of this agent: {0}")]
    Other(&'static str),
}

/// What a run changes in an [`Agent`].
#[derive(Serialize, Deserialize)]
struct State {
    uav_id: u32,
    experiment_id: u64,
    belief: Belief,
    fee: Option<FutureEvidence>,
    /// The policy's name and its own state ([`crate::policy::DynPolicy::save`]).
    policy: String,
    policy_state: Vec<u8>,
    run: Option<u32>,
    started: bool,
    position: u32,
    route: VecDeque<u32>,
    held: Vec<JournaledMessage>,
    run_seed: u64,
    track: Vec<(f64, u32)>,
    send_queue: SendQueue,
    last_seq: Vec<Option<u64>>,
    lost: Vec<Option<u64>>,
    back: Vec<Option<(u64, u32)>>,
    aside: Vec<JournaledMessage>,
    claims: Vec<Option<u32>>,
    digest: u64,
    seq: u64,
}

impl Agent {
    /// The agent's state as bytes: [`Agent::restore`] of them (with the same configuration)
    /// gives an agent that decides exactly as this one would from here on.
    pub fn checkpoint(&self) -> Result<Vec<u8>, RestoreError> {
        let state = State {
            uav_id: self.config.uav_id,
            experiment_id: self.config.experiment_id,
            belief: self.belief.clone(),
            fee: self.fee.clone(),
            policy: self.config.policy.name().to_string(),
            policy_state: self
                .policy
                .save()
                .map_err(|e| RestoreError::Decode(e.to_string()))?,
            run: self.run,
            started: self.started,
            position: self.position,
            route: self.route.clone(),
            held: self.held.iter().map(JournaledMessage::new).collect(),
            run_seed: self.run_seed,
            track: self.track.clone(),
            send_queue: self.send_queue.clone(),
            last_seq: self.last_seq.clone(),
            lost: self.lost.clone(),
            back: self.back.clone(),
            aside: self.aside.iter().map(JournaledMessage::new).collect(),
            claims: self.claims.clone(),
            digest: self.digest,
            seq: self.seq,
        };
        postcard::to_stdvec(&state).map_err(|e| RestoreError::Decode(e.to_string()))
    }

    /// The agent of `config` in the state of [`Agent::checkpoint`]'s `bytes`.
    pub fn restore(config: AgentConfig, bytes: &[u8]) -> Result<Agent, RestoreError> {
        let s: State =
            postcard::from_bytes(bytes).map_err(|e| RestoreError::Decode(e.to_string()))?;
        let agents = config.agents as usize;
        if s.uav_id != config.uav_id || s.experiment_id != config.experiment_id {
            return Err(RestoreError::Other("another UAV or experiment"));
        }
        if s.belief.cells() != config.grid.cells() {
            return Err(RestoreError::Other("another grid"));
        }
        if [
            s.last_seq.len(),
            s.lost.len(),
            s.back.len(),
            s.claims.len() / CLAIM_DEPTH,
        ] != [agents; 4]
            || !s.claims.len().is_multiple_of(CLAIM_DEPTH)
        {
            return Err(RestoreError::Other("another number of UAVs"));
        }
        if s.policy != config.policy.name() || s.fee.is_some() != config.policy.uses_fee() {
            return Err(RestoreError::Other("another policy"));
        }
        let run = s.run.ok_or(RestoreError::Other("no run under way"))?;
        let map = config.prior_map.clone();
        let mut agent = Agent::new(config);
        agent.belief = s.belief;
        agent.belief.attach_prior_map(map);
        agent.fee = s.fee;
        agent
            .policy
            .load(&s.policy_state)
            .map_err(|e| RestoreError::Decode(format!("the {} policy: {e}", s.policy)))?;
        agent.run = s.run;
        agent.started = s.started;
        agent.position = s.position;
        agent.route = s.route;
        agent.held = s
            .held
            .iter()
            .map(|m| m.message(agent.config.experiment_id, run))
            .collect::<Vec<PeerMessage>>();
        agent.run_seed = s.run_seed;
        agent.track = s.track;
        agent.send_queue = s.send_queue;
        agent.last_seq = s.last_seq;
        agent.lost = s.lost;
        agent.back = s.back;
        agent.aside = s
            .aside
            .iter()
            .map(|m| m.message(agent.config.experiment_id, run))
            .collect();
        agent.claims = s.claims;
        agent.digest = s.digest;
        agent.seq = s.seq;
        Ok(agent)
    }

    /// The sequence number of this UAV's next message.
    pub fn next_seq(&self) -> u64 {
        self.seq
    }
}

#[cfg(test)]
mod tests {
    use crate::policy::{Policy, registry};
    use arson_protocol::channel::ChannelParams;
    use arson_protocol::orchestrator_to_agent::{Observation, RunStart, sample};

    fn named_policy(name: &str) -> Policy {
        registry::find(name).unwrap_or_else(|| panic!("no policy {name}"))
    }

    use arson_protocol::{Header, MAX_FIRES, ORCHESTRATOR_ID};

    use super::*;
    use crate::belief::SensorModel;
    use crate::config::{PlannerParams, PsoParams};
    use crate::grid::Grid;

    fn config(policy: Policy, uav_id: u32, channel: ChannelParams) -> AgentConfig {
        AgentConfig {
            experiment_id: 7,
            uav_id,
            agents: 3,
            grid: Grid {
                a: 5,
                b: 4,
                cell_m: 100.0,
            },
            model: SensorModel {
                p_tp: 0.75,
                p_fp: 0.1,
                prior: 0.05,
                p_sure: 0.95,
            },
            policy,
            planner: PlannerParams {
                plan_len: 4,
                replan_every: 2,
                pso: PsoParams {
                    particles: 6,
                    iterations: 4,
                    ..PsoParams::default()
                },
            },
            channel,
            prior_map: None,
            circle_m: 100.0,
        }
    }

    /// Three UAVs taking turns (UAV `u` decides at `round + u / 10` seconds), every message
    /// handed to the others at once, samples from a fixed hash; with `split`, every agent is
    /// replaced by the restore of its checkpoint before round `split`. Returns every outbox as
    /// `(uav, next cell, digest, plan cells)`.
    fn drive(
        policy: Policy,
        channel: ChannelParams,
        split: Option<usize>,
    ) -> Vec<(u32, u32, u64, Vec<u32>)> {
        let mut agents: Vec<Agent> = (0..3)
            .map(|u| Agent::new(config(policy, u, channel)))
            .collect();
        let start = RunStart {
            header: Header::new(ORCHESTRATOR_ID, 7, 2, 0),
            run_seed: 99,
            n_fires: 1,
            slot: 0,
            fires: [7; MAX_FIRES],
        };
        agents.iter_mut().for_each(|a| a.begin_run(&start));
        let mut next = [0u32; 3];
        let mut seen = Vec::new();
        for round in 0..60 {
            if split == Some(round) {
                for a in &mut agents {
                    let bytes = a.checkpoint().unwrap_or_else(|e| panic!("encodes: {e:?}"));
                    *a = Agent::restore(a.config().clone(), &bytes)
                        .unwrap_or_else(|e| panic!("restores: {e:?}"));
                }
            }
            for u in 0..3 {
                let mix = arson_protocol::keys::mix64((round as u64) << 8 | u as u64);
                let sample = match (round, mix % 4) {
                    (0, _) => sample::NONE,
                    (_, 0) => sample::POSITIVE,
                    _ => sample::NEGATIVE,
                };
                let obs = Observation {
                    header: Header::new(ORCHESTRATOR_ID, 7, 2, round as u64),
                    t_s: round as f64 + f64::from(u) / 10.0,
                    cell: next[u as usize],
                    sample,
                };
                let out = agents[u as usize]
                    .decide(&obs)
                    .unwrap_or_else(|e| panic!("decides: {e:?}"))
                    .clone();
                next[u as usize] = out.next_cell();
                seen.push((
                    u,
                    out.next_cell(),
                    out.belief_digest,
                    out.plan.cells().to_vec(),
                ));
                let msgs: Vec<PeerMessage> = out
                    .evidence
                    .map(PeerMessage::Evidence)
                    .into_iter()
                    .chain([PeerMessage::Plan(out.plan)])
                    .collect();
                for (v, other) in agents.iter_mut().enumerate() {
                    if v as u32 != u {
                        for m in &msgs {
                            other
                                .deliver(*m)
                                .unwrap_or_else(|e| panic!("accepted: {e:?}"));
                        }
                    }
                }
            }
        }
        seen
    }

    #[test]
    fn a_restored_checkpoint_decides_exactly_as_the_agent_would_have() {
        let limited = ChannelParams {
            drop_p: 0.3,
            range_m: 250.0,
            latency_s: 2.5,
            bandwidth_per_s: 1.5,
            queue_len: 2,
            reserved: 0,
        };
        for policy in crate::policy::registry::policies() {
            for channel in [ChannelParams::PERFECT, limited] {
                let whole = drive(policy, channel, None);
                for split in [1, 17, 40] {
                    assert_eq!(
                        drive(policy, channel, Some(split)),
                        whole,
                        "{policy:?}, {channel:?}, restored before round {split}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_checkpoint_of_another_agent_or_garbage_is_refused() {
        let mut a = Agent::new(config(
            named_policy("greedy-fee"),
            1,
            ChannelParams::PERFECT,
        ));
        let before_run = a.checkpoint().unwrap_or_else(|e| panic!("encodes: {e:?}"));
        let c = a.config().clone();
        assert!(matches!(
            Agent::restore(c.clone(), &before_run),
            Err(RestoreError::Other(_))
        ));
        a.begin_run(&RunStart {
            header: Header::new(ORCHESTRATOR_ID, 7, 0, 0),
            run_seed: 1,
            n_fires: 0,
            slot: 0,
            fires: [0; MAX_FIRES],
        });
        let bytes = a.checkpoint().unwrap_or_else(|e| panic!("encodes: {e:?}"));
        assert!(Agent::restore(c.clone(), &bytes).is_ok());
        let other_uav = AgentConfig {
            uav_id: 2,
            ..c.clone()
        };
        assert!(Agent::restore(other_uav, &bytes).is_err());
        let other_policy = AgentConfig {
            policy: named_policy("greedy"),
            ..c.clone()
        };
        assert!(Agent::restore(other_policy, &bytes).is_err());
        assert!(matches!(
            Agent::restore(c.clone(), &bytes[..bytes.len() / 2]),
            Err(RestoreError::Decode(_))
        ));
    }
}
