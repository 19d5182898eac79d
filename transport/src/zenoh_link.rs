//! The transport across hosts (issue 16): the [`crate::link`] traits over Zenoh sessions. The
//! only module that names the `zenoh` crate.
//!
//! The wire is the same as on one host: every message is the bytes of one of this crate's
//! fixed-layout types (`bytemuck::Pod`: no padding, any bit pattern a value), read back with a
//! length check and validated by its user exactly as under iceoryx2. The orchestrator's session
//! listens (Zenoh router mode) and every agent connects to it as a client; multicast scouting is
//! off, so an experiment's sessions find each other only through the endpoint they are given.
//!
//! Key expressions are [`crate::services`]' names. One key per UAV carries its commands, their
//! control parts and wake-ups, tagged by a first byte, so that a control part sent before its
//! command arrives before it (one publisher, one key, reliable and blocking: Zenoh keeps the
//! order). Every agent holds a liveliness token `.../uav/<id>/alive`, the orchestrator one
//! `.../orchestrator/alive`: each side sees the other vanish (process killed, link cut) when
//! Zenoh's session lease runs out.
//!
//! Every link is QUIC, TLS 1.3 inside, with mutual authentication against the experiment's own
//! certificate authority ([`crate::secret`]): the orchestrator's certificate names the host it
//! listens on (the agents check it), each agent's is signed by the same authority (the
//! orchestrator checks it). An endpoint `quic/HOST:PORT` (or `tcp/HOST:PORT`, the same) is served
//! as Zenoh's `quic/HOST:PORT` (UDP); nothing listens in the clear. Not Zenoh's `tls/` link over
//! TCP: zenoh 1.10 reads and writes one rustls stream from two tasks at once (eclipse-zenoh/zenoh
//! issue 2557, unsound), and under this engine's traffic its links broke ("handshake not
//! complete"), losing live agents. Zenoh refuses a handshake that fails and logs it;
//! [`refusal_layer`] counts those refusals ([`refused_links`]) for the experiment's report.
//!
//! What arrives is queued by Zenoh's callbacks in bounded queues ([`MAX_QUEUED`] messages of each
//! kind); a queue that overflows is reported as an error by the next read, never dropped silently.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use base64::Engine as _;
use bytemuck::Pod;
use zenoh::Wait;
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::sample::{Sample, SampleKind};

use crate::link::{AgentLink, OrchestratorLink, TransportError};
use crate::secret::{Identity, Secret};
use crate::services;
use arson_protocol::Header;
use arson_protocol::agent_to_agent::{CatchupChunk, CatchupRequest, PeerPacket};
use arson_protocol::agent_to_orchestrator::Reply;
use arson_protocol::orchestrator_to_agent::{Command, Control};

/// Zenoh's session lease: a session that sent nothing for this long (four keep-alives a lease)
/// has vanished, its liveliness tokens with it. A link cut, a host down or, over QUIC (UDP), a
/// killed process is seen within it.
pub const LEASE: Duration = Duration::from_secs(3);

/// Most messages of one kind held for a reader before the queue counts as overflowing.
pub const MAX_QUEUED: usize = 1 << 16;

/// The first byte of a message on a UAV's command key.
mod tag {
    /// A [`arson_protocol::orchestrator_to_agent::Command`].
    pub(super) const COMMAND: u8 = 1;
    /// A [`arson_protocol::orchestrator_to_agent::Control`].
    pub(super) const CONTROL: u8 = 2;
    /// A wake-up without a command.
    pub(super) const WAKE: u8 = 3;
}

/// How the sessions of an experiment find each other: `quic/HOST:PORT` or `tcp/HOST:PORT` (the
/// same: every link is QUIC on that UDP port).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint(pub String);

/// What an endpoint may be, for error messages.
pub const ENDPOINT_ALLOWED: &str = "quic/HOST:PORT or tcp/HOST:PORT (the same: served as QUIC, \
     TLS 1.3 over UDP, on that port), HOST the IP address or DNS name the agents connect to (not \
     0.0.0.0 or [::]: the orchestrator's certificate names it), e.g. tcp/10.0.0.1:7447";

