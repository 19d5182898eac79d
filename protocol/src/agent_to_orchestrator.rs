//! Messages an agent sends to the orchestrator.

use bytemuck::{Pod, Zeroable};

use crate::Header;
use crate::agent_to_agent::{PeerPacket, Plan};
use crate::rejection::KINDS;

/// The UAV's belief reached `p_sure` for `cell` at `t_s`.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Confirmation {
    /// Message header (sender = the confirming UAV).
    pub header: Header,
    /// Simulation time of the update that confirmed the cell, seconds.
    pub t_s: f64,
    /// Linear index of the confirmed cell.
    pub cell: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// What a [`Reply`] reports.
pub mod reply {
    /// The agent's ports are up; it waits for its setup.
    pub const READY: u32 = 1;
    /// The setup was accepted.
    pub const SETUP_OK: u32 = 2;
    /// A decision (or one chunk of its confirmations, see [`super::Reply::more`]).
    pub const DECISION: u32 = 3;
    /// The agent refused a command; [`super::Reply::error`] says why.
    pub const ERROR: u32 = 4;
    /// A restarted agent took up its run again ([`super::Reply::detail`]: messages it caught
    /// up on from the other UAVs).
    pub const RESUMED: u32 = 5;
    /// A piece of the prior map was taken.
    pub const PRIOR_OK: u32 = 6;
}

/// Why an agent refused a command ([`Reply::error`]).
pub mod error {
    /// The setup was invalid.
    pub const BAD_SETUP: u32 = 1;
    /// A command came before the setup, or named another run.
    pub const OUT_OF_ORDER: u32 = 2;
    /// The observation was refused by the agent state machine.
    pub const BAD_OBSERVATION: u32 = 3;
    /// The agent drained another number of peer messages than the channel delivered.
    pub const LOST_MESSAGES: u32 = 4;
    /// An unknown command kind.
    pub const UNKNOWN_COMMAND: u32 = 5;
    /// A command of another protocol version.
    pub const VERSION: u32 = 6;
    /// A resume failed: the journal could not be used or the catch-up did not complete.
    pub const RESUME_FAILED: u32 = 7;
    /// The control part a `SETUP`, `RUN_START` or `RESUME` names was not on the control topic.
    pub const NO_CONTROL: u32 = 8;
    /// A run start told fires off the grid (the detail is the first such cell).
    pub const BAD_RUN_START: u32 = 9;
    /// The setup named a policy the agent's registry lacks (the agent program was built
    /// without it).
    pub const UNKNOWN_POLICY: u32 = 10;
}

/// Confirmations one [`Reply`] carries; more go in further replies.
pub const MAX_CONFIRMATIONS_PER_REPLY: usize = 64;

/// The one payload of the reply topic.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Reply {
    /// Message header (sender = the UAV).
    pub header: Header,
    /// One of the [`reply`] codes.
    pub kind: u32,
    /// With `ERROR`: one of the [`error`] codes.
    pub error: u32,
    /// With `DECISION`: the waypoint the UAV flies to next.
    pub next_cell: u32,
    /// With `DECISION`: 1 if further replies carry more confirmations of this decision.
    pub more: u32,
    /// With `DECISION`: simulation time of the decision, seconds.
    pub t_s: f64,
    /// With `DECISION`: valid entries of `confirmed`.
    pub n_confirmed: u32,
    /// With `ERROR`: a detail, e.g. the number of messages drained.
    pub detail: u32,
    /// With `DECISION`: cells confirmed by this decision.
    pub confirmed: [u32; MAX_CONFIRMATIONS_PER_REPLY],
    /// With `DECISION`: the packet the agent published to the other UAVs (its evidence and plan),
    /// so the orchestrator need not read the peer topic.
    pub packet: PeerPacket,
    /// With `DECISION`: the posterior of the observed cell after the decision (NaN at `t = 0`).
    pub posterior: f64,
    /// With `DECISION`: a digest of the UAV's whole belief (equal digests, equal evidence).
    pub belief_digest: u64,
    /// With `DECISION`: messages the agent refused since its last decision, per
    /// [`crate::rejection::Rejection`] kind.
    pub rejected: [u64; KINDS],
}

impl Reply {
    /// A reply of `kind` with nothing else set.
    pub fn new(header: Header, kind: u32) -> Self {
        Self {
            header,
            kind,
            error: 0,
            next_cell: 0,
            more: 0,
            t_s: 0.0,
            n_confirmed: 0,
            detail: 0,
            confirmed: [0; MAX_CONFIRMATIONS_PER_REPLY],
            packet: PeerPacket::new(None, Plan::empty(header)),
            posterior: f64::NAN,
            belief_digest: 0,
            rejected: [0; KINDS],
        }
    }

    /// The confirmed cells carried.
    #[inline]
    pub fn confirmed(&self) -> &[u32] {
        &self.confirmed[..(self.n_confirmed as usize).min(MAX_CONFIRMATIONS_PER_REPLY)]
    }
}
