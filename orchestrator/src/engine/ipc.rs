//! The multi-process engine: one `arson-agent` OS process per UAV, over iceoryx2.
//!
//! The orchestrator claims an experiment name (a free slot `arson0` .. `arson63`, or the name it
//! is given), removes what a killed earlier run of that name left in shared memory, creates every
//! service sized from M, starts the M agent processes, waits until each is ready and configured,
//! and keeps them for every run of the experiment (a `RUN_START` per run, not a respawn). The
//! event loop is [`super::run_one`], the same as in-process: this fleet only moves its calls over
//! iceoryx2. Every wait is bounded, and an agent that dies ends the experiment with an error that
//! names it. On drop the agents are shut down (killed if they do not exit within 2 s) and reaped,
//! and the experiment's shared memory is removed.

use std::fs::File;
use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use arson_agents::Outbox;
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::agent_to_orchestrator::{Confirmation, Reply, reply};
use arson_protocol::orchestrator_to_agent::{Command, Observation, RunStart, command};
use arson_protocol::transport::{Experiment, OrchestratorPorts, Sizing, TransportError};
use arson_protocol::{Header, ORCHESTRATOR_ID};

use super::Fleet;
use crate::config::RunConfig;

/// Number of experiment slots tried when no name is given.
pub const SLOTS: u32 = 64;

/// Largest M the multi-process engine accepts.
pub const MAX_IPC_AGENTS: u32 = 128;

/// Largest peer queue depth (see [`peer_buffer`]).
pub const MAX_PEER_BUFFER: usize = 4096;

/// Folder of the experiment-name lock files.
pub const LOCK_DIR: &str = "/tmp/arson-ipc";

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Marks the experiment as interrupted (Ctrl-C): every wait of the engine returns with
/// [`IpcError::Interrupted`], and the fleet shuts down on drop.
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// How to start an agent process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AgentCommand {
    /// The program.
    pub program: PathBuf,
    /// Arguments before the agent's own (e.g. `agent` when `arson` itself serves as the agent).
    pub leading_args: Vec<String>,
}

impl AgentCommand {
    /// `--agent-bin` if given, else `$ARSON_AGENT_BIN`, else `arson-agent` beside this
    /// executable, else this executable's hidden `agent` subcommand (the same agent code).
    pub fn resolve(flag: Option<PathBuf>) -> Self {
        let explicit = flag.or_else(|| std::env::var_os("ARSON_AGENT_BIN").map(PathBuf::from));
        if let Some(program) = explicit {
            return Self {
                program,
                leading_args: Vec::new(),
            };
        }
        let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("arson"));
        let beside = exe.with_file_name(format!("arson-agent{}", std::env::consts::EXE_SUFFIX));
        if beside.is_file() {
            return Self {
                program: beside,
                leading_args: Vec::new(),
            };
        }
        Self {
            program: exe,
            leading_args: vec!["agent".to_string()],
        }
    }
}

/// Options of the multi-process engine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcOptions {
    /// How to start agents.
    pub agent: AgentCommand,
    /// The experiment name to use instead of a free slot.
    pub experiment: Option<String>,
    /// Longest wait for any one reply of an agent.
    pub timeout: Duration,
    /// How long the orchestrator polls for a reply before it sleeps on the event.
    pub orchestrator_spin: Duration,
    /// How long an agent polls for its next command before it sleeps (0 unless M = 1).
    pub agent_spin: Duration,
}

impl IpcOptions {
    /// Defaults for `agents` UAVs: 30 s timeout, a 50 µs orchestrator spin, and an agent spin of
    /// 50 µs only when there is one agent (otherwise a spinning agent would take a core from the
    /// one that works).
    pub fn new(agent: AgentCommand, agents: u32) -> Self {
        Self {
            agent,
            experiment: None,
            timeout: Duration::from_secs(30),
            orchestrator_spin: Duration::from_micros(50),
            agent_spin: Duration::from_micros(if agents == 1 { 50 } else { 0 }),
        }
    }
}