impl Endpoint {
    /// `text` if it is an endpoint of [`ENDPOINT_ALLOWED`]'s form, else `None`.
    pub fn parse(text: &str) -> Option<Self> {
        let rest = text
            .strip_prefix("tcp/")
            .or_else(|| text.strip_prefix("quic/"))?;
        let (host, port) = rest.rsplit_once(':')?;
        let bare = host.trim_start_matches('[').trim_end_matches(']');
        let unspecified = bare
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_unspecified());
        let valid = !bare.is_empty()
            && !unspecified
            && !bare.contains(['/', '#', '?', ' '])
            && port.parse::<u16>().is_ok_and(|p| p > 0);
        valid.then(|| Self(text.to_string()))
    }

    /// The host part: what the orchestrator's certificate names.
    pub fn host(&self) -> &str {
        let rest = self.0.split_once('/').map_or(self.0.as_str(), |(_, r)| r);
        let host = rest.rsplit_once(':').map_or(rest, |(h, _)| h);
        host.trim_start_matches('[').trim_end_matches(']')
    }

    /// The Zenoh locator: QUIC (TLS 1.3 inside, over UDP) at the same address and port.
    fn tls_locator(&self) -> String {
        let rest = self.0.split_once('/').map_or(self.0.as_str(), |(_, r)| r);
        format!("quic/{rest}")
    }

    /// A loopback endpoint on a (UDP) port that was free a moment ago (the system's pick; another
    /// process could take it before the session listens, which then fails clearly).
    pub fn free_loopback() -> Result<Self, TransportError> {
        let port = std::net::UdpSocket::bind(("127.0.0.1", 0))
            .and_then(|l| l.local_addr())
            .map_err(|e| TransportError::Zenoh {
                what: "finding a free loopback port".into(),
                message: e.to_string(),
            })?
            .port();
        Ok(Self(format!("tcp/127.0.0.1:{port}")))
    }
}

fn zerr(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> TransportError {
    let what = what.into();
    move |e| TransportError::Zenoh {
        what,
        message: e.to_string(),
    }
}

/// The bytes of `msg` after `prefix` (if any).
fn encode<T: Pod>(prefix: Option<u8>, msg: &T) -> Vec<u8> {
    let body = bytemuck::bytes_of(msg);
    let mut out = Vec::with_capacity(body.len() + 1);
    out.extend(prefix);
    out.extend_from_slice(body);
    out
}

/// A `T` read from exactly its size of bytes; `None` for any other length.
fn decode<T: Pod>(bytes: &[u8]) -> Option<T> {
    (bytes.len() == size_of::<T>()).then(|| bytemuck::pod_read_unaligned(bytes))
}

/// A session configured for one end of an experiment, its TLS links authenticated by `identity`
/// and checking the other end against `secret`'s authority.
fn open(
    mode: &str,
    listen: Option<&Endpoint>,
    connect: Option<&Endpoint>,
    secret: &Secret,
    identity: &Identity,
) -> Result<zenoh::Session, TransportError> {
    let mut config = zenoh::Config::default();
    let set = |config: &mut zenoh::Config, key: &str, value: String| {
        config
            .insert_json5(key, &value)
            .map_err(|e| TransportError::Zenoh {
                what: format!("configuring {key}"),
                message: e.to_string(),
            })
    };
    set(&mut config, "mode", format!("{mode:?}"))?;
    set(&mut config, "scouting/multicast/enabled", "false".into())?;
    set(&mut config, "scouting/gossip/enabled", "false".into())?;
    let list = |e: Option<&Endpoint>| match e {
        Some(e) => format!("[{:?}]", e.tls_locator()),
        None => "[]".into(),
    };
    // A killed process sends nothing over UDP: its session ends when the lease runs out.
    set(
        &mut config,
        "transport/link/tx/lease",
        LEASE.as_millis().to_string(),
    )?;
    // One priority lane: over QUIC Zenoh would give each priority its own stream, and a
    // declaration could then overtake... or be overtaken by the data that uses it ("unknown
    // scope"); one lane keeps everything a session sends in order, as over TCP.
    set(&mut config, "transport/unicast/qos/enabled", "false".into())?;
    set(&mut config, "listen/endpoints", list(listen))?;
    set(&mut config, "connect/endpoints", list(connect))?;
    let b64 = |pem: &str| {
        format!(
            "{:?}",
            base64::engine::general_purpose::STANDARD.encode(pem)
        )
    };
    let tls = "transport/link/tls";
    set(
        &mut config,
        &format!("{tls}/root_ca_certificate_base64"),
        b64(secret.authority_pem()),
    )?;
    set(&mut config, &format!("{tls}/enable_mtls"), "true".into())?;
    set(
        &mut config,
        &format!("{tls}/verify_name_on_connect"),
        "true".into(),
    )?;
    let side = if listen.is_some() {
        "listen"
    } else {
        "connect"
    };
    set(
        &mut config,
        &format!("{tls}/{side}_certificate_base64"),
        b64(&identity.cert_pem),
    )?;
    set(
        &mut config,
        &format!("{tls}/{side}_private_key_base64"),
        b64(&identity.key_pem),
    )?;
    zenoh::open(config)
        .wait()
        .map_err(zerr("opening a Zenoh session"))
}

/// A bounded queue filled by Zenoh's callbacks, with a signal for the waiting reader.
#[derive(Debug)]
struct Inbox<T> {
    queue: Mutex<(VecDeque<T>, bool)>,
    signal: Arc<Signal>,
}

impl<T> Inbox<T> {
    fn new(signal: Arc<Signal>) -> Arc<Self> {
        Arc::new(Self {
            queue: Mutex::new((VecDeque::new(), false)),
            signal,
        })
    }

    fn lock(&self) -> MutexGuard<'_, (VecDeque<T>, bool)> {
        self.queue
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn push(&self, item: T) {
        {
            let mut q = self.lock();
            if q.0.len() >= MAX_QUEUED {
                q.1 = true;
            } else {
                q.0.push_back(item);
            }
        }
        self.signal.raise();
    }

    fn pop(&self, what: &str) -> Result<Option<T>, TransportError> {
        let mut q = self.lock();
        if q.1 {
            return Err(TransportError::Zenoh {
                what: format!("receiving {what}"),
                message: format!("more than {MAX_QUEUED} were waiting: the reader fell behind"),
            });
        }
        Ok(q.0.pop_front())
    }
}

/// Raised by every arrival; a waiting reader sleeps on it.
#[derive(Debug, Default)]
struct Signal {
    raised: Mutex<bool>,
    wake: Condvar,
}

impl Signal {
    fn raise(&self) {
        *self
            .raised
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = true;
        self.wake.notify_all();
    }

    /// Waits until raised or `timeout` passes; whether it was raised (and lowers it).
    fn wait(&self, timeout: Duration) -> bool {
        let guard = self
            .raised
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (mut raised, _) = self
            .wake
            .wait_timeout_while(guard, timeout, |r| !*r)
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        std::mem::replace(&mut *raised, false)
    }
}

/// A message that did not decode: its size is wrong for its kind.
fn malformed(what: &str, len: usize) {
    tracing::warn!("a {what} of {len} bytes was dropped: not the size of one");
}

/// The orchestrator's end over Zenoh.
pub struct ZenohOrchestrator {
    _session: zenoh::Session,
    to_uav: Vec<Publisher<'static>>,
    replies: Arc<Inbox<Reply>>,
    signal: Arc<Signal>,
    /// Per UAV: `None` before its token was seen, then whether it holds it.
    alive: Arc<Mutex<Vec<Option<bool>>>>,
    _replies: zenoh::pubsub::Subscriber<()>,
    _liveliness: zenoh::pubsub::Subscriber<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl std::fmt::Debug for ZenohOrchestrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohOrchestrator")
            .field("agents", &self.to_uav.len())
            .finish_non_exhaustive()
    }
}

