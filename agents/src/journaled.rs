//! A peer message as plain data (postcard), for the journal and the agent's checkpoints.

use arson_protocol::agent_to_agent::{Evidence, PeerMessage, Plan};
use arson_protocol::{Header, MAX_PLAN_LEN};
use serde::{Deserialize, Serialize};

/// A peer message as journaled (it was accepted, so version, experiment and run are the run's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum JournaledMessage {
    /// A shared sample.
    Evidence {
        /// Sender UAV.
        sender: u32,
        /// Its sequence number.
        seq: u64,
        /// The incarnation of the process that sent it.
        incarnation: u32,
        /// Send time, seconds.
        t_s: f64,
        /// Sampled cell.
        cell: u32,
        /// Whether it was positive.
        positive: bool,
        /// When it left the sender's queue, seconds.
        released_t_s: f64,
    },
    /// An announced plan.
    Plan {
        /// Sender UAV.
        sender: u32,
        /// Its sequence number.
        seq: u64,
        /// The incarnation of the process that sent it.
        incarnation: u32,
        /// Send time, seconds.
        t_s: f64,
        /// The planned cells.
        cells: Vec<u32>,
        /// Where the sender was.
        from_cell: u32,
        /// When it left the sender's queue, seconds.
        released_t_s: f64,
    },
}

impl JournaledMessage {
    /// The journal form of `msg`.
    pub fn new(msg: &PeerMessage) -> Self {
        match msg {
            PeerMessage::Evidence(e) => JournaledMessage::Evidence {
                sender: e.header.sender,
                seq: e.header.seq,
                incarnation: e.header.incarnation,
                t_s: e.t_s,
                cell: e.cell,
                positive: e.positive != 0,
                released_t_s: e.released_t_s,
            },
            PeerMessage::Plan(p) => JournaledMessage::Plan {
                sender: p.header.sender,
                seq: p.header.seq,
                incarnation: p.header.incarnation,
                t_s: p.t_s,
                cells: p.cells().to_vec(),
                from_cell: p.from_cell,
                released_t_s: p.released_t_s,
            },
        }
    }

    /// The message again, with headers of experiment `experiment_id`, run `run`.
    pub fn message(&self, experiment_id: u64, run: u32) -> PeerMessage {
        match self {
            JournaledMessage::Evidence {
                sender,
                seq,
                incarnation,
                t_s,
                cell,
                positive,
                released_t_s,
            } => {
                let header = Header::new(*sender, experiment_id, run, *seq);
                let mut e = Evidence::new(header, *t_s, *cell, *positive);
                e.released_t_s = *released_t_s;
                PeerMessage::Evidence(e).sent_by(*incarnation)
            }
            JournaledMessage::Plan {
                sender,
                seq,
                incarnation,
                t_s,
                cells,
                from_cell,
                released_t_s,
            } => {
                let mut p = Plan::empty(Header::new(*sender, experiment_id, run, *seq));
                p.t_s = *t_s;
                p.from_cell = *from_cell;
                p.released_t_s = *released_t_s;
                let n = cells.len().min(MAX_PLAN_LEN);
                p.len = n as u32;
                p.cells[..n].copy_from_slice(&cells[..n]);
                PeerMessage::Plan(p).sent_by(*incarnation)
            }
        }
    }
}
