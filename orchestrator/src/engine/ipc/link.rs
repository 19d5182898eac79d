//! Which transport carries a fleet's messages: iceoryx2 on one host, or Zenoh (issue 16) to
//! agents that may live on other hosts. The fleet talks to either through
//! [`arson_transport::link::OrchestratorLink`].

use std::time::Duration;

use arson_protocol::Header;
use arson_protocol::agent_to_orchestrator::Reply;
use arson_protocol::orchestrator_to_agent::{Command, Control};
use arson_transport::ipc::OrchestratorPorts;
use arson_transport::link::{OrchestratorLink, TransportError};
use arson_transport::zenoh_link::ZenohOrchestrator;

/// The orchestrator's end of a fleet's transport.
#[derive(Debug)]
pub(super) enum Link {
    /// iceoryx2 shared memory: every agent on this host.
    Shm(Box<OrchestratorPorts>),
    /// Zenoh: agents connect to the orchestrator's endpoint, from this host or another.
    Zenoh(ZenohOrchestrator),
}

impl Link {
    /// Whether the link lives in this host's shared memory (whose leftovers the fleet removes).
    pub(super) fn is_shm(&self) -> bool {
        matches!(self, Link::Shm(_))
    }

    /// Whether agent `uav`'s session is known gone (Zenoh's liveliness: its process ended or
    /// its link was cut); never under iceoryx2, where a child's exit status tells.
    pub(super) fn vanished(&self, uav: u32) -> bool {
        match self {
            Link::Shm(_) => false,
            Link::Zenoh(z) => z.has_vanished(uav),
        }
    }
}

impl Link {
    /// Waits, at most twice Zenoh's lease, until agent `uav`'s last session is seen gone (a
    /// killed process sends nothing over UDP: its session and tokens linger until the lease
    /// runs out, and a restarted agent must not share its keys with them, nor be taken for lost
    /// when the old token vanishes). Whether it is gone; at once under iceoryx2.
    pub(super) fn await_gone(&self, uav: u32) -> bool {
        let Link::Zenoh(z) = self else {
            return true;
        };
        let deadline = std::time::Instant::now() + 2 * arson_transport::zenoh_link::LEASE;
        while z.is_alive(uav) {
            if std::time::Instant::now() >= deadline {
                return false;
            }
            let _ = z.wait(std::time::Duration::from_millis(20));
        }
        true
    }

    /// Forgets what was seen of agent `uav`'s session, before it is started again.
    pub(super) fn forget(&self, uav: u32) {
        if let Link::Zenoh(z) = self {
            z.forget(uav);
        }
    }
}

impl OrchestratorLink for Link {
    fn send_control(
        &self,
        uav: u32,
        header: Header,
        fill: impl FnOnce(&mut Control),
    ) -> Result<(), TransportError> {
        match self {
            Link::Shm(p) => p.send_control(uav, header, fill),
            Link::Zenoh(z) => z.send_control(uav, header, fill),
        }
    }

    fn send_all(&self, uav: u32, cmds: &[Command]) -> Result<(), TransportError> {
        match self {
            Link::Shm(p) => p.send_all(uav, cmds),
            Link::Zenoh(z) => z.send_all(uav, cmds),
        }
    }

    fn wake(&self, uav: u32) -> Result<(), TransportError> {
        match self {
            Link::Shm(p) => p.wake(uav),
            Link::Zenoh(z) => z.wake(uav),
        }
    }

    fn try_reply(&self) -> Result<Option<Reply>, TransportError> {
        match self {
            Link::Shm(p) => p.try_reply(),
            Link::Zenoh(z) => z.try_reply(),
        }
    }

    fn wait(&self, timeout: Duration) -> Result<(), TransportError> {
        match self {
            Link::Shm(p) => p.wait(timeout),
            Link::Zenoh(z) => z.wait(timeout),
        }
    }
}