impl ZenohOrchestrator {
    /// Listens on `listen` for the `agents` agents of `experiment` that hold `secret`.
    pub fn listen(
        experiment: &str,
        agents: u32,
        listen: &Endpoint,
        secret: &Secret,
    ) -> Result<Self, TransportError> {
        let identity = secret.identity(listen.host(), true)?;
        let session = open("router", Some(listen), None, secret, &identity)?;
        let signal = Arc::new(Signal::default());
        let replies = Inbox::new(signal.clone());
        let inbox = replies.clone();
        let reply_sub = session
            .declare_subscriber(services::reply(experiment))
            .callback(move |sample: Sample| {
                let bytes = sample.payload().to_bytes();
                match decode::<Reply>(&bytes) {
                    Some(r) => inbox.push(r),
                    None => malformed("reply", bytes.len()),
                }
            })
            .wait()
            .map_err(zerr("subscribing to the replies"))?;
        let mut to_uav = Vec::with_capacity(agents as usize);
        for uav in 0..agents {
            to_uav.push(
                session
                    .declare_publisher(services::command(experiment, uav))
                    .congestion_control(CongestionControl::Block)
                    .wait()
                    .map_err(zerr(format!("the command publisher of UAV {uav}")))?,
            );
        }
        let alive = Arc::new(Mutex::new(vec![None; agents as usize]));
        let seen = alive.clone();
        let prefix = services::agent_alive_prefix(experiment);
        let live_signal = signal.clone();
        let liveliness = session
            .liveliness()
            .declare_subscriber(format!("{prefix}*/alive"))
            .history(true)
            .callback(move |sample: Sample| {
                let uav = sample
                    .key_expr()
                    .as_str()
                    .strip_prefix(&prefix)
                    .and_then(|rest| rest.strip_suffix("/alive"))
                    .and_then(|id| id.parse::<usize>().ok());
                if let Some(uav) = uav {
                    let mut alive = seen
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner);
                    if let Some(slot) = alive.get_mut(uav) {
                        *slot = Some(sample.kind() == SampleKind::Put);
                    }
                }
                live_signal.raise();
            })
            .wait()
            .map_err(zerr("watching the agents' liveliness"))?;
        let token = session
            .liveliness()
            .declare_token(services::orchestrator_alive(experiment))
            .wait()
            .map_err(zerr("declaring the orchestrator's liveliness"))?;
        Ok(Self {
            _session: session,
            to_uav,
            replies,
            signal,
            alive,
            _replies: reply_sub,
            _liveliness: liveliness,
            _token: token,
        })
    }

    /// Whether agent `uav` holds its liveliness token (it connected and has not vanished).
    pub fn is_alive(&self, uav: u32) -> bool {
        self.liveliness(uav) == Some(true)
    }

    /// Whether agent `uav` held its liveliness token and no longer does (its process ended, or
    /// the link to it was cut and Zenoh's lease ran out). Cleared by [`Self::forget`].
    pub fn has_vanished(&self, uav: u32) -> bool {
        self.liveliness(uav) == Some(false)
    }

    /// Forgets what was seen of agent `uav` (before it is started again).
    pub fn forget(&self, uav: u32) {
        if let Some(slot) = self.lock_alive().get_mut(uav as usize) {
            *slot = None;
        }
    }

    fn lock_alive(&self) -> MutexGuard<'_, Vec<Option<bool>>> {
        self.alive
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn liveliness(&self, uav: u32) -> Option<bool> {
        self.lock_alive().get(uav as usize).copied().flatten()
    }

    fn put(&self, uav: u32, bytes: Vec<u8>, what: &str) -> Result<(), TransportError> {
        let publisher = self
            .to_uav
            .get(uav as usize)
            .ok_or_else(|| TransportError::Zenoh {
                what: what.into(),
                message: format!("no UAV {uav}"),
            })?;
        publisher.put(bytes).wait().map_err(zerr(what))
    }
}

