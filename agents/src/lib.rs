//! The UAV of ARSOn: one agent state machine that owns a belief grid and a search policy.
//!
//! Everything here is pure: no I/O, no wall clock, and no global state but the policy registry
//! (set once before anything runs, read-only after: [`policy::registry`]). The agent is fed messages
//! (from [`arson_protocol`]) and answers with messages, so the in-process engine and the
//! multi-process engine drive the very same code.
//!
//! - [`grid`]: the cell grid, waypoints and exact distances (MODEL section 1).
//! - [`belief`]: the per-cell Bayesian posterior, kept as exact evidence counts (MODEL section 4).
//! - [`prior`]: a per-cell prior map, and the nearest cell above 0 of every cell.
//! - [`fee`]: future evidence estimation from the other UAVs' plans (thesis 4-3-6).
//! - [`policy`]: the policy seam ([`policy::SearchPolicy`], [`policy::PolicySpec`]), the
//!   registry, and every policy: psychic, random, coverage, greedy, planned, odds-time.
//! - [`config`]: the validated parameters of one agent, made from the `Setup` message.
//! - [`duration`]: the duration syntax of every time option (`300`, `5min`, `1.5h`).
//! - [`agent`]: the state machine that ties them together.
//! - [`journal`]: the durable journal of its inputs, replayed by a restarted agent process.
//! - `process` (feature `process`, on by default): the state machine as an OS process behind
//!   a transport's link (`arson-agent`).

pub mod agent;
pub mod belief;
pub mod config;
pub mod dubins;
pub mod duration;
pub mod fee;
pub mod grid;
pub mod journal;
pub mod journaled;
pub mod policy;
pub mod prior;
#[cfg(feature = "process")]
pub mod process;

pub use agent::{Agent, ArrivalError, Outbox};
pub use belief::{Belief, SensorModel};
pub use config::{AgentConfig, PsoParams, SetupError};
pub use grid::Grid;
pub use prior::{PriorMap, PriorMapError};

/// Exit code of an agent that saw its orchestrator vanish (its parent died, or over Zenoh its
/// session's token vanished: the orchestrator ended or the link to it was cut). Here, not in
/// `process`, because the orchestrator reads it.
pub const EXIT_ORCHESTRATOR_GONE: u8 = 3;