/// What went wrong in the multi-process engine.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// iceoryx2 failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Every experiment slot is taken by a running experiment.
    #[error("all {SLOTS} experiment slots are in use by running experiments")]
    NoFreeSlot,
    /// The requested experiment name is in use by a running experiment.
    #[error("experiment name {0:?} is in use by a running experiment")]
    NameInUse(String),
    /// The lock folder could not be used.
    #[error("cannot use lock file {path}: {message}")]
    Lock {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// An agent process could not be started.
    #[error("cannot start agent process {program} for UAV {uav}: {message}")]
    Spawn {
        /// The UAV.
        uav: u32,
        /// The program.
        program: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// An agent process died.
    #[error("the agent process of UAV {uav} died ({status}) {during}")]
    AgentDied {
        /// The UAV.
        uav: u32,
        /// How it ended.
        status: String,
        /// What the engine was doing.
        during: String,
    },
    /// An agent did not answer in time.
    #[error("UAV {uav} did not answer within {timeout:?} {during}")]
    Timeout {
        /// The UAV.
        uav: u32,
        /// The bound.
        timeout: Duration,
        /// What the engine was waiting for.
        during: String,
    },
    /// An agent refused a command.
    #[error("UAV {uav} refused a command: error code {code} (detail {detail})")]
    Refused {
        /// The UAV.
        uav: u32,
        /// One of `agent_to_orchestrator::error`.
        code: u32,
        /// Detail.
        detail: u32,
    },
    /// An agent answered out of protocol.
    #[error("UAV {uav} broke the protocol: {message}")]
    Protocol {
        /// The UAV.
        uav: u32,
        /// What was wrong.
        message: String,
    },
    /// The experiment was interrupted (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}

/// The deepest backlog of peer packets one UAV can find between two of its decisions: another
/// UAV decides at most once per shortest leg during one longest leg, plus ties and the start.
pub fn peer_buffer(cfg: &RunConfig) -> usize {
    let grid = cfg.grid();
    let max_offset = f64::from(grid.a - 1).hypot(f64::from(grid.b - 1)) * cfg.cell_m;
    let longest = max_offset.max(cfg.circle_m);
    let shortest = if grid.cells() > 1 {
        cfg.cell_m.min(cfg.circle_m)
    } else {
        cfg.circle_m
    };
    let ratio = (longest / shortest).ceil();
    if ratio.is_finite() && ratio < MAX_PEER_BUFFER as f64 {
        ratio as usize + 3
    } else {
        MAX_PEER_BUFFER + 1
    }
}

/// Removes what dead processes of `experiment` left: through iceoryx2 first, then whatever files
/// are still there. Only while no process of the experiment runs (its name is locked by us, and
/// our own agents are gone).
fn clean(experiment: &Experiment, what: &str) {
    match experiment.remove_dead_nodes() {
        Ok(0) => {}
        Ok(n) => tracing::info!(
            experiment = experiment.name(),
            nodes = n,
            "removed what {what}"
        ),
        Err(e) => tracing::info!(
            experiment = experiment.name(),
            "iceoryx2 could not remove what {what}: {e}"
        ),
    }
    let wiped = experiment.wipe();
    if wiped > 0 {
        tracing::info!(
            experiment = experiment.name(),
            files = wiped,
            "removed stale files {what}"
        );
    }
}

/// What the engine was doing when something went wrong (for error messages).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Starting,
    Configuring,
    Deciding { t_s: f64, run: u32 },
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Starting => write!(f, "while starting"),
            Phase::Configuring => write!(f, "while configuring"),
            Phase::Deciding { t_s, run } => write!(f, "deciding at t = {t_s} s in run {run}"),
        }
    }
}

/// An exclusive claim on an experiment name, held for the fleet's life (released if it dies).
#[derive(Debug)]
struct NameLock {
    _file: File,
}

