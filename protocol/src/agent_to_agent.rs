//! Messages one agent publishes for the other agents.

use iceoryx2::prelude::ZeroCopySend;

use crate::{Header, MAX_PLAN_LEN};

/// One sample a UAV took: the evidence it shares.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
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
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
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

    /// Send time of the message, seconds.
    pub fn t_s(&self) -> f64 {
        match self {
            PeerMessage::Evidence(e) => e.t_s,
            PeerMessage::Plan(p) => p.t_s,
        }
    }

    /// Orders messages as they were sent: by send time, then sender (events at one time are
    /// processed in UAV id order), then the sender's sequence number.
    pub fn send_order(a: &PeerMessage, b: &PeerMessage) -> std::cmp::Ordering {
        a.t_s()
            .total_cmp(&b.t_s())
            .then(a.header().sender.cmp(&b.header().sender))
            .then(a.header().seq.cmp(&b.header().seq))
    }
}

/// What one decision of a UAV publishes on the peer topic: its sample (none at `t = 0`) and its
/// plan, two messages with their own sequence numbers in one packet.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct PeerPacket {
    /// 1 when `evidence` is valid.
    pub has_evidence: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The sample, when `has_evidence == 1`.
    pub evidence: Evidence,
    /// The announced plan.
    pub plan: Plan,
}

impl PeerPacket {
    /// The packet of a decision.
    pub fn new(evidence: Option<Evidence>, plan: Plan) -> Self {
        let empty = Evidence {
            header: plan.header,
            t_s: 0.0,
            cell: 0,
            positive: 0,
        };
        Self {
            has_evidence: u32::from(evidence.is_some()),
            reserved: 0,
            evidence: evidence.unwrap_or(empty),
            plan,
        }
    }

    /// The messages of the packet, evidence first.
    pub fn messages(&self) -> impl Iterator<Item = PeerMessage> + '_ {
        let evidence = (self.has_evidence == 1).then_some(PeerMessage::Evidence(self.evidence));
        evidence
            .into_iter()
            .chain(std::iter::once(PeerMessage::Plan(self.plan)))
    }
}