impl OrchestratorLink for ZenohOrchestrator {
    fn send_control(
        &self,
        uav: u32,
        header: Header,
        fill: impl FnOnce(&mut Control),
    ) -> Result<(), TransportError> {
        let mut control = Control::new(header);
        fill(&mut control);
        self.put(
            uav,
            encode(Some(tag::CONTROL), &control),
            "sending a control part",
        )
    }

    fn send_all(&self, uav: u32, cmds: &[Command]) -> Result<(), TransportError> {
        // Each message wakes its receiver by itself.
        for cmd in cmds {
            self.put(uav, encode(Some(tag::COMMAND), cmd), "sending a command")?;
        }
        Ok(())
    }

    fn wake(&self, uav: u32) -> Result<(), TransportError> {
        self.put(uav, vec![tag::WAKE], "waking an agent")
    }

    fn try_reply(&self) -> Result<Option<Reply>, TransportError> {
        self.replies.pop("a reply")
    }

    fn wait(&self, timeout: Duration) -> Result<(), TransportError> {
        self.signal.wait(timeout);
        Ok(())
    }

    /// Its liveliness token vanished ([`ZenohOrchestrator::has_vanished`]).
    fn vanished(&self, uav: u32) -> bool {
        self.has_vanished(uav)
    }

    /// A killed process sends nothing over UDP: its session and tokens linger until Zenoh's
    /// lease runs out. Waits at most twice [`LEASE`].
    fn await_gone(&self, uav: u32) -> bool {
        let deadline = std::time::Instant::now() + 2 * LEASE;
        while self.is_alive(uav) {
            if std::time::Instant::now() >= deadline {
                return false;
            }
            self.signal.wait(Duration::from_millis(20));
        }
        true
    }

    fn forget(&self, uav: u32) {
        ZenohOrchestrator::forget(self, uav);
    }
}

/// An agent's end over Zenoh.
pub struct ZenohAgent {
    session: zenoh::Session,
    experiment: String,
    commands: Arc<Inbox<Command>>,
    controls: Arc<Inbox<Control>>,
    peers: Arc<Inbox<PeerPacket>>,
    catchups: Arc<Inbox<Query>>,
    signal: Arc<Signal>,
    orchestrator_seen: Arc<AtomicBool>,
    orchestrator_gone: Arc<AtomicBool>,
    reply: Publisher<'static>,
    peers_out: Publisher<'static>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _catchup: zenoh::query::Queryable<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl std::fmt::Debug for ZenohAgent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohAgent")
            .field("experiment", &self.experiment)
            .finish_non_exhaustive()
    }
}

