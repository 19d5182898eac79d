//! What a policy is made from ([`PolicyParams`]): its UAV and the experiment's parameters a
//! policy may read, the particle swarm's ([`PsoParams`]) among them.

pub use arson_protocol::params::{PlannerParams, PsoParams};

use crate::grid::Grid;
use crate::prior::PriorMap;

/// What a policy is made from: its UAV and the experiment's parameters a policy may read.
#[derive(Debug, Clone, Copy)]
pub struct PolicyParams<'a> {
    /// This UAV's id, `0..agents`.
    pub uav_id: u32,
    /// Number of UAVs `M`.
    pub agents: u32,
    /// The grid.
    pub grid: &'a Grid,
    /// The per-cell prior (`None`: every cell at the model's prior).
    pub prior_map: Option<&'a PriorMap>,
    /// The plan's length, replanning and the particle swarm (`--plan-len`, `--replan-every`,
    /// `--pso-*`).
    pub planner: PlannerParams,
}
