//! The only code that touches iceoryx2: an experiment's configuration and cleanup, and the ports of
//! the orchestrator and of an agent.
//!
//! Topology of one experiment with M agents (names from [`crate::services`]):
//! - `command/<uav>`: pub/sub of [`Command`], orchestrator to one agent, with an event of the same
//!   name that wakes that agent only;
//! - `reply`: pub/sub of [`Reply`], every agent to the orchestrator, with an event that wakes it;
//! - `peers`: pub/sub of [`PeerPacket`], every agent to every other agent. Nobody is woken by it:
//!   an agent drains it when it is told to decide. (A decision's reply carries a copy of its
//!   packet, so the orchestrator does not read this topic.)
//! - `catchup/<uav>`: request-response, [`CatchupRequest`] to [`CatchupChunk`], served by one
//!   agent to a restarted one; the requester wakes the server through its command event.
//!
//! The orchestrator creates every service, sized from M, before it starts any agent; agents only
//! open them. Each experiment has its own file prefix and root folder, so experiments are isolated.

use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::NodeView as _;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use crate::services;
use arson_protocol::agent_to_agent::{CatchupChunk, CatchupRequest, PeerPacket};
use arson_protocol::agent_to_orchestrator::Reply;
use arson_protocol::orchestrator_to_agent::{Command, Control};

/// Raises this process's soft limit of open files to at least `needed` (inherited by the agent
/// processes it starts), up to the hard limit; an error names both limits when the hard limit is
/// lower. iceoryx2 keeps a file open for every connection, so the need grows with M.
pub fn raise_open_file_limit(needed: u64) -> Result<u64, TransportError> {
    use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
    let limit = getrlimit(Resource::Nofile);
    let soft = limit.current.unwrap_or(u64::MAX);
    if soft >= needed {
        return Ok(soft);
    }
    let hard = limit.maximum.unwrap_or(u64::MAX);
    if hard < needed {
        return Err(TransportError::OpenFiles { needed, soft, hard });
    }
    setrlimit(
        Resource::Nofile,
        Rlimit {
            current: Some(needed),
            maximum: limit.maximum,
        },
    )
    .map_err(|e| TransportError::Iceoryx {
        what: format!("raising the open-file limit from {soft} to {needed}"),
        message: e.to_string(),
    })?;
    Ok(needed)
}

/// Sets iceoryx2's log level from `IOX2_LOG_LEVEL`, else to errors only: what every ARSOn
/// process does before it opens a port.
pub fn quiet_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

type Ipc = ipc::Service;
type CommandPublisher = Publisher<Ipc, Shm<Command>, ()>;
type PeerService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, Shm<PeerPacket>, ()>;
type CatchupService = iceoryx2::service::port_factory::request_response::PortFactory<
    Ipc,
    Shm<CatchupRequest>,
    (),
    Shm<CatchupChunk>,
    (),
>;

pub use crate::link::TransportError;

/// A wire type as an iceoryx2 payload. The wire types are plain `#[repr(C)]` data of
/// `arson-protocol`, which knows no transport; this wrapper (of the same layout) is what
/// iceoryx2 places in shared memory. Its service type names are those of the wire types, so a
/// service made by one ARSOn process is opened by another of the same protocol version. Public
/// for the tests' hostile publisher, which must speak the same services.
#[derive(Debug, Clone, Copy)]
#[repr(transparent)]
pub struct Shm<T>(pub T);

/// Declares each wire type sendable through shared memory.
macro_rules! zero_copy_send {
    ($($wire:ty),* $(,)?) => {$(
        // Checked: a `bytemuck::Pod` type holds no pointer, reference or handle, only bytes,
        // so it means the same in every process that maps it.
        const _: fn() = || {
            fn plain_data<T: bytemuck::Pod>() {}
            plain_data::<$wire>();
        };
        // SAFETY: `$wire` is plain data (checked above) with a fixed `#[repr(C)]` layout, and
        // `Shm` is `#[repr(transparent)]` over it; the name is the wire type's, the same in
        // every ARSOn build of this protocol version.
        #[allow(unsafe_code)]
        unsafe impl ZeroCopySend for Shm<$wire> {
            unsafe fn type_name() -> &'static str {
                core::any::type_name::<$wire>()
            }
        }
    )*};
}