impl ZenohAgent {
    /// Connects UAV `uav` of `experiment` to the orchestrator at `connect`, both holding
    /// `secret`.
    pub fn connect(
        experiment: &str,
        uav: u32,
        connect: &Endpoint,
        secret: &Secret,
    ) -> Result<Self, TransportError> {
        let identity = secret.identity(&format!("arson uav {uav}"), false)?;
        let session = open("client", None, Some(connect), secret, &identity)?;
        let signal = Arc::new(Signal::default());
        let commands = Inbox::new(signal.clone());
        let controls = Inbox::new(signal.clone());
        let peers = Inbox::new(Arc::new(Signal::default()));
        let catchups = Inbox::new(signal.clone());
        let (cmd_in, ctl_in, wake) = (commands.clone(), controls.clone(), signal.clone());
        let command_sub = session
            .declare_subscriber(services::command(experiment, uav))
            .callback(move |sample: Sample| {
                let bytes = sample.payload().to_bytes();
                match bytes.split_first() {
                    Some((&tag::COMMAND, body)) => match decode::<Command>(body) {
                        Some(c) => cmd_in.push(c),
                        None => malformed("command", body.len()),
                    },
                    Some((&tag::CONTROL, body)) => match decode::<Control>(body) {
                        Some(c) => ctl_in.push(c),
                        None => malformed("control part", body.len()),
                    },
                    Some((&tag::WAKE, _)) => wake.raise(),
                    _ => malformed("command-key message", bytes.len()),
                }
            })
            .wait()
            .map_err(zerr("subscribing to the commands"))?;
        let peers_in = peers.clone();
        let peer_sub = session
            .declare_subscriber(services::peers(experiment))
            .callback(move |sample: Sample| {
                let bytes = sample.payload().to_bytes();
                match decode::<PeerPacket>(&bytes) {
                    Some(p) => peers_in.push(p),
                    None => malformed("peer packet", bytes.len()),
                }
            })
            .wait()
            .map_err(zerr("subscribing to the peers"))?;
        let queries = catchups.clone();
        let catchup = session
            .declare_queryable(services::catchup(experiment, uav))
            .callback(move |query: Query| queries.push(query))
            .wait()
            .map_err(zerr("serving catch-ups"))?;
        let (seen, gone) = (
            Arc::new(AtomicBool::new(false)),
            Arc::new(AtomicBool::new(false)),
        );
        let (seen_cb, gone_cb, gone_signal) = (seen.clone(), gone.clone(), signal.clone());
        let orchestrator_sub = session
            .liveliness()
            .declare_subscriber(services::orchestrator_alive(experiment))
            .history(true)
            .callback(move |sample: Sample| {
                if sample.kind() == SampleKind::Put {
                    seen_cb.store(true, Ordering::Release);
                } else {
                    gone_cb.store(true, Ordering::Release);
                }
                gone_signal.raise();
            })
            .wait()
            .map_err(zerr("watching the orchestrator's liveliness"))?;
        let publisher = |key: String, what: &str| {
            session
                .declare_publisher(key)
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(zerr(what))
        };
        let reply = publisher(services::reply(experiment), "the reply publisher")?;
        let peers_out = publisher(services::peers(experiment), "the peer publisher")?;
        let token = session
            .liveliness()
            .declare_token(services::agent_alive(experiment, uav))
            .wait()
            .map_err(zerr("declaring the agent's liveliness"))?;
        Ok(Self {
            session,
            experiment: experiment.into(),
            commands,
            controls,
            peers,
            catchups,
            signal,
            orchestrator_seen: seen,
            orchestrator_gone: gone,
            reply,
            peers_out,
            _subscribers: vec![command_sub, peer_sub, orchestrator_sub],
            _catchup: catchup,
            _token: token,
        })
    }

    /// Whether the orchestrator was seen and has vanished since (its process ended or the link
    /// to it is cut).
    pub fn orchestrator_gone(&self) -> bool {
        self.orchestrator_gone.load(Ordering::Acquire)
    }

    /// Waits at most `timeout` until the orchestrator's liveliness token is seen.
    pub fn await_orchestrator(&self, timeout: Duration) -> bool {
        let start = Instant::now();
        while !self.orchestrator_seen.load(Ordering::Acquire) {
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return false;
            }
            self.signal.wait(left.min(Duration::from_millis(20)));
        }
        true
    }
}

impl AgentLink for ZenohAgent {
    fn try_command(&self) -> Result<Option<Command>, TransportError> {
        self.commands.pop("a command")
    }

    fn take_control<R>(
        &self,
        header: &Header,
        read: impl FnOnce(&Control) -> R,
    ) -> Result<Option<R>, TransportError> {
        while let Some(control) = self.controls.pop("a control part")? {
            if control.header == *header {
                return Ok(Some(read(&control)));
            }
        }
        Ok(None)
    }

    fn wait(&self, timeout: Duration) -> Result<bool, TransportError> {
        Ok(self.signal.wait(timeout))
    }

    fn send_reply(&self, reply: &Reply) -> Result<(), TransportError> {
        self.reply
            .put(encode(None, reply))
            .wait()
            .map_err(zerr("sending a reply"))
    }

    fn wake_orchestrator(&self) -> Result<(), TransportError> {
        // A reply wakes the orchestrator when it arrives.
        Ok(())
    }

    fn publish(&self, packet: &PeerPacket) -> Result<(), TransportError> {
        self.peers_out
            .put(encode(None, packet))
            .wait()
            .map_err(zerr("publishing a peer packet"))
    }

    fn try_peer(&self) -> Result<Option<PeerPacket>, TransportError> {
        self.peers.pop("a peer packet")
    }