fn lock_name(name: &str) -> Result<Option<NameLock>, IpcError> {
    let path = PathBuf::from(format!("{LOCK_DIR}/{name}.lock"));
    let lock_err = |e: std::io::Error| IpcError::Lock {
        path: path.clone(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(LOCK_DIR).map_err(lock_err)?;
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(lock_err)?;
    match file.try_lock() {
        Ok(()) => Ok(Some(NameLock { _file: file })),
        Err(std::fs::TryLockError::WouldBlock) => Ok(None),
        Err(std::fs::TryLockError::Error(e)) => Err(lock_err(e)),
    }
}

/// M agent processes.
#[derive(Debug)]
pub struct IpcFleet {
    ports: Option<OrchestratorPorts>,
    experiment: Experiment,
    children: Vec<Child>,
    expected: Vec<u64>,
    experiment_id: u64,
    run: u32,
    seq: u64,
    options: IpcOptions,
    _lock: NameLock,
}

impl IpcFleet {
    /// Claims an experiment name, starts `cfg.agents` agent processes and configures them.
    pub fn start(cfg: &RunConfig, options: IpcOptions) -> Result<Self, IpcError> {
        let (name, lock) = match &options.experiment {
            Some(name) => {
                let _ = Experiment::new(name)?;
                let lock = lock_name(name)?.ok_or_else(|| IpcError::NameInUse(name.clone()))?;
                (name.clone(), lock)
            }
            None => {
                let mut claimed = None;
                for slot in 0..SLOTS {
                    let name = format!("arson{slot}");
                    if let Some(lock) = lock_name(&name)? {
                        claimed = Some((name, lock));
                        break;
                    }
                }
                claimed.ok_or(IpcError::NoFreeSlot)?
            }
        };
        let experiment = Experiment::new(&name)?;
        // Agents of an orchestrator that was killed live on for up to their liveness period.
        let deadline = Instant::now() + Duration::from_secs(3);
        while experiment.alive_nodes()? > 0 {
            if Instant::now() > deadline {
                return Err(IpcError::NameInUse(name));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        clean(&experiment, "a dead earlier run left");
        let sizing = Sizing {
            agents: cfg.agents as usize,
            peer_buffer: peer_buffer(cfg),
        };
        let ports = OrchestratorPorts::create(&experiment, sizing)?;
        let mut fleet = Self {
            ports: Some(ports),
            experiment,
            children: Vec::with_capacity(cfg.agents as usize),
            expected: vec![0; cfg.agents as usize],
            experiment_id: cfg.experiment_id(),
            run: 0,
            seq: 0,
            options,
            _lock: lock,
        };
        fleet.spawn_all(cfg.agents)?;
        fleet.await_all(reply::READY, &Phase::Starting)?;
        for uav in 0..cfg.agents {
            let mut cmd = Command::new(fleet.header(), command::SETUP);
            cmd.setup = cfg
                .agent_config(uav, fleet.experiment_id)
                .to_setup(ORCHESTRATOR_ID);
            fleet.ports()?.send(uav, &cmd)?;
        }
        fleet.await_all(reply::SETUP_OK, &Phase::Configuring)?;
        tracing::info!(experiment = %name, agents = cfg.agents, "agent processes ready");
        Ok(fleet)
    }

    /// The experiment's name.
    pub fn experiment_name(&self) -> &str {
        self.experiment.name()
    }

    /// Process ids of the agents, by UAV id.
    pub fn agent_pids(&self) -> Vec<u32> {
        self.children.iter().map(Child::id).collect()
    }

    fn ports(&self) -> Result<&OrchestratorPorts, IpcError> {
        self.ports.as_ref().ok_or(IpcError::Interrupted)
    }

    fn header(&mut self) -> Header {
        let h = Header::new(ORCHESTRATOR_ID, self.experiment_id, self.run, self.seq);
        self.seq += 1;
        h
    }

    fn spawn_all(&mut self, agents: u32) -> Result<(), IpcError> {
        use std::os::unix::process::CommandExt as _;
        let pid = std::process::id().to_string();
        for uav in 0..agents {
            let a = &self.options.agent;
            let child = std::process::Command::new(&a.program)
                .args(&a.leading_args)
                .args(["--experiment", self.experiment.name()])
                .args(["--uav-id", &uav.to_string()])
                .args(["--orchestrator-pid", &pid])
                .args([
                    "--spin-us",
                    &self.options.agent_spin.as_micros().to_string(),
                ])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::inherit())
                // Their own process group: a Ctrl-C reaches the orchestrator only, which then
                // shuts the agents down in order.
                .process_group(0)
                .spawn()
                .map_err(|e| IpcError::Spawn {
                    uav,
                    program: a.program.clone(),
                    message: e.to_string(),
                })?;
            self.children.push(child);
        }
        Ok(())
    }

    /// The first agent found dead, as an error.
    fn check_children(&mut self, during: &Phase) -> Result<(), IpcError> {
        for (uav, child) in self.children.iter_mut().enumerate() {
            if let Ok(Some(status)) = child.try_wait() {
                return Err(IpcError::AgentDied {
                    uav: uav as u32,
                    status: status.to_string(),
                    during: during.to_string(),
                });
            }
        }
        Ok(())
    }

    /// The next reply, polling for the spin time, then sleeping on the event in short steps that
    /// check the agents and the interrupt flag, never longer than the timeout.
    fn next_reply(&mut self, waiting_for: u32, during: &Phase) -> Result<Reply, IpcError> {
        let start = Instant::now();
        loop {
            if let Some(r) = self.ports()?.try_reply()? {
                return Ok(r);
            }
            if start.elapsed() >= self.options.orchestrator_spin {
                break;
            }
            std::hint::spin_loop();
        }
        // Children and the interrupt flag are checked only when a wait ended without a reply,
        // so the cost of watching M processes stays off the critical path.
        const STEP: Duration = Duration::from_millis(20);
        loop {
            let elapsed = start.elapsed();
            self.ports()?
                .wait(STEP.min(self.options.timeout.saturating_sub(elapsed)))?;
            if let Some(r) = self.ports()?.try_reply()? {
                return Ok(r);
            }
            if INTERRUPTED.load(Ordering::SeqCst) {
                return Err(IpcError::Interrupted);
            }
            self.check_children(during)?;
            if start.elapsed() >= self.options.timeout {
                return Err(IpcError::Timeout {
                    uav: waiting_for,
                    timeout: self.options.timeout,
                    during: during.to_string(),
                });
            }
        }
    }

    fn await_all(&mut self, kind: u32, during: &Phase) -> Result<(), IpcError> {
        let m = self.children.len();
        let mut seen = vec![false; m];
        let mut missing = m;
        while missing > 0 {
            let first_missing = seen.iter().position(|s| !s).unwrap_or(0) as u32;
            let r = self.next_reply(first_missing, during)?;
            let uav = r.header.sender;
            if r.kind == reply::ERROR {
                return Err(IpcError::Refused {
                    uav,
                    code: r.error,
                    detail: r.detail,
                });
            }
            match seen.get_mut(uav as usize) {
                Some(s) if r.kind == kind && !*s => {
                    *s = true;
                    missing -= 1;
                }
                _ => {
                    return Err(IpcError::Protocol {
                        uav,
                        message: format!("reply kind {} {during}, expected {kind}", r.kind),
                    });
                }
            }
        }
        Ok(())
    }

    fn shutdown(&mut self) {
        if let Some(ports) = &self.ports {
            for uav in 0..self.children.len() as u32 {
                let cmd = Command::new(
                    Header::new(ORCHESTRATOR_ID, self.experiment_id, self.run, 0),
                    command::SHUTDOWN,
                );
                let _ = ports.send(uav, &cmd);
            }
        }
        let deadline = Instant::now() + Duration::from_secs(2);
        for child in &mut self.children {
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(2))
                    }
                    _ => {
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                }
            }
        }
        self.children.clear();
        drop(self.ports.take());
        clean(&self.experiment, "dead agents left");
    }
}

