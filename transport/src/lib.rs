//! The transports of ARSOn's wire contract, and the one seam they share.
//!
//! [`link`] is what an agent process and the orchestrator need from whatever carries their
//! messages (the [`link::AgentLink`] and [`link::OrchestratorLink`] traits); two transports
//! implement it: [`ipc`] over iceoryx2 shared memory on one host, and [`zenoh_link`] over Zenoh
//! with mutual TLS ([`secret`] makes and reads the experiment's authority) across hosts. Each
//! transport library is touched by its module only. The messages themselves are the
//! fixed-layout types of `arson-protocol`, which depends on no transport; [`services`] names
//! every iceoryx2 resource of an experiment.

pub mod ipc;
pub mod link;
pub mod secret;
pub mod services;
pub mod zenoh_link;
