//! Why a received message was refused: the kinds every receiver (agent or orchestrator) checks
//! and counts, and the names they carry in a run's JSON (`rejected_messages`).

/// Why a received message was refused. The receiver's state is unchanged by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, thiserror::Error)]
pub enum Rejection {
    /// Another protocol version than [`crate::PROTOCOL_VERSION`].
    #[error("wrong protocol version")]
    Version,
    /// Another experiment or run.
    #[error("wrong experiment or run id")]
    Run,
    /// A sender that is not a UAV of the experiment (or, on the peer topic, the receiver itself).
    #[error("unknown UAV id")]
    Uav,
    /// A cell outside the grid.
    #[error("cell out of range")]
    Cell,
    /// A sequence number already accepted from that sender.
    #[error("duplicated sequence number")]
    Duplicate,
    /// A sequence number below one already accepted from that sender, or (of a peer message)
    /// past the next one; of a reply, one from an earlier process of that UAV.
    #[error("out-of-order sequence number")]
    OutOfOrder,
    /// A plan longer than [`crate::MAX_PLAN_LEN`].
    #[error("plan longer than allowed")]
    PlanLength,
}

/// Number of [`Rejection`] kinds.
pub const KINDS: usize = 7;

impl Rejection {
    /// Every kind, in the order of [`Rejection::index`].
    pub const ALL: [Rejection; KINDS] = [
        Rejection::Version,
        Rejection::Run,
        Rejection::Uav,
        Rejection::Cell,
        Rejection::Duplicate,
        Rejection::OutOfOrder,
        Rejection::PlanLength,
    ];

    /// Position of the kind in count arrays (`0..KINDS`).
    pub fn index(self) -> usize {
        self as usize
    }

    /// The kind's key in `rejected_messages`.
    pub fn key(self) -> &'static str {
        match self {
            Rejection::Version => "version",
            Rejection::Run => "run_id",
            Rejection::Uav => "uav_id",
            Rejection::Cell => "cell",
            Rejection::Duplicate => "duplicate_seq",
            Rejection::OutOfOrder => "out_of_order_seq",
            Rejection::PlanLength => "plan_length",
        }
    }
}

/// Rejected messages counted per kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RejectionCounts {
    /// Count per kind, indexed by [`Rejection::index`].
    pub counts: [u64; KINDS],
    /// Kinds already logged (each is logged once per receiver).
    logged: [bool; KINDS],
}

impl RejectionCounts {
    /// Counts one rejection; returns true the first time this kind is seen (log it then).
    pub fn count(&mut self, kind: Rejection) -> bool {
        let i = kind.index();
        self.counts[i] += 1;
        !std::mem::replace(&mut self.logged[i], true)
    }

    /// Adds counts (e.g. a delta an agent reported).
    pub fn add(&mut self, counts: &[u64; KINDS]) {
        for (a, b) in self.counts.iter_mut().zip(counts) {
            *a += b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_index_their_own_slot_and_log_once() {
        for (i, k) in Rejection::ALL.iter().enumerate() {
            assert_eq!(k.index(), i);
        }
        let mut c = RejectionCounts::default();
        assert!(c.count(Rejection::Cell));
        assert!(!c.count(Rejection::Cell));
        assert!(c.count(Rejection::Version));
        assert_eq!(c.counts[Rejection::Cell.index()], 2);
        assert_eq!(c.counts.iter().sum::<u64>(), 3);
    }
}