zero_copy_send!(
    Command,
    Control,
    Reply,
    PeerPacket,
    CatchupRequest,
    CatchupChunk
);

fn iox<E: std::fmt::Debug>(what: impl Into<String>) -> impl FnOnce(E) -> TransportError {
    let what = what.into();
    move |e| TransportError::Iceoryx {
        what,
        message: format!("{e:?}"),
    }
}

/// Root folder of every experiment's iceoryx2 files: on the shared-memory tmpfs
/// (`/dev/shm/arson`) where there is one, else `/tmp/iceoryx2` (both 14 bytes or less: see
/// [`services::MAX_EXPERIMENT_NAME_LEN`]). iceoryx2 creates some
/// files there for every node, service and port; on a disk file system (ext4 here) creating them
/// dominated the start of 64 agents (`perf`: the kernel's inode allocation).
pub fn root_folder() -> &'static str {
    static ROOT: std::sync::OnceLock<&'static str> = std::sync::OnceLock::new();
    ROOT.get_or_init(|| {
        if std::path::Path::new("/dev/shm").is_dir() {
            "/dev/shm/arson"
        } else {
            "/tmp/iceoryx2"
        }
    })
}

/// Longest wait for iceoryx2's removal of dead nodes (see [`Experiment::remove_dead_nodes`]).
pub const CLEANUP_BOUND: Duration = Duration::from_secs(2);

/// Age from which a zero-size segment counts as left by a dead creator.
pub const TORN_SEGMENT_AGE: Duration = Duration::from_secs(1);

