//! What a policy is made from ([`PolicyParams`]): its UAV and the experiment's parameters a
//! policy may read, the particle swarm's ([`PsoParams`]) among them.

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
    /// Waypoints per plan `L` (`--plan-len`), `1..=64`.
    pub plan_len: u32,
    /// Waypoints flown before replanning (`--replan-every`), `1..=plan_len`.
    pub replan_every: u32,
    /// The particle swarm's parameters (`--pso-*`).
    pub pso: PsoParams,
}

/// Parameters of the particle swarm.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PsoParams {
    /// Particles in the swarm. Default 30.
    pub particles: u32,
    /// Iterations. Default 50.
    pub iterations: u32,
    /// Inertia weight `w`. Default 0.72.
    pub w: f64,
    /// Cognitive coefficient `c1`. Default 1.49.
    pub c1: f64,
    /// Social coefficient `c2`. Default 1.49.
    pub c2: f64,
}

impl Default for PsoParams {
    fn default() -> Self {
        Self {
            particles: 30,
            iterations: 50,
            w: 0.72,
            c1: 1.49,
            c2: 1.49,
        }
    }
}