impl Drop for IpcFleet {
    fn drop(&mut self) {
        self.shutdown();
    }
}

impl Fleet for IpcFleet {
    type Error = IpcError;

    fn begin_run(&mut self, start: &RunStart) -> Result<(), IpcError> {
        self.run = start.header.run;
        self.expected.fill(0);
        let mut cmd = Command::new(self.header(), command::RUN_START);
        cmd.run_start = *start;
        for uav in 0..self.children.len() as u32 {
            self.ports()?.send(uav, &cmd)?;
        }
        Ok(())
    }

    fn deliver(&mut self, receiver: u32, _msg: &PeerMessage) -> Result<(), IpcError> {
        // The message itself travels agent to agent on the peer topic; the receiver is told how
        // many to expect.
        if let Some(n) = self.expected.get_mut(receiver as usize) {
            *n += 1;
        }
        Ok(())
    }

    fn decide(&mut self, uav: u32, obs: &Observation, out: &mut Outbox) -> Result<(), IpcError> {
        // Once per decision, so a Ctrl-C is noticed even when no wait ever runs out.
        if INTERRUPTED.load(Ordering::Relaxed) {
            return Err(IpcError::Interrupted);
        }
        let mut cmd = Command::new(self.header(), command::DECIDE);
        cmd.observation = *obs;
        cmd.expected_messages = std::mem::take(&mut self.expected[uav as usize]);
        self.ports()?.send(uav, &cmd)?;
        out.confirmations.clear();
        // Formatted only if something goes wrong: the critical path allocates nothing.
        let during = Phase::Deciding {
            t_s: obs.t_s,
            run: self.run,
        };
        let last_packet;
        let next_cell = loop {
            let r = self.next_reply(uav, &during)?;
            if r.header.sender != uav {
                return Err(IpcError::Protocol {
                    uav: r.header.sender,
                    message: "replied out of turn".into(),
                });
            }
            match r.kind {
                reply::DECISION => {
                    out.confirmations
                        .extend(r.confirmed().iter().map(|&cell| Confirmation {
                            header: r.header,
                            t_s: obs.t_s,
                            cell,
                            reserved: 0,
                        }));
                    if r.more == 0 {
                        last_packet = r.packet;
                        out.posterior = (!r.posterior.is_nan()).then_some(r.posterior);
                        break r.next_cell;
                    }
                }
                reply::ERROR => {
                    return Err(IpcError::Refused {
                        uav,
                        code: r.error,
                        detail: r.detail,
                    });
                }
                other => {
                    return Err(IpcError::Protocol {
                        uav,
                        message: format!("reply kind {other} to a decision"),
                    });
                }
            }
        };
        let packet = last_packet;
        if packet.plan.header.sender != uav
            || packet.plan.len == 0
            || packet.plan.cells[0] != next_cell
        {
            return Err(IpcError::Protocol {
                uav,
                message: "its plan and its reply disagree".into(),
            });
        }
        out.evidence = (packet.has_evidence == 1).then_some(packet.evidence);
        out.plan = packet.plan;
        Ok(())
    }
}
