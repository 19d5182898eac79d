//! Messages one agent publishes for the other agents.

use bytemuck::{Pod, Zeroable};

use crate::{Header, MAX_PLAN_LEN};

/// One sample a UAV took: the evidence it shares.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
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
    /// The cell the sender was at when it sent the message (the sampled cell).
    pub from_cell: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// When the message left the sender's queue, seconds: `t_s`, later under a bandwidth limit,
    /// or [`DROPPED_AT_SENDER`].
    pub released_t_s: f64,
}

/// The release time of a message its sender's queue had no room for: it never goes out.
pub const DROPPED_AT_SENDER: f64 = f64::INFINITY;

impl Evidence {
    /// The evidence of a sample of `cell` at `t_s`, released at once.
    pub fn new(header: Header, t_s: f64, cell: u32, positive: bool) -> Self {
        Self {
            header,
            t_s,
            cell,
            positive: u32::from(positive),
            from_cell: cell,
            reserved: 0,
            released_t_s: t_s,
        }
    }
}

/// The waypoints a UAV still means to visit, the one it is flying to first.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Plan {
    /// Message header (sender = the planning UAV).
    pub header: Header,
    /// Simulation time of the announcement, seconds.
    pub t_s: f64,
    /// How many entries of `cells` are valid, `1..=MAX_PLAN_LEN`.
    pub len: u32,
    /// The cell the sender was at when it sent the plan.
    pub from_cell: u32,
    /// When the message left the sender's queue, seconds (see [`Evidence::released_t_s`]).
    pub released_t_s: f64,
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
            from_cell: 0,
            released_t_s: 0.0,
            cells: [0; MAX_PLAN_LEN],
        }
    }

    /// The planned cells.
    #[inline]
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
    #[inline]
    pub fn header(&self) -> &Header {
        match self {
            PeerMessage::Evidence(e) => &e.header,
            PeerMessage::Plan(p) => &p.header,
        }
    }

    /// The message as sent by the process of `incarnation` (see [`PeerPacket::sent_by`]).
    pub fn sent_by(mut self, incarnation: u32) -> Self {
        match &mut self {
            PeerMessage::Evidence(e) => e.header.incarnation = incarnation,
            PeerMessage::Plan(p) => p.header.incarnation = incarnation,
        }
        self
    }

    /// Send time of the message, seconds.
    #[inline]
    pub fn t_s(&self) -> f64 {
        match self {
            PeerMessage::Evidence(e) => e.t_s,
            PeerMessage::Plan(p) => p.t_s,
        }
    }

    /// When the message left its sender's queue, seconds ([`DROPPED_AT_SENDER`] if never).
    #[inline]
    pub fn released_t_s(&self) -> f64 {
        match self {
            PeerMessage::Evidence(e) => e.released_t_s,
            PeerMessage::Plan(p) => p.released_t_s,
        }
    }

    /// The cell the sender was at when it sent the message.
    #[inline]
    pub fn from_cell(&self) -> u32 {
        match self {
            PeerMessage::Evidence(e) => e.from_cell,
            PeerMessage::Plan(p) => p.from_cell,
        }
    }
}

/// What one decision of a UAV publishes on the peer topic: its sample (none at `t = 0`) and its
/// plan, two messages with their own sequence numbers in one packet.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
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
        let empty = Evidence::new(plan.header, 0.0, 0, false);
        Self {
            has_evidence: u32::from(evidence.is_some()),
            reserved: 0,
            evidence: evidence.unwrap_or(empty),
            plan,
        }
    }

    /// This packet as sent by the process of `incarnation` ([`Header::incarnation`] of both
    /// messages): a receiver told that the sender's run was taken up by a later process
    /// ignores the messages of a decision its earlier process never completed.
    pub fn sent_by(mut self, incarnation: u32) -> Self {
        self.evidence.header.incarnation = incarnation;
        self.plan.header.incarnation = incarnation;
        self
    }

    /// The messages of the packet, evidence first.
    #[inline]
    pub fn messages(&self) -> impl Iterator<Item = PeerMessage> + '_ {
        let evidence = (self.has_evidence == 1).then_some(PeerMessage::Evidence(self.evidence));
        evidence
            .into_iter()
            .chain(std::iter::once(PeerMessage::Plan(self.plan)))
    }
}

/// UAV ids a catch-up request can name (the multi-process engine's largest M).
pub const CATCHUP_SENDERS: usize = 256;

/// Messages one [`CatchupChunk`] carries.
pub const CATCHUP_CHUNK: usize = 64;

/// A restarted UAV asks one live UAV for the messages it missed: for every sender, the first
/// sequence number it wants. The answer is one [`CatchupChunk`]; the requester asks again from
/// where the chunk ended while [`CatchupChunk::more`] is set.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct CatchupRequest {
    /// Message header (sender = the restarted UAV).
    pub header: Header,
    /// First wanted sequence number per sender id; `u64::MAX` wants nothing from that sender.
    pub wanted: [u64; CATCHUP_SENDERS],
}

impl CatchupRequest {
    /// A request that wants nothing yet.
    pub fn new(header: Header) -> Self {
        Self {
            header,
            wanted: [u64::MAX; CATCHUP_SENDERS],
        }
    }
}

/// One message of a catch-up answer: `kind` says which part is valid.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct CatchupEntry {
    /// 1: `evidence`; 2: `plan`.
    pub kind: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// With kind 1.
    pub evidence: Evidence,
    /// With kind 2.
    pub plan: Plan,
}

impl CatchupEntry {
    /// The entry that carries `msg`.
    pub fn new(msg: &PeerMessage) -> Self {
        let header = *msg.header();
        let mut e = Self {
            kind: 0,
            reserved: 0,
            evidence: Evidence::new(header, 0.0, 0, false),
            plan: Plan::empty(header),
        };
        match msg {
            PeerMessage::Evidence(ev) => {
                e.kind = 1;
                e.evidence = *ev;
            }
            PeerMessage::Plan(p) => {
                e.kind = 2;
                e.plan = *p;
            }
        }
        e
    }

    /// The message carried, if the kind is known.
    pub fn message(&self) -> Option<PeerMessage> {
        match self.kind {
            1 => Some(PeerMessage::Evidence(self.evidence)),
            2 => Some(PeerMessage::Plan(self.plan)),
            _ => None,
        }
    }
}

/// The answer to a [`CatchupRequest`]: up to [`CATCHUP_CHUNK`] messages in (sender, sequence
/// number) order.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct CatchupChunk {
    /// Message header (sender = the answering UAV).
    pub header: Header,
    /// Valid entries of `entries`.
    pub len: u32,
    /// 1 when the answering UAV holds further wanted messages past this chunk.
    pub more: u32,
    /// The messages.
    pub entries: [CatchupEntry; CATCHUP_CHUNK],
}

impl CatchupChunk {
    /// An empty chunk.
    pub fn new(header: Header) -> Self {
        let empty = CatchupEntry::new(&PeerMessage::Plan(Plan::empty(header)));
        Self {
            header,
            len: 0,
            more: 0,
            entries: [empty; CATCHUP_CHUNK],
        }
    }

    /// The valid entries.
    #[inline]
    pub fn entries(&self) -> &[CatchupEntry] {
        &self.entries[..(self.len as usize).min(CATCHUP_CHUNK)]
    }
}