    fn serve_catchups(
        &self,
        mut answer: impl FnMut(&CatchupRequest, &mut CatchupChunk),
    ) -> Result<usize, TransportError> {
        let mut served = 0;
        while let Some(query) = self.catchups.pop("a catch-up request")? {
            let bytes = query.payload().map(|p| p.to_bytes().into_owned());
            let Some(request) = bytes.as_deref().and_then(decode::<CatchupRequest>) else {
                malformed("catch-up request", bytes.map_or(0, |b| b.len()));
                continue;
            };
            let mut chunk = CatchupChunk::new(Default::default());
            answer(&request, &mut chunk);
            // A requester that vanished meanwhile is no reason to stop: it will ask again.
            match query
                .reply(query.key_expr().clone(), encode(None, &chunk))
                .wait()
            {
                Ok(()) => served += 1,
                Err(e) => tracing::warn!("a catch-up answer could not be sent: {e}"),
            }
        }
        Ok(served)
    }

    fn catch_up_from<R>(
        &self,
        peer: u32,
        request: &CatchupRequest,
        timeout: Duration,
        read: impl FnOnce(&CatchupChunk) -> R,
    ) -> Result<R, TransportError> {
        let what = format!("catching up from UAV {peer}");
        let replies = self
            .session
            .get(services::catchup(&self.experiment, peer))
            .payload(encode(None, request))
            .timeout(timeout)
            .wait()
            .map_err(zerr(what.clone()))?;
        let no_answer = || TransportError::Zenoh {
            what: what.clone(),
            message: format!("no answer within {timeout:?}"),
        };
        let reply = replies
            .recv_timeout(timeout)
            .map_err(zerr(what.clone()))?
            .ok_or_else(no_answer)?;
        let sample = reply.result().map_err(|e| TransportError::Zenoh {
            what: what.clone(),
            message: format!("refused: {e:?}"),
        })?;
        let bytes = sample.payload().to_bytes();
        let chunk = decode::<CatchupChunk>(&bytes).ok_or_else(|| TransportError::Zenoh {
            what: what.clone(),
            message: format!("an answer of {} bytes, not one chunk", bytes.len()),
        })?;
        Ok(read(&chunk))
    }
}

/// The refusals counted since the process started: how many, and the first few distinct reasons.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Refusals {
    /// Connections whose TLS handshake Zenoh refused.
    pub count: u64,
    /// Zenoh's reasons, distinct, at most [`MAX_REFUSAL_REASONS`].
    pub reasons: Vec<String>,
}

/// Most distinct refusal reasons kept.
pub const MAX_REFUSAL_REASONS: usize = 8;

static COUNTING: AtomicBool = AtomicBool::new(false);
static REFUSALS: Mutex<Refusals> = Mutex::new(Refusals {
    count: 0,
    reasons: Vec::new(),
});

/// The tracing target of Zenoh's QUIC listener, whose accept loop reports each failed handshake.
const TLS_TARGET: &str = "zenoh_link_commons::quic";
/// The start and the end of that report (zenoh 1.10's accept loop; the stranger tests fail if
/// they change).
const REFUSAL_START: &str = "QUIC acceptor failed: ";
const REFUSAL_MARK: &str = " Hint: increase the system open file limit.";

/// The refusals counted so far, or `None` when no [`refusal_layer`] is installed (then nothing
/// is counted).
pub fn refused_links() -> Option<Refusals> {
    COUNTING.load(Ordering::Acquire).then(|| {
        REFUSALS
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    })
}

/// Counts every TLS handshake Zenoh's listener refuses (a connection without the experiment's
/// secret, or not TLS at all): a `tracing` layer, filtered to Zenoh's TLS warnings only, that a
/// binary adds to its subscriber. Zenoh reports a refusal only as a log line; this turns it
/// into a number the experiment's report gives ([`refused_links`]).
pub fn refusal_layer<S>() -> impl tracing_subscriber::Layer<S>
where
    S: tracing::Subscriber + for<'a> tracing_subscriber::registry::LookupSpan<'a>,
{
    use tracing_subscriber::Layer as _;
    COUNTING.store(true, Ordering::Release);
    RefusalCounter.with_filter(
        tracing_subscriber::filter::Targets::new().with_target(TLS_TARGET, tracing::Level::WARN),
    )
}

