//! The one wire contract of ARSOn.
//!
//! Every message that crosses between the orchestrator and an agent, or between two agents, is a
//! plain `#[repr(C)]` value of fixed size defined here, so that the in-process engine and the
//! multi-process engine exchange exactly the same data. Modules are named by direction.
//!
//! Besides the messages this crate holds the two pure functions that every side must agree on:
//! [`keys`], the keyed derivation of every random stream from the run seed, and [`channel`], the
//! function that decides whether and when a message reaches a receiver.
//!
//! It depends on no transport: `arson-transport` carries these types over iceoryx2 and Zenoh.

pub mod agent_to_agent;
pub mod agent_to_orchestrator;
pub mod channel;
pub mod keys;
pub mod orchestrator_to_agent;
pub mod params;
pub mod rejection;

use bytemuck::{Pod, Zeroable};

/// Version of the wire contract; every [`Header`] carries it and receivers refuse any other.
pub const PROTOCOL_VERSION: u32 = 14;

/// Largest number of waypoints one announced plan may hold (bounds `--plan-len`).
pub const MAX_PLAN_LEN: usize = 64;

/// Largest number of fires a run may hold (the psychic oracle sends all of them in one message).
pub const MAX_FIRES: usize = 256;

/// Largest number of UAVs of one experiment.
pub const MAX_AGENTS: usize = 1024;

/// Words of a bit set over every UAV id ([`MAX_AGENTS`] bits).
pub const AGENT_SET_WORDS: usize = MAX_AGENTS / 64;

/// The header every message starts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Pod, Zeroable)]
#[repr(C)]
pub struct Header {
    /// Must equal [`PROTOCOL_VERSION`].
    pub version: u32,
    /// The sender: a UAV id, or [`ORCHESTRATOR_ID`].
    pub sender: u32,
    /// Identifies one experiment (one `arson run` invocation).
    pub experiment_id: u64,
    /// Index of the run inside the experiment (0-based).
    pub run: u32,
    /// Which of the processes started for the sender's UAV sent a reply (or a catch-up
    /// answer): 0 for the first, one more for each start after it (`arson-agent
    /// --incarnation`). The orchestrator refuses a reply of any other process than the one it
    /// started last, so a reply left unread by a dead process, or replayed from it, is never
    /// taken for its successor's. Zero in peer messages (a restarted UAV continues its
    /// numbering there), in commands, and from an agent started by hand.
    pub incarnation: u32,
    /// Per-sender sequence number: of peer messages inside the run, starting at 0; of replies
    /// and catch-up answers, one sequence over the process's life.
    pub seq: u64,
}

/// The sender id the orchestrator uses in its headers.
pub const ORCHESTRATOR_ID: u32 = u32::MAX;

impl Header {
    /// A header of the current protocol version.
    #[inline]
    pub fn new(sender: u32, experiment_id: u64, run: u32, seq: u64) -> Self {
        Self {
            version: PROTOCOL_VERSION,
            sender,
            experiment_id,
            run,
            incarnation: 0,
            seq,
        }
    }
}
