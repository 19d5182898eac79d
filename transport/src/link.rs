//! The transport seam (issue 16): what an agent process and the orchestrator need from whatever
//! carries their messages, so that the agent's command loop and the fleet do not name a
//! transport library. [`crate::ipc`] implements it over iceoryx2 on one host; every
//! message is one of this crate's fixed-layout types, validated on receipt by its user.

use std::time::Duration;

use crate::services;
use arson_protocol::Header;
use arson_protocol::agent_to_agent::{CatchupChunk, CatchupRequest, PeerPacket};
use arson_protocol::agent_to_orchestrator::Reply;
use arson_protocol::orchestrator_to_agent::{Command, Control};

/// An agent's end: its commands and their control parts, its replies, the peer topic, and the
/// catch-up service (as server for its own messages, as client of the other agents').
pub trait AgentLink {
    /// The next command, if one is queued.
    fn try_command(&self) -> Result<Option<Command>, TransportError>;

    /// The control part of the command with header `header` (sent before it), read by `read`;
    /// older control parts (of no command still to come) are skipped. `None` if it is not there.
    fn take_control<R>(
        &self,
        header: &Header,
        read: impl FnOnce(&Control) -> R,
    ) -> Result<Option<R>, TransportError>;

    /// Sleeps until the orchestrator (or a peer asking for a catch-up) signals, or `timeout`
    /// passes; whether a signal came.
    fn wait(&self, timeout: Duration) -> Result<bool, TransportError>;

    /// Sends a reply to the orchestrator without waking it: an agent answers every command it
    /// has before it sleeps, then wakes the orchestrator once ([`AgentLink::wake_orchestrator`]).
    fn send_reply(&self, reply: &Reply) -> Result<(), TransportError>;

    /// Wakes the orchestrator for the replies sent since the last wake-up (nothing to do where a
    /// message wakes its receiver by itself, as over Zenoh).
    fn wake_orchestrator(&self) -> Result<(), TransportError>;

    /// Publishes a packet to the other agents.
    fn publish(&self, packet: &PeerPacket) -> Result<(), TransportError>;

    /// The next packet from a peer (or this agent's own), if one is queued.
    fn try_peer(&self) -> Result<Option<PeerPacket>, TransportError>;

    /// Answers every catch-up request queued for this agent with `answer` (which fills an empty
    /// chunk); returns how many.
    fn serve_catchups(
        &self,
        answer: impl FnMut(&CatchupRequest, &mut CatchupChunk),
    ) -> Result<usize, TransportError>;

    /// Asks agent `peer` for one chunk of what `request` wants, waking it; waits at most
    /// `timeout` for the answer, which `read` reads.
    fn catch_up_from<R>(
        &self,
        peer: u32,
        request: &CatchupRequest,
        timeout: Duration,
        read: impl FnOnce(&CatchupChunk) -> R,
    ) -> Result<R, TransportError>;
}

/// The orchestrator's end: a command (with its control part) to each agent, the replies of all.
pub trait OrchestratorLink {
    /// Sends the control part of the next command to agent `uav` (before the command), filled
    /// by `fill` from [`Control::new`] of `header`.
    fn send_control(
        &self,
        uav: u32,
        header: Header,
        fill: impl FnOnce(&mut Control),
    ) -> Result<(), TransportError>;

    /// Sends `cmd` to agent `uav` and wakes it.
    fn send(&self, uav: u32, cmd: &Command) -> Result<(), TransportError> {
        self.send_all(uav, std::slice::from_ref(cmd))
    }

    /// Sends every command of `cmds` to agent `uav`, in order, and wakes it once (a batch: the
    /// decisions of several runs in flight cost one wake-up).
    fn send_all(&self, uav: u32, cmds: &[Command]) -> Result<(), TransportError>;

    /// Wakes agent `uav` without a command (a hint that it decides next).
    fn wake(&self, uav: u32) -> Result<(), TransportError>;

    /// The next reply, if one is queued.
    fn try_reply(&self) -> Result<Option<Reply>, TransportError>;

    /// Sleeps until an agent signals a reply or `timeout` passes.
    fn wait(&self, timeout: Duration) -> Result<(), TransportError>;

    /// Whether agent `uav`'s session is known gone (its process ended or its link was cut),
    /// learnt from the transport itself. By default never: where every agent is a child of
    /// the orchestrator (iceoryx2 on one host), its exit status tells instead.
    fn vanished(&self, _uav: u32) -> bool {
        false
    }

    /// Waits, within the transport's own bound, until agent `uav`'s last session is seen gone,
    /// before the agent is started again (a restarted agent must not share its keys with a
    /// session that lingers, nor be taken for lost when that session's token vanishes).
    /// Whether it is gone. By default at once: a dead child holds no session.
    fn await_gone(&self, _uav: u32) -> bool {
        true
    }

    /// Forgets what was seen of agent `uav`'s session, before it is started again.
    fn forget(&self, _uav: u32) {}

    /// Whether the transport lives in this host's shared memory, so that what a dead agent
    /// left there is the orchestrator's to remove. By default not.
    fn in_shared_memory(&self) -> bool {
        false
    }
}

/// A failure of the transport.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransportError {
    /// The hard limit of open files is below what the agents need.
    #[error(
        "{needed} open files are needed (iceoryx2 keeps one per connection) but the hard limit is \
         {hard} (soft {soft}): raise it (`ulimit -Hn`, limits.conf or the service's LimitNOFILE), \
         use fewer agents, or --transport inproc"
    )]
    OpenFiles {
        /// Files needed.
        needed: u64,
        /// The soft limit found.
        soft: u64,
        /// The hard limit.
        hard: u64,
    },
    /// The experiment name is not usable as a file prefix.
    #[error(
        "invalid experiment name {0:?}: use 1 to {max} ASCII letters, digits, '-' or '_'",
        max = services::MAX_EXPERIMENT_NAME_LEN
    )]
    Name(String),
    /// A Zenoh call failed, or a Zenoh peer did not answer.
    #[error("zenoh: {what} failed: {message}")]
    Zenoh {
        /// What was attempted.
        what: String,
        /// Zenoh's error, or what went wrong.
        message: String,
    },
    /// The experiment's secret could not be used (Zenoh's TLS).
    #[error(transparent)]
    Secret(#[from] crate::secret::SecretError),
    /// An iceoryx2 call failed.
    #[error("iceoryx2 {what} failed: {message}")]
    Iceoryx {
        /// What was attempted.
        what: String,
        /// iceoryx2's error.
        message: String,
    },
}
