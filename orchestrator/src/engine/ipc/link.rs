//! Which transport carries a fleet's messages: iceoryx2 on one host, or Zenoh (issue 16) to
//! agents that may live on other hosts. The fleet talks to either through
//! [`arson_transport::link::OrchestratorLink`], liveness and clean-up included: this enum only
//! forwards each call to the transport it holds.

use std::time::Duration;

use arson_protocol::Header;
use arson_protocol::agent_to_orchestrator::Reply;
use arson_protocol::orchestrator_to_agent::{Command, Control};
use arson_transport::ipc::{Experiment, OrchestratorPorts, Sizing};
use arson_transport::link::{OrchestratorLink, TransportError};
use arson_transport::secret::Secret;
use arson_transport::zenoh_link::{Endpoint, ZenohOrchestrator};

use super::options::{IpcError, IpcOptions, Launch};
use crate::config::Transport;

/// The orchestrator's end of a fleet's transport.
#[derive(Debug)]
pub(super) enum Link {
    /// iceoryx2 shared memory: every agent on this host.
    Shm(Box<OrchestratorPorts>),
    /// Zenoh: agents connect to the orchestrator's endpoint, from this host or another.
    Zenoh(ZenohOrchestrator),
}

impl Link {
    /// The link of `transport` for the experiment `name`: iceoryx2's services (made again from
    /// scratch when what a dead run left is damaged), or a Zenoh router listening where
    /// `options` says (a free loopback port by default) with the experiment's secret (a new
    /// one unless given). `options` is told where the agents connect and which secret they
    /// get.
    pub(super) fn open(
        transport: Transport,
        options: &mut IpcOptions,
        experiment: &Experiment,
        sizing: Sizing,
        name: &str,
    ) -> Result<Link, IpcError> {
        if transport != Transport::Zenoh {
            if options.launch != Launch::Spawn {
                return Err(IpcError::LaunchNeedsZenoh);
            }
            options.zenoh_listen = None;
            return Ok(Link::Shm(Box::new(create_ports(experiment, sizing, name)?)));
        }
        let at = match &options.zenoh_listen {
            Some(listen) => Endpoint::parse(listen).ok_or_else(|| IpcError::Endpoint {
                endpoint: listen.clone(),
                allowed: arson_transport::zenoh_link::ENDPOINT_ALLOWED,
            })?,
            None => Endpoint::free_loopback()?,
        };
        let secret = match (&options.zenoh_secret, &options.launch) {
            (Some(secret), _) => secret.clone(),
            (None, Launch::Hand { .. }) => return Err(IpcError::HandNeedsSecret),
            (None, _) => Secret::generate().map_err(TransportError::from)?,
        };
        let link = ZenohOrchestrator::listen(name, sizing.agents as u32, &at, &secret)?;
        options.zenoh_secret = Some(secret);
        // The agents are told to connect where it listens.
        options.zenoh_listen = Some(at.0);
        Ok(Link::Zenoh(link))
    }

    /// The arguments that tell an agent how to reach this link: none for iceoryx2 (the
    /// experiment's name says it); for Zenoh the endpoint, and that the secret comes on the
    /// agent's standard input (never in its arguments, which every user of the host may read)
    /// unless it is started by hand with a key file of its own.
    pub(super) fn agent_args(&self, options: &IpcOptions) -> Vec<String> {
        match (self, &options.zenoh_listen) {
            (Link::Zenoh(_), Some(at)) => {
                let mut args = vec!["--connect".to_string(), at.clone()];
                if !matches!(options.launch, Launch::Hand { .. }) {
                    args.extend(["--key-file".to_string(), "-".to_string()]);
                }
                args
            }
            _ => Vec::new(),
        }
    }

    /// The secret an agent the fleet starts is handed on its standard input (Zenoh only).
    pub(super) fn secret_for_agents<'a>(&self, options: &'a IpcOptions) -> Option<&'a Secret> {
        match self {
            Link::Zenoh(_) => options.zenoh_secret.as_ref(),
            Link::Shm(_) => None,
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

/// The experiment's iceoryx2 services, made again from scratch when what a dead run left
/// is damaged.
fn create_ports(
    experiment: &Experiment,
    sizing: Sizing,
    name: &str,
) -> Result<OrchestratorPorts, IpcError> {
    OrchestratorPorts::create(experiment, sizing).or_else(|first| {
        // What a dead run left may be damaged beyond iceoryx2's own cleanup (random bytes
        // in its segments, a broken node-id counter): the name is ours and none of its
        // processes runs, so all of it goes, and the services are made again.
        let removed = experiment.wipe_all();
        tracing::warn!(
            experiment = %name,
            removed,
            "cannot create the experiment's services ({first}): removed all its shared \
             memory, trying again"
        );
        OrchestratorPorts::create(experiment, sizing).map_err(|e| {
            let message = match super::options::address_space_limit() {
                // Under a small `ulimit -v` the segments cannot be mapped: nothing is
                // damaged (a wrong cause was named before), and what the failed attempt
                // made goes too (nothing of the name runs).
                Some(limit) => {
                    experiment.wipe_all();
                    format!(
                        "its services cannot be made ({e}), even after removing all its \
                         shared memory; the address-space limit (ulimit -v) is {}, likely \
                         too small for the experiment's shared memory, which grows with the \
                         agents and the runs in flight (--in-flight)",
                        crate::input::size_text(limit)
                    )
                }
                None => format!(
                    "its shared memory is damaged and removing it did not help ({e}); look \
                     at /dev/shm/{}* and {}",
                    arson_transport::services::file_prefix(name),
                    experiment.root_dir().display()
                ),
            };
            IpcError::Damaged {
                name: name.to_string(),
                message,
            }
        })
    })
}
