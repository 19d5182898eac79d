//! The validated parameters one agent runs with ([`AgentConfig`]), made from the experiment's
//! [`Setup`] message, which is checked again here because the wire may carry anything.

use arson_protocol::channel::ChannelParams;
use arson_protocol::orchestrator_to_agent::{PolicyName, Setup};
use arson_protocol::params::ParamError;
use arson_protocol::{Header, MAX_AGENTS, PROTOCOL_VERSION};

use std::sync::Arc;

use crate::belief::SensorModel;
use crate::grid::Grid;
pub use crate::policy::{PlannerParams, PsoParams};
use crate::policy::{Policy, PolicyLimit, PolicyParams, registry};
use crate::prior::{PriorMap, PriorMapError};

/// The validated experiment parameters one agent runs with.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// Identifies the experiment; copied into every header.
    pub experiment_id: u64,
    /// This UAV's id, `0..agents`.
    pub uav_id: u32,
    /// Number of UAVs `M`.
    pub agents: u32,
    /// The grid.
    pub grid: Grid,
    /// Sensor and belief thresholds.
    pub model: SensorModel,
    /// The policy.
    pub policy: Policy,
    /// The plan's length, replanning and the particle swarm (planned policies).
    pub planner: PlannerParams,
    /// The radio link between UAVs.
    pub channel: ChannelParams,
    /// Loiter circle length `d_circle`, metres.
    pub circle_m: f64,
    /// The per-cell prior (`None`: every cell at `model.prior`). Over the wire it follows the
    /// setup in [`arson_protocol::orchestrator_to_agent::PriorChunk`]s.
    pub prior_map: Option<Arc<PriorMap>>,
}

/// Why a [`Setup`] was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The header's protocol version is not [`PROTOCOL_VERSION`].
    #[error("protocol version {got} is not supported (this agent speaks {PROTOCOL_VERSION})")]
    Version {
        /// The version received.
        got: u32,
    },
    /// The policy's name is not one this agent's registry holds (the agent was built without
    /// it: an agent of a program that registers more policies runs them).
    #[error("this agent has no policy {name:?} (it has {known})")]
    UnknownPolicy {
        /// The name received, as printable text.
        name: String,
        /// The names it has, comma-separated.
        known: String,
    },
    /// The policy does not allow this experiment.
    #[error("policy {policy}: {limit}")]
    PolicyLimit {
        /// The policy.
        policy: &'static str,
        /// Its limit, broken.
        limit: PolicyLimit,
    },
    /// The per-cell prior map is not valid for this setup.
    #[error("prior map: {0}")]
    PriorMap(#[from] PriorMapError),
    /// The map's largest prior is not below the confirmation threshold.
    #[error("prior map: the largest prior {max} is not below p_sure = {p_sure}")]
    PriorAboveSure {
        /// The largest prior of the map.
        max: f64,
        /// The confirmation threshold.
        p_sure: f64,
    },
    /// A parameter of a group (sensor, planner, channel) is outside what it allows: the
    /// group's own check, the one the orchestrator's validation calls.
    #[error("setup parameter {0}")]
    Param(#[from] ParamError),
    /// A parameter is outside its allowed range.
    #[error("setup parameter {name} = {value} is invalid: {allowed}")]
    Invalid {
        /// The parameter.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
}

fn invalid(name: &'static str, value: impl ToString, allowed: &'static str) -> SetupError {
    SetupError::Invalid {
        name,
        value: value.to_string(),
        allowed,
    }
}

/// The registered policy the wire names.
fn policy_of(name: &PolicyName) -> Result<Policy, SetupError> {
    let unknown = || SetupError::UnknownPolicy {
        name: name.lossy(),
        known: registry::names(),
    };
    registry::find(name.as_str().ok_or_else(unknown)?).ok_or_else(unknown)
}

impl AgentConfig {
    /// Validates a setup message.
    pub fn from_setup(s: &Setup) -> Result<Self, SetupError> {
        if s.header.version != PROTOCOL_VERSION {
            return Err(SetupError::Version {
                got: s.header.version,
            });
        }
        let policy = policy_of(&s.policy)?;
        if s.agents == 0 || s.agents as usize > MAX_AGENTS {
            return Err(invalid("agents", s.agents, "1..=1024"));
        }
        if s.uav_id >= s.agents {
            return Err(invalid("uav_id", s.uav_id, "below the number of agents"));
        }
        if s.grid_a == 0 || s.grid_b == 0 || u64::from(s.grid_a) * u64::from(s.grid_b) > 1 << 31 {
            return Err(invalid(
                "grid",
                format!("{}x{}", s.grid_a, s.grid_b),
                "1..2^31 cells",
            ));
        }
        if !(s.cell_m.is_finite() && s.cell_m > 0.0) {
            return Err(invalid("cell-m", s.cell_m, "a positive finite length"));
        }
        if !(s.circle_m.is_finite() && s.circle_m > 0.0) {
            return Err(invalid("circle-m", s.circle_m, "a positive finite length"));
        }
        s.sensor.check()?;
        s.planner.check()?;
        s.channel.check()?;
        let grid = Grid {
            a: s.grid_a,
            b: s.grid_b,
            cell_m: s.cell_m,
        };
        policy
            .check(s.agents, &grid)
            .map_err(|limit| SetupError::PolicyLimit {
                policy: policy.name(),
                limit,
            })?;
        Ok(Self {
            experiment_id: s.header.experiment_id,
            uav_id: s.uav_id,
            agents: s.agents,
            grid,
            model: s.sensor,
            policy,
            circle_m: s.circle_m,
            planner: s.planner,
            channel: s.channel,
            prior_map: None,
        })
    }

    /// This configuration with the per-cell prior `values` (linear index order), checked against
    /// the grid and the threshold: one value per cell, each in `[0, 1)`, some above 0, every one
    /// below `p_sure`.
    pub fn with_prior_values(mut self, values: Vec<f64>) -> Result<Self, SetupError> {
        let map = PriorMap::new(&self.grid, values)?;
        if map.max() >= self.model.p_sure {
            return Err(SetupError::PriorAboveSure {
                max: map.max(),
                p_sure: self.model.p_sure,
            });
        }
        self.prior_map = Some(Arc::new(map));
        Ok(self)
    }

    /// What this UAV's policy is made from.
    pub fn policy_params(&self) -> PolicyParams<'_> {
        PolicyParams {
            uav_id: self.uav_id,
            agents: self.agents,
            grid: &self.grid,
            prior_map: self.prior_map.as_deref(),
            planner: self.planner,
        }
    }

    /// Cells of the per-cell prior the setup announces (0: none).
    pub fn prior_cells(&self) -> u32 {
        self.prior_map
            .as_ref()
            .map_or(0, |m| m.values().len() as u32)
    }

    /// The setup message that carries this configuration.
    pub fn to_setup(&self, sender: u32) -> Setup {
        Setup {
            header: Header::new(sender, self.experiment_id, 0, 0),
            uav_id: self.uav_id,
            agents: self.agents,
            grid_a: self.grid.a,
            grid_b: self.grid.b,
            cell_m: self.grid.cell_m,
            sensor: self.model,
            // A registered name always fits (the registry refuses any other).
            policy: PolicyName::new(self.policy.name()).unwrap_or(PolicyName::NONE),
            planner: self.planner,
            channel: self.channel,
            circle_m: self.circle_m,
            prior_cells: self.prior_cells(),
            in_flight: 1,
        }
    }
}
