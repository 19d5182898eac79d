//! Which transport carries a fleet's messages: iceoryx2 on one host, or Zenoh (issue 16) to
//! agents that may live on other hosts. The fleet talks to either through
//! [`arson_transport::link::OrchestratorLink`], liveness and clean-up included: this enum only
//! forwards each call to the transport it holds.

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

    fn vanished(&self, uav: u32) -> bool {
        match self {
            Link::Shm(p) => p.vanished(uav),
            Link::Zenoh(z) => z.vanished(uav),
        }
    }

    fn await_gone(&self, uav: u32) -> bool {
        match self {
            Link::Shm(p) => p.await_gone(uav),
            Link::Zenoh(z) => OrchestratorLink::await_gone(z, uav),
        }
    }

    fn forget(&self, uav: u32) {
        match self {
            Link::Shm(p) => p.forget(uav),
            Link::Zenoh(z) => OrchestratorLink::forget(z, uav),
        }
    }

    fn in_shared_memory(&self) -> bool {
        match self {
            Link::Shm(p) => p.in_shared_memory(),
            Link::Zenoh(z) => z.in_shared_memory(),
        }
    }
}