fn remove_dead_nodes_of(config: &Config) -> Result<Vec<String>, TransportError> {
    let mut removed = Vec::new();
    let mut failures = Vec::new();
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Dead(view) = state {
            let name = view
                .details()
                .as_ref()
                .map_or_else(|| "?".to_string(), |d| d.name().to_string());
            match view.try_remove_stale_resources() {
                Ok(()) => removed.push(name),
                Err(e) => failures.push(format!("{e:?}")),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(iox("listing nodes"))?;
    if let Some(first) = failures.first() {
        return Err(TransportError::Iceoryx {
            what: format!("removing {} dead node(s)", failures.len()),
            message: first.clone(),
        });
    }
    Ok(removed)
}

/// The iceoryx2 configuration of one experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    name: String,
    config: Config,
}

impl Experiment {
    /// The configuration of experiment `name`: its own file prefix and root folder.
    pub fn new(name: &str) -> Result<Self, TransportError> {
        if !services::is_valid_experiment_name(name) {
            return Err(TransportError::Name(name.to_string()));
        }
        let mut config = Config::default();
        let prefix = services::file_prefix(name);
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(iox("file prefix"))?;
        let root = format!("{}/{name}/", root_folder());
        config
            .global
            .set_root_path(&Path::new(root.as_bytes()).map_err(iox("root path"))?);
        // The orchestrator removes what dead processes left, with a bound on the time it takes
        // (see `remove_dead_nodes`); iceoryx2's own cleanup on node creation, node drop and
        // service open has none, and would hang a new agent on a half-created segment.
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        config.global.service.cleanup_dead_nodes_on_open = false;
        Ok(Self {
            name: name.to_string(),
            config,
        })
    }

    /// The experiment's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The experiment's root folder.
    pub fn root_dir(&self) -> PathBuf {
        PathBuf::from(format!("{}/{}", root_folder(), self.name))
    }

    /// The iceoryx2 configuration every process of the experiment must use (for tools that open
    /// its services themselves, such as the test suite's rogue publisher).
    pub fn iceoryx2_config(&self) -> &Config {
        &self.config
    }

    /// Removes what dead processes of this experiment left behind; returns the names of the dead
    /// nodes removed (`?` when a node's details were unreadable).
    ///
    /// Bounded: iceoryx2 0.10 waits without end on a shared-memory segment of size zero (its
    /// creator was killed between creating and sizing it). Such segments older than
    /// [`TORN_SEGMENT_AGE`] are deleted first, and iceoryx2's cleanup runs on a helper thread that
    /// is given [`CLEANUP_BOUND`]; if it is stuck on a younger one, the call returns an error and a
    /// later call, which deletes that segment, lets the helper finish.
    pub fn remove_dead_nodes(&self) -> Result<Vec<String>, TransportError> {
        self.remove_dead_nodes_within(CLEANUP_BOUND)
    }

    /// [`Experiment::remove_dead_nodes`] with another bound on the wait.
    pub fn remove_dead_nodes_within(&self, bound: Duration) -> Result<Vec<String>, TransportError> {
        self.remove_torn_segments(TORN_SEGMENT_AGE);
        let config = self.config.clone();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("arson-iox2-cleanup".into())
            .spawn(move || {
                let _ = tx.send(remove_dead_nodes_of(&config));
            })
            .map_err(|e| TransportError::Iceoryx {
                what: "starting the cleanup thread".into(),
                message: e.to_string(),
            })?;
        match rx.recv_timeout(bound) {
            Ok(result) => result,
            Err(_) => Err(TransportError::Iceoryx {
                what: "removing dead nodes".into(),
                message: format!(
                    "not finished within {bound:?}: a segment whose creator died is in the way; a later cleanup removes it"
                ),
            }),
        }
    }

    /// Deletes this experiment's shared-memory segments of size zero last changed more than
    /// `min_age` ago: their creator died before sizing them (a live creator sizes its segment
    /// right after creating it). Returns how many.
    pub fn remove_torn_segments(&self, min_age: Duration) -> usize {
        let mut removed = 0;
        let Ok(entries) = std::fs::read_dir("/dev/shm") else {
            return 0;
        };
        for e in entries.flatten() {
            if !services::belongs_to(&e.file_name().to_string_lossy(), &self.name) {
                continue;
            }
            let Ok(meta) = e.metadata() else { continue };
            let old = meta
                .modified()
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age >= min_age);
            if meta.is_file() && meta.len() == 0 && old && std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
        removed
    }

    /// How many nodes of this experiment belong to live processes.
    pub fn alive_nodes(&self) -> Result<usize, TransportError> {
        let mut alive = 0;
        Node::<Ipc>::list(&self.config, |state| {
            if matches!(state, NodeState::Alive(_)) {
                alive += 1;
            }
            CallbackProgression::Continue
        })
        .map_err(iox("listing nodes"))?;
        Ok(alive)
    }

    /// Removes every file of this experiment, in `/dev/shm` and its root folder, but iceoryx2's
    /// persistent management file. Only for when no process of the experiment runs: iceoryx2
    /// cannot always remove what a process killed in the middle of creating its ports left.
    pub fn wipe(&self) -> usize {
        let files = self.leftovers();
        let mut removed = 0;
        for f in &files {
            if std::fs::remove_file(f).is_ok() {
                removed += 1;
            }
        }
        remove_empty_dirs(&self.root_dir());
        removed
    }

    /// [`Experiment::wipe`], and iceoryx2's persistent management file too (it holds the counter
    /// of unique node ids: damaged, no node of the name can be created). Only for when no process
    /// of the experiment runs.
    pub fn wipe_all(&self) -> usize {
        let mut removed = self.wipe();
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                if services::belongs_to(&name, &self.name)
                    && name.ends_with("global_mgmt")
                    && std::fs::remove_file(e.path()).is_ok()
                {
                    removed += 1;
                }
            }
        }
        removed
    }

    /// Files of this experiment in `/dev/shm` and in its root folder, except iceoryx2's persistent
    /// management file.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut found = Vec::new();
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                if services::belongs_to(&name, &self.name) && !name.ends_with("global_mgmt") {
                    found.push(e.path());
                }
            }
        }
        collect_files(&self.root_dir(), &mut found);
        found
    }
}

fn collect_files(dir: &std::path::Path, out: &mut Vec<PathBuf>) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                collect_files(&p, out);
            } else {
                out.push(p);
            }
        }
    }
}

fn remove_empty_dirs(dir: &std::path::Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            if e.path().is_dir() {
                remove_empty_dirs(&e.path());
            }
        }
    }
    // Fails, as it should, when the folder is not empty.
    let _ = std::fs::remove_dir(dir);
}

/// How the orchestrator sizes the services.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizing {
    /// Number of agents M.
    pub agents: usize,
    /// Depth of every peer queue (per sender and receiver) for one run: at least the number of
    /// decisions another UAV can take between two decisions of one UAV.
    pub peer_buffer: usize,
    /// Runs under way at once: every queue holds what each of them may leave in it.
    pub in_flight: usize,
}

