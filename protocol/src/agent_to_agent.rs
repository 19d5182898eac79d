//! Messages one agent publishes for the other agents.

use crate::{Header, MAX_PLAN_LEN};

/// One sample a UAV took: the evidence it shares.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Evidence {
    /// Message header (sender = the sampling UAV).
    pub header: Header,
    /// Simulation time of the sample, seconds.
    pub t_s: f64,
    /// Linear index of the sampled cell.
    pub cell: u32,
    /// 1 for a positive sample, 0 for a negative one.
    pub positive: u32,
}

/// The waypoints a UAV still means to visit, the one it is flying to first.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Plan {
    /// Message header (sender = the planning UAV).
    pub header: Header,
    /// Simulation time of the announcement, seconds.
    pub t_s: f64,
    /// How many entries of `cells` are valid, `1..=MAX_PLAN_LEN`.
    pub len: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Linear indices of the planned waypoints, in flying order.
    pub cells: [u32; MAX_PLAN_LEN],
}

impl Plan {
    /// An empty plan from `header`.
    pub fn empty(header: Header) -> Self {
        Self {
            header,
            t_s: 0.0,
            len: 0,
            reserved: 0,
            cells: [0; MAX_PLAN_LEN],
        }
    }

    /// The planned cells.
    pub fn cells(&self) -> &[u32] {
        &self.cells[..(self.len as usize).min(MAX_PLAN_LEN)]
    }
}

/// Any message between agents.
///
/// Plain fixed-size data on purpose (no heap, as on the wire), so the plan variant is larger.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum PeerMessage {
    /// A shared sample.
    Evidence(Evidence),
    /// An announced plan.
    Plan(Plan),
}

impl PeerMessage {
    /// The header of the message.
    pub fn header(&self) -> &Header {
        match self {
            PeerMessage::Evidence(e) => &e.header,
            PeerMessage::Plan(p) => &p.header,
        }
    }
}