/// See [`refusal_layer`].
struct RefusalCounter;

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for RefusalCounter {
    fn on_event(
        &self,
        event: &tracing::Event<'_>,
        _ctx: tracing_subscriber::layer::Context<'_, S>,
    ) {
        struct Message(String);
        impl tracing::field::Visit for Message {
            fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
                if field.name() == "message" {
                    self.0 = format!("{value:?}");
                }
            }
        }
        if *event.metadata().level() != tracing::Level::WARN {
            return;
        }
        let mut message = Message(String::new());
        event.record(&mut message);
        let Some(reason) = message.0.strip_suffix(REFUSAL_MARK) else {
            return;
        };
        let reason = reason.strip_prefix(REFUSAL_START).unwrap_or(reason);
        // Without Zenoh's " at <source file>:<line>." tail.
        let reason = reason.split(" at /").next().unwrap_or(reason);
        let mut refusals = REFUSALS
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        refusals.count += 1;
        if refusals.reasons.len() < MAX_REFUSAL_REASONS
            && !refusals.reasons.iter().any(|r| r == reason)
        {
            refusals.reasons.push(reason.to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arson_protocol::orchestrator_to_agent::command;

    /// A real Zenoh round trip on loopback: the orchestrator listens, two agents connect; a
    /// control part arrives before its command, replies and peer packets reach the other side,
    /// a catch-up is asked and answered, and a vanished agent is seen to vanish.
    #[test]
    fn messages_cross_a_real_loopback_session_in_order() {
        let exp = "ztest";
        let at = Endpoint::free_loopback().unwrap_or_else(|e| panic!("{e}"));
        let secret = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
        let orch =
            ZenohOrchestrator::listen(exp, 2, &at, &secret).unwrap_or_else(|e| panic!("{e}"));
        let agent =
            |uav| ZenohAgent::connect(exp, uav, &at, &secret).unwrap_or_else(|e| panic!("{e}"));
        let (a0, a1) = (agent(0), agent(1));
        assert!(a0.await_orchestrator(Duration::from_secs(5)));
        let deadline = Instant::now() + Duration::from_secs(5);
        while !(orch.is_alive(0) && orch.is_alive(1)) {
            assert!(Instant::now() < deadline, "agents not seen alive");
            orch.wait(Duration::from_millis(20))
                .unwrap_or_else(|e| panic!("{e}"));
        }
        let header = Header::new(arson_protocol::ORCHESTRATOR_ID, 9, 0, 5);
        orch.send_control(1, header, |c| {
            c.alive = [7; arson_protocol::AGENT_SET_WORDS]
        })
        .unwrap_or_else(|e| panic!("{e}"));
        let cmd = Command::new(header, command::RESUME);
        orch.send(1, &cmd).unwrap_or_else(|e| panic!("{e}"));
        let got = loop {
            if let Some(c) = a1.try_command().unwrap_or_else(|e| panic!("{e}")) {
                break c;
            }
            assert!(
                a1.wait(Duration::from_secs(5))
                    .unwrap_or_else(|e| panic!("{e}"))
            );
        };
        assert_eq!(got, cmd);
        let alive = a1
            .take_control(&header, |c| c.alive)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(alive, Some([7; arson_protocol::AGENT_SET_WORDS]));
        assert_eq!(a0.try_command().unwrap_or_else(|e| panic!("{e}")), None);

        // A reply reaches the orchestrator, a peer packet every agent (its sender too).
        let reply = Reply::new(
            Header::new(1, 9, 0, 3),
            arson_protocol::agent_to_orchestrator::reply::READY,
        );
        a1.send_reply(&reply).unwrap_or_else(|e| panic!("{e}"));
        let got = until(
            || orch.try_reply(),
            || orch.wait(Duration::from_millis(20)).is_ok(),
        );
        // Byte for byte (its posterior is NaN, which equals nothing).
        assert_eq!(bytemuck::bytes_of(&got), bytemuck::bytes_of(&reply));
        let plan = arson_protocol::agent_to_agent::Plan::empty(Header::new(0, 9, 0, 4));
        let packet = PeerPacket::new(None, plan);
        a0.publish(&packet).unwrap_or_else(|e| panic!("{e}"));
        for a in [&a0, &a1] {
            let got = until(
                || a.try_peer(),
                || a.wait(Duration::from_millis(20)).is_ok(),
            );
            assert_eq!(got, packet);
        }

        // A catch-up: UAV 0 asks UAV 1, which answers while it serves (as its loop does).
        let request = CatchupRequest::new(Header::new(0, 9, 0, 6));
        std::thread::scope(|scope| {
            scope.spawn(|| {
                let deadline = Instant::now() + Duration::from_secs(5);
                while Instant::now() < deadline {
                    let served = a1
                        .serve_catchups(|r, chunk| {
                            chunk.header = r.header;
                            chunk.len = 1;
                        })
                        .unwrap_or_else(|e| panic!("{e}"));
                    if served > 0 {
                        return;
                    }
                    let _ = a1.wait(Duration::from_millis(20));
                }
                panic!("no catch-up request came");
            });
            let (header, n) = a0
                .catch_up_from(1, &request, Duration::from_secs(5), |c| (c.header, c.len))
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!((header, n), (request.header, 1));
        });

        // UAV 1 vanishes: the orchestrator sees it; the orchestrator vanishes: UAV 0 sees it.
        drop(a1);
        let deadline = Instant::now() + Duration::from_secs(5);
        while orch.is_alive(1) {
            assert!(Instant::now() < deadline, "UAV 1 still seen alive");
            let _ = orch.wait(Duration::from_millis(20));
        }
        assert!(orch.is_alive(0));
        assert!(!a0.orchestrator_gone());
        drop(orch);
        let deadline = Instant::now() + Duration::from_secs(5);
        while !a0.orchestrator_gone() {
            assert!(
                Instant::now() < deadline,
                "the orchestrator still seen alive"
            );
            let _ = a0.wait(Duration::from_millis(20));
        }
    }

    /// A session with another experiment's secret is refused by the listener and counted; what
    /// is not QUIC at all finds nothing to talk to; a member still joins after them.
    #[test]
    fn connections_without_the_secret_are_refused_and_counted() {
        use tracing_subscriber::layer::SubscriberExt as _;
        use tracing_subscriber::util::SubscriberInitExt as _;
        let _ = tracing_subscriber::registry()
            .with(refusal_layer())
            .try_init();
        let exp = "zstrangers";
        let at = Endpoint::free_loopback().unwrap_or_else(|e| panic!("{e}"));
        let secret = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
        let orch =
            ZenohOrchestrator::listen(exp, 2, &at, &secret).unwrap_or_else(|e| panic!("{e}"));
        let counted = || refused_links().map(|r| r.count);
        let before = counted().unwrap_or_else(|| panic!("the counting layer is installed"));

        let stranger = Secret::generate().unwrap_or_else(|e| panic!("{e}"));
        match ZenohAgent::connect(exp, 0, &at, &stranger) {
            Err(e) => eprintln!("the stranger's session did not open: {e}"),
            Ok(agent) => assert!(
                !agent.await_orchestrator(Duration::from_secs(2)),
                "a stranger saw the orchestrator"
            ),
        }
        // One that trusts the experiment's authority (its certificate is no secret) but has no
        // certificate signed by it: the orchestrator's own check refuses it (a stranger who
        // refuses the orchestrator first, as above, would pass even without that check).
        let forged = stranger
            .identity("arson uav 0", false)
            .unwrap_or_else(|e| panic!("{e}"));
        let counted_before = counted().unwrap_or(0);
        let seen = Arc::new(AtomicBool::new(false));
        let saw = seen.clone();
        let forged_session = open("client", None, Some(&at), &secret, &forged).ok();
        let _sub = forged_session.as_ref().map(|session| {
            session
                .liveliness()
                .declare_subscriber(services::orchestrator_alive(exp))
                .history(true)
                .callback(move |_| saw.store(true, Ordering::Release))
                .wait()
        });
        let deadline = Instant::now() + Duration::from_secs(5);
        while counted().unwrap_or(0) <= counted_before {
            assert!(
                Instant::now() < deadline,
                "the forged client was not refused: {:?}",
                refused_links()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        // Refused in the handshake: it never had a session to see the orchestrator's token on.
        assert!(
            !seen.load(Ordering::Acquire),
            "a forged client saw the orchestrator"
        );
        let addr = at.0.trim_start_matches("tcp/");
        // Nothing listens in the clear; datagrams that are not QUIC are dropped, uncounted.
        assert!(std::net::TcpStream::connect(addr).is_err());
        let udp = std::net::UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
        udp.send_to(b"PUT arson/** HTTP/1.0\r\n\r\n", addr)
            .unwrap_or_else(|e| panic!("{e}"));

        let deadline = Instant::now() + Duration::from_secs(5);
        while counted().unwrap_or(0) < before + 2 {
            assert!(
                Instant::now() < deadline,
                "refusals counted: {:?}, before {before}",
                refused_links()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        eprintln!("{:?}", refused_links());
        assert!(!orch.is_alive(0), "the stranger is not an agent");
        let member = ZenohAgent::connect(exp, 1, &at, &secret).unwrap_or_else(|e| panic!("{e}"));
        assert!(member.await_orchestrator(Duration::from_secs(5)));
        let deadline = Instant::now() + Duration::from_secs(5);
        while !orch.is_alive(1) {
            assert!(Instant::now() < deadline, "the member is not seen");
            let _ = orch.wait(Duration::from_millis(20));
        }
    }

    /// Polls `next` until it yields, waiting with `wait` in between, for at most 5 s.
    fn until<T>(
        next: impl Fn() -> Result<Option<T>, TransportError>,
        wait: impl Fn() -> bool,
    ) -> T {
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            if let Some(t) = next().unwrap_or_else(|e| panic!("{e}")) {
                return t;
            }
            assert!(Instant::now() < deadline, "nothing came within 5 s");
            wait();
        }
    }

    #[test]
    fn a_message_of_the_wrong_size_does_not_decode() {
        let cmd = Command::new(Header::new(0, 1, 0, 0), command::DECIDE);
        let bytes = encode(None, &cmd);
        assert_eq!(decode::<Command>(&bytes), Some(cmd));
        assert_eq!(decode::<Command>(&bytes[1..]), None);
        assert_eq!(decode::<Reply>(&bytes), None);
    }
}