fn node(config: &Config, name: &str) -> Result<Node<Ipc>, TransportError> {
    let name = NodeName::new(name).map_err(iox("node name"))?;
    NodeBuilder::new()
        .name(&name)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(iox("creating node"))
}

fn service_name(name: &str) -> Result<ServiceName, TransportError> {
    ServiceName::new(name).map_err(iox("service name"))
}

/// A topic from the orchestrator to one agent (one publisher, the agent's subscriber), holding
/// at most `buffer` samples the agent has not read.
fn orchestrator_to_agent_topic<T: std::fmt::Debug + ZeroCopySend>(
    node: &Node<Ipc>,
    name: &str,
    buffer: usize,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>,
    TransportError,
> {
    let name = service_name(name)?;
    node.service_builder(&name)
        .publish_subscribe::<T>()
        .max_publishers(1)
        .max_subscribers(2)
        .max_nodes(4)
        .subscriber_max_buffer_size(buffer)
        .history_size(0)
        .create()
        .map_err(iox(format!("creating service {name}")))
}

/// The orchestrator's ports.
#[derive(Debug)]
pub struct OrchestratorPorts {
    commands: Vec<(CommandPublisher, Notifier<Ipc>)>,
    controls: Vec<Publisher<Ipc, Shm<Control>, ()>>,
    reply: Subscriber<Ipc, Shm<Reply>, ()>,
    reply_listener: Listener<Ipc>,
    _peers: PeerService,
    _catchups: Vec<CatchupService>,
    _node: Node<Ipc>,
}

impl OrchestratorPorts {
    /// Creates every service of the experiment, sized for `sizing`, and the orchestrator's ports.
    pub fn create(exp: &Experiment, sizing: Sizing) -> Result<Self, TransportError> {
        let m = sizing.agents;
        let k = sizing.in_flight.max(1);
        let nodes = m + 4;
        let node = node(&exp.config, &services::orchestrator_node())?;
        let mut commands = Vec::with_capacity(m);
        let mut controls = Vec::with_capacity(m);
        let mut catchups = Vec::with_capacity(m);
        for uav in 0..m as u32 {
            // At most one SETUP, and per run in flight one RUN_START or RESUME, wait at once (a
            // run start is read before the agent's first decision of the run); 4 leaves room.
            let topic = orchestrator_to_agent_topic::<Shm<Control>>(
                &node,
                &services::control(&exp.name, uav),
                4 + k,
            )?;
            controls.push(
                topic
                    .publisher_builder()
                    .create()
                    .map_err(iox("control publisher"))?,
            );
            let name = service_name(&services::command(&exp.name, uav))?;
            // A batch holds, per run in flight, a run start or a decision and the losses and
            // returns before it.
            let topic = orchestrator_to_agent_topic::<Shm<Command>>(
                &node,
                &services::command(&exp.name, uav),
                8 * k,
            )?;
            // Notifiers: the orchestrator, and any agent that asks this one for a catch-up.
            let event = node
                .service_builder(&name)
                .event()
                .max_notifiers(m + 2)
                .max_listeners(2)
                .max_nodes(nodes)
                .create()
                .map_err(iox(format!("creating event {name}")))?;
            let publisher = topic
                .publisher_builder()
                .create()
                .map_err(iox("command publisher"))?;
            let notifier = event
                .notifier_builder()
                .create()
                .map_err(iox("command notifier"))?;
            commands.push((publisher, notifier));
            let name = service_name(&services::catchup(&exp.name, uav))?;
            catchups.push(
                node.service_builder(&name)
                    .request_response::<Shm<CatchupRequest>, Shm<CatchupChunk>>()
                    .max_servers(2)
                    .max_clients(m + 2)
                    .max_nodes(nodes)
                    .max_active_requests_per_client(1)
                    .max_response_buffer_size(2)
                    .create()
                    .map_err(iox(format!("creating service {name}")))?,
            );
        }
        let name = service_name(&services::reply(&exp.name))?;
        let reply_topic = node
            .service_builder(&name)
            .publish_subscribe::<Shm<Reply>>()
            .max_publishers(m + 2)
            .max_subscribers(2)
            .max_nodes(nodes)
            .subscriber_max_buffer_size(16 + 2 * k)
            .create()
            .map_err(iox("creating the reply service"))?;
        let reply_event = node
            .service_builder(&name)
            .event()
            .max_notifiers(m + 2)
            .max_listeners(2)
            .max_nodes(nodes)
            .create()
            .map_err(iox("creating the reply event"))?;
        let reply = reply_topic
            .subscriber_builder()
            .buffer_size(16 + 2 * k)
            .create()
            .map_err(iox("reply subscriber"))?;
        let reply_listener = reply_event
            .listener_builder()
            .create()
            .map_err(iox("reply listener"))?;
        let name = service_name(&services::peers(&exp.name))?;
        let peers_topic = node
            .service_builder(&name)
            .publish_subscribe::<Shm<PeerPacket>>()
            .max_publishers(m + 2)
            .max_subscribers(m + 2)
            .max_nodes(nodes)
            .subscriber_max_buffer_size(sizing.peer_buffer * k)
            .create()
            .map_err(iox("creating the peer service"))?;

        Ok(Self {
            commands,
            controls,
            reply,
            reply_listener,
            _peers: peers_topic,
            _catchups: catchups,
            _node: node,
        })
    }
}

/// One agent's ports.
#[derive(Debug)]
pub struct AgentPorts {
    command: Subscriber<Ipc, Shm<Command>, ()>,
    control: Subscriber<Ipc, Shm<Control>, ()>,
    command_listener: Listener<Ipc>,
    reply: Publisher<Ipc, Shm<Reply>, ()>,
    reply_notifier: Notifier<Ipc>,
    peers_out: Publisher<Ipc, Shm<PeerPacket>, ()>,
    peers_in: Subscriber<Ipc, Shm<PeerPacket>, ()>,
    catchup_server: Server<Ipc, Shm<CatchupRequest>, (), Shm<CatchupChunk>, ()>,
    experiment: String,
    node: Node<Ipc>,
}

impl AgentPorts {
    /// Opens the experiment's services as agent `uav`.
    pub fn open(exp: &Experiment, uav: u32) -> Result<Self, TransportError> {
        let node = node(&exp.config, &services::agent_node(uav))?;
        let name = service_name(&services::command(&exp.name, uav))?;
        let topic = node
            .service_builder(&name)
            .publish_subscribe::<Shm<Command>>()
            .open()
            .map_err(iox(format!("opening service {name}")))?;
        let event = node
            .service_builder(&name)
            .event()
            .open()
            .map_err(iox(format!("opening event {name}")))?;
        let command = topic
            .subscriber_builder()
            .create()
            .map_err(iox("command subscriber"))?;
        let command_listener = event
            .listener_builder()
            .create()
            .map_err(iox("command listener"))?;
        let name = service_name(&services::control(&exp.name, uav))?;
        let control = node
            .service_builder(&name)
            .publish_subscribe::<Shm<Control>>()
            .open()
            .map_err(iox(format!("opening service {name}")))?
            .subscriber_builder()
            .create()
            .map_err(iox("control subscriber"))?;
        let name = service_name(&services::reply(&exp.name))?;
        let topic = node
            .service_builder(&name)
            .publish_subscribe::<Shm<Reply>>()
            .open()
            .map_err(iox("opening the reply service"))?;
        let event = node
            .service_builder(&name)
            .event()
            .open()
            .map_err(iox("opening the reply event"))?;
        let reply = topic
            .publisher_builder()
            .create()
            .map_err(iox("reply publisher"))?;
        let reply_notifier = event
            .notifier_builder()
            .create()
            .map_err(iox("reply notifier"))?;
        let name = service_name(&services::peers(&exp.name))?;
        let topic = node
            .service_builder(&name)
            .publish_subscribe::<Shm<PeerPacket>>()
            .open()
            .map_err(iox("opening the peer service"))?;
        let peers_out = topic
            .publisher_builder()
            .create()
            .map_err(iox("peer publisher"))?;
        let peers_in = topic
            .subscriber_builder()
            .create()
            .map_err(iox("peer subscriber"))?;
        let name = service_name(&services::catchup(&exp.name, uav))?;
        let catchup_server = node
            .service_builder(&name)
            .request_response::<Shm<CatchupRequest>, Shm<CatchupChunk>>()
            .open()
            .map_err(iox(format!("opening service {name}")))?
            .server_builder()
            .create()
            .map_err(iox("catch-up server"))?;
        Ok(Self {
            command,
            control,
            command_listener,
            reply,
            reply_notifier,
            peers_out,
            peers_in,
            catchup_server,
            experiment: exp.name.clone(),
            node,
        })
    }
}

impl crate::link::OrchestratorLink for OrchestratorPorts {
    /// Publishes the control part of the next command to agent `uav` (before the command), written
    /// in place in shared memory by `fill` (the sample starts as [`Control::new`] of `header`).
    fn send_control(
        &self,
        uav: u32,
        header: arson_protocol::Header,
        fill: impl FnOnce(&mut Control),
    ) -> Result<(), TransportError> {
        let publisher = self
            .controls
            .get(uav as usize)
            .ok_or_else(|| TransportError::Iceoryx {
                what: "send".into(),
                message: format!("no UAV {uav}"),
            })?;
        let sample = publisher
            .loan_uninit()
            .map_err(iox("loaning a control sample"))?;
        let mut sample = sample.write_payload(Shm(Control::new(header)));
        fill(&mut sample.payload_mut().0);
        sample.send().map_err(iox("sending a control sample"))?;
        Ok(())
    }

    /// Sends `cmds` to agent `uav`, then wakes it once. A `Command` (128 bytes) is copied into
    /// shared memory (`send_copy`): a loan would write the same bytes.
    fn send_all(&self, uav: u32, cmds: &[Command]) -> Result<(), TransportError> {
        let (publisher, notifier) =
            self.commands
                .get(uav as usize)
                .ok_or_else(|| TransportError::Iceoryx {
                    what: "send".into(),
                    message: format!("no UAV {uav}"),
                })?;
        for cmd in cmds {
            publisher
                .send_copy(Shm(*cmd))
                .map_err(iox("sending a command"))?;
        }
        notifier.notify().map_err(iox("waking an agent"))?;
        Ok(())
    }

    /// Wakes agent `uav` without a command (it is likely to be the next to decide: it then polls
    /// for a while instead of sleeping, so its command does not wait for a wake-up).
    fn wake(&self, uav: u32) -> Result<(), TransportError> {
        if let Some((_, notifier)) = self.commands.get(uav as usize) {
            notifier.notify().map_err(iox("waking an agent"))?;
        }
        Ok(())
    }

    /// The next reply, if one is queued.
    fn try_reply(&self) -> Result<Option<Reply>, TransportError> {
        Ok(self
            .reply
            .receive()
            .map_err(iox("receiving a reply"))?
            .map(|s| s.0))
    }

    /// Sleeps until an agent signals a reply or `timeout` passes.
    fn wait(&self, timeout: Duration) -> Result<(), TransportError> {
        match self.reply_listener.timed_wait(|_| {}, timeout) {
            // A signal (e.g. Ctrl-C) ends the wait early; the caller checks why.
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(iox("waiting for a reply")(e)),
        }
    }

    /// Every service is in this host's shared memory.
    fn in_shared_memory(&self) -> bool {
        true
    }
}

impl crate::link::AgentLink for AgentPorts {
    /// Answers every catch-up request queued for this agent; returns how many. Each answer is
    /// loaned in shared memory as an empty chunk and filled there by `answer` (a chunk is some
    /// 25 KB: it is neither built on the stack nor copied).
    fn serve_catchups(
        &self,
        mut answer: impl FnMut(&CatchupRequest, &mut CatchupChunk),
    ) -> Result<usize, TransportError> {
        let mut served = 0;
        while let Some(request) = self
            .catchup_server
            .receive()
            .map_err(iox("receiving a catch-up request"))?
        {
            let sent = request
                .loan_uninit()
                .map_err(|e| format!("{e:?}"))
                .and_then(|chunk| {
                    let mut chunk = chunk.write_payload(Shm(CatchupChunk::new(Default::default())));
                    answer(&request.0, &mut chunk.payload_mut().0);
                    chunk.send().map_err(|e| format!("{e:?}"))
                });
            // A requester that died meanwhile is no reason to stop: it will be asked again.
            match sent {
                Ok(()) => served += 1,
                Err(e) => tracing::warn!("a catch-up answer could not be sent: {e}"),
            }
        }
        Ok(served)
    }

    /// Asks agent `peer` for one chunk of what `request` wants, waking it; waits at most
    /// `timeout` for the answer, which `read` reads in place.
    fn catch_up_from<R>(
        &self,
        peer: u32,
        request: &CatchupRequest,
        timeout: Duration,
        read: impl FnOnce(&CatchupChunk) -> R,
    ) -> Result<R, TransportError> {
        let name = service_name(&services::catchup(&self.experiment, peer))?;
        let client = self
            .node
            .service_builder(&name)
            .request_response::<Shm<CatchupRequest>, Shm<CatchupChunk>>()
            .open()
            .map_err(iox(format!("opening service {name}")))?
            .client_builder()
            .create()
            .map_err(iox("catch-up client"))?;
        let name = service_name(&services::command(&self.experiment, peer))?;
        let waker = self
            .node
            .service_builder(&name)
            .event()
            .open()
            .map_err(iox(format!("opening event {name}")))?
            .notifier_builder()
            .create()
            .map_err(iox("catch-up waker"))?;
        let pending = client
            .send_copy(Shm(*request))
            .map_err(iox("sending a catch-up request"))?;
        waker.notify().map_err(iox("waking a peer"))?;
        let start = std::time::Instant::now();
        let mut step = Duration::from_micros(20);
        loop {
            if let Some(r) = pending
                .receive()
                .map_err(iox("receiving a catch-up answer"))?
            {
                return Ok(read(&r.0));
            }
            if start.elapsed() >= timeout {
                return Err(TransportError::Iceoryx {
                    what: format!("catching up from UAV {peer}"),
                    message: format!("no answer within {timeout:?}"),
                });
            }
            std::thread::sleep(step);
            step = (step * 2).min(Duration::from_millis(5));
        }
    }

    /// The next command, if one is queued.
    fn try_command(&self) -> Result<Option<Command>, TransportError> {
        Ok(self
            .command
            .receive()
            .map_err(iox("receiving a command"))?
            .map(|s| s.0))
    }

    /// The control part of the command with header `header` (published before it), read in
    /// place; older control samples (of no command still to come) are skipped. `None` if it is
    /// not there.
    fn take_control<R>(
        &self,
        header: &arson_protocol::Header,
        read: impl FnOnce(&Control) -> R,
    ) -> Result<Option<R>, TransportError> {
        while let Some(sample) = self
            .control
            .receive()
            .map_err(iox("receiving a control sample"))?
        {
            if sample.0.header == *header {
                return Ok(Some(read(&sample.0)));
            }
        }
        Ok(None)
    }

    /// Sleeps until the orchestrator (or a peer asking for a catch-up) signals, or `timeout`
    /// passes; whether a signal came.
    fn wait(&self, timeout: Duration) -> Result<bool, TransportError> {
        match self.command_listener.timed_wait(|_| {}, timeout) {
            Ok(n) => Ok(n > 0),
            Err(ListenerWaitError::InterruptSignal) => Ok(false),
            Err(e) => Err(iox("waiting for a command")(e)),
        }
    }

    /// Sends a reply to the orchestrator (without waking it).
    fn send_reply(&self, reply: &Reply) -> Result<(), TransportError> {
        self.reply
            .send_copy(Shm(*reply))
            .map_err(iox("sending a reply"))?;
        Ok(())
    }

    /// Wakes the orchestrator for the replies sent since the last wake-up.
    fn wake_orchestrator(&self) -> Result<(), TransportError> {
        self.reply_notifier
            .notify()
            .map_err(iox("waking the orchestrator"))?;
        Ok(())
    }

    /// Publishes a packet to the other agents (wakes nobody).
    fn publish(&self, packet: &PeerPacket) -> Result<(), TransportError> {
        self.peers_out
            .send_copy(Shm(*packet))
            .map_err(iox("publishing a peer packet"))?;
        Ok(())
    }

    /// The next packet from a peer (or this agent's own), if one is queued.
    fn try_peer(&self) -> Result<Option<PeerPacket>, TransportError> {
        Ok(self
            .peers_in
            .receive()
            .map_err(iox("receiving a peer packet"))?
            .map(|s| s.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: names of more than about 27 bytes failed with `ResourceCreationFailed` when
    /// the orchestrator created its reply listener (the event socket's path is longer than a Unix
    /// socket path may be). The longest allowed name creates every port.
    #[test]
    fn the_longest_name_creates_every_port() {
        let mut name = format!("unit-long-{}-", std::process::id());
        while name.len() < services::MAX_EXPERIMENT_NAME_LEN {
            name.push('x');
        }
        let exp = Experiment::new(&name).unwrap_or_else(|e| panic!("{e}"));
        let sizing = Sizing {
            agents: 2,
            peer_buffer: 4,
            in_flight: 1,
        };
        let ports = OrchestratorPorts::create(&exp, sizing);
        assert!(ports.is_ok(), "{name}: {:?}", ports.err());
        let agent = AgentPorts::open(&exp, 1);
        assert!(agent.is_ok(), "{name}: {:?}", agent.err());
        drop(agent);
        drop(ports);
        exp.wipe();
    }

    /// Regression: `--ipc-name isoq` deleted the live shared memory of a running `isoq_b` (the
    /// file prefix was `isoq_`, which `isoq_b`'s files also start with, and cleanup matched by
    /// prefix). Names that are prefixes of each other, with `_` and `-`, now own only their own
    /// files.
    #[test]
    fn an_experiment_owns_only_its_own_files_when_names_are_prefixes_of_each_other() {
        let base = format!("unit-own{}", std::process::id());
        let names = [
            base.clone(),
            format!("{base}_b"),
            format!("{base}-b"),
            format!("{base}b"),
        ];
        let old = std::time::SystemTime::now() - Duration::from_secs(10);
        let mut files = Vec::new();
        for n in &names {
            let exp = Experiment::new(n).unwrap_or_else(|e| panic!("{e}"));
            for suffix in ["0123abcd_77.data", "0123abcd_78.torn"] {
                let p = PathBuf::from(format!("/dev/shm/{}{suffix}", services::file_prefix(n)));
                std::fs::write(&p, b"").unwrap_or_else(|e| panic!("{e}"));
                let f = std::fs::File::options()
                    .write(true)
                    .open(&p)
                    .unwrap_or_else(|e| panic!("{e}"));
                f.set_modified(old).unwrap_or_else(|e| panic!("{e}"));
                files.push(p);
            }
            assert_eq!(exp.leftovers().len(), 2, "{n}: {:?}", exp.leftovers());
        }
        // Wiping the shortest name removes its files and nobody else's.
        let first = Experiment::new(&names[0]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(first.remove_torn_segments(TORN_SEGMENT_AGE), 2);
        assert!(first.leftovers().is_empty());
        for n in &names[1..] {
            let exp = Experiment::new(n).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(exp.leftovers().len(), 2, "{n} lost files to {}", names[0]);
            assert_eq!(exp.wipe(), 2);
        }
        for p in files {
            let _ = std::fs::remove_file(p);
        }
    }

    /// Regression: iceoryx2 0.10 waited without end, in the removal of a dead node, on a
    /// zero-size segment whose creator was killed before sizing it (a chaos run hung there).
    /// Such segments are now deleted once they are old enough to be no live creator's.
    #[test]
    fn zero_size_segments_of_dead_creators_are_deleted_and_nothing_else() {
        let name = format!("unit-torn-{}", std::process::id());
        let exp = Experiment::new(&name).unwrap_or_else(|e| panic!("{e}"));
        let prefix = services::file_prefix(&name);
        let path = |s: &str| PathBuf::from(format!("/dev/shm/{prefix}{s}"));
        let old = std::time::SystemTime::now() - Duration::from_secs(10);
        let make = |p: &PathBuf, bytes: &[u8], modified: Option<std::time::SystemTime>| {
            std::fs::write(p, bytes).unwrap_or_else(|e| panic!("{e}"));
            if let Some(t) = modified {
                let f = std::fs::File::options()
                    .write(true)
                    .open(p)
                    .unwrap_or_else(|e| panic!("{e}"));
                f.set_modified(t).unwrap_or_else(|e| panic!("{e}"));
            }
        };
        let (torn, young, sized) = (path("torn.data"), path("young.data"), path("sized.data"));
        make(&torn, b"", Some(old));
        make(&young, b"", None);
        make(&sized, b"x", Some(old));
        assert_eq!(exp.remove_torn_segments(TORN_SEGMENT_AGE), 1);
        assert!(!torn.exists() && young.exists() && sized.exists());
        for p in [young, sized] {
            let _ = std::fs::remove_file(p);
        }
    }
}
