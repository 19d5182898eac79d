//! The search policies of thesis section 4-3 (MODEL section 5).
//!
//! Every policy decides at the UAV's arrival, after the sample there and all evidence delivered
//! by then, and appends the waypoints it chose to the UAV's route. Ties are broken by the lowest
//! linear cell index. Each policy that draws random numbers owns its own stream, keyed by
//! `(run seed, UAV id, purpose)`.
//!
//! Each policy is one file: a type that implements [`SearchPolicy`] and a [`PolicySpec`] static
//! for each name it runs under (greedy runs as `greedy`, `greedy-fee` and `greedy-split`), each
//! listed once in [`registry::BUILTIN`]. A program built on ARSOn adds its own with
//! [`registry::install`].

mod context;
pub mod coverage;
pub mod greedy;
pub mod odds_time;
mod params;
pub mod planned;
pub mod psychic;
pub mod random;
pub mod regions;
pub mod registry;
mod spec;

pub use context::DecisionContext;
pub use params::{PlannerParams, PolicyParams, PsoParams};
pub use spec::{DynPolicy, Policy, PolicyLimit, PolicySpec, RunInfo, SearchPolicy};
