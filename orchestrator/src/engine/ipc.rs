//! The multi-process engine: one `arson-agent` OS process per UAV, over iceoryx2.
//!
//! The orchestrator claims an experiment name (a free slot `arson0` .. `arson63`, or the name it
//! is given), removes what a killed earlier run of that name left in shared memory, creates every
//! service sized from M, starts the M agent processes, waits until each is ready and configured,
//! and keeps them for every run of the experiment (a `RUN_START` per run, not a respawn). The
//! event loop is [`super::run_one`], the same as in-process: this fleet only moves its calls over
//! iceoryx2. Every wait is bounded. On drop the agents are shut down (killed if they do not exit
//! within 2 s) and reaped, and the experiment's shared memory is removed.
//!
//! Faults: a scheduled loss sends SIGKILL to the agent's process. An agent that dies by itself (a
//! `kill -9` from outside) is noticed when it exits (its child status, checked while waiting and
//! at least every 10 ms between decisions) and reported to the loop as lost; a scan of iceoryx2's
//! dead nodes then removes what it left. A restart spawns a new process that replays its journal
//! (in the journal folder) and catches up from the live agents. A run starts with every UAV alive:
//! agents lost in the previous run are started afresh. Replies are checked (version, experiment
//! and run, sender, sequence number); refused ones are counted per kind and logged once per kind.

use std::fs::File;
use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use arson_agents::Outbox;
use arson_agents::journal::journal_path;
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::agent_to_orchestrator::{Confirmation, Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{Command, Observation, RunStart, Setup, command};
use arson_protocol::rejection::{KINDS, Rejection, RejectionCounts};
use arson_protocol::transport::{Experiment, OrchestratorPorts, Sizing, TransportError};
use arson_protocol::{Header, MAX_PLAN_LEN, ORCHESTRATOR_ID, PROTOCOL_VERSION};

use super::{Fleet, Outcome, Resume};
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
    /// Folder for the agents' run journals, kept afterwards; without it a temporary folder is
    /// used and removed at the end.
    pub journal_dir: Option<PathBuf>,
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
            journal_dir: None,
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
    /// The journal folder could not be used.
    #[error("cannot use journal folder {path}: {message}")]
    Journal {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        message: String,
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

/// Removes what dead processes of `experiment` left: through iceoryx2 first, then (with `wipe`,
/// only while no process of the experiment runs) whatever files are still there.
fn clean(experiment: &Experiment, what: &str, wipe: bool) {
    match experiment.remove_dead_nodes() {
        Ok(names) if names.is_empty() => {}
        Ok(names) => tracing::info!(
            experiment = experiment.name(),
            nodes = ?names,
            "removed what {what}"
        ),
        Err(e) => tracing::info!(
            experiment = experiment.name(),
            "iceoryx2 could not remove what {what}: {e}"
        ),
    }
    if !wipe {
        return;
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
    Restarting { run: u32 },
    Deciding { t_s: f64, run: u32 },
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Starting => write!(f, "while starting"),
            Phase::Configuring => write!(f, "while configuring"),
            Phase::Restarting { run } => write!(f, "while restarting in run {run}"),
            Phase::Deciding { t_s, run } => write!(f, "deciding at t = {t_s} s in run {run}"),
        }
    }
}

/// Why a wait for a reply ended without one.
enum WaitError {
    /// The agent waited for died.
    Died,
    /// Anything else.
    Failed(IpcError),
}

impl From<IpcError> for WaitError {
    fn from(e: IpcError) -> Self {
        WaitError::Failed(e)
    }
}

impl From<TransportError> for WaitError {
    fn from(e: TransportError) -> Self {
        WaitError::Failed(e.into())
    }
}

/// `r` must be of `kind`: an error reply is the agent's refusal, another kind breaks the protocol.
fn expect_kind(r: &Reply, kind: u32, during: &Phase) -> Result<(), IpcError> {
    let uav = r.header.sender;
    if r.kind == reply::ERROR {
        return Err(IpcError::Refused {
            uav,
            code: r.error,
            detail: r.detail,
        });
    }
    if r.kind != kind {
        return Err(IpcError::Protocol {
            uav,
            message: format!("reply kind {} {during}, expected {kind}", r.kind),
        });
    }
    Ok(())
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

/// How often, at least, the agents' processes are checked between decisions.
const CHILD_CHECK_PERIOD: Duration = Duration::from_millis(10);

/// How often iceoryx2's node list is scanned for dead processes the fleet did not spawn (a killed
/// rogue or tool), whose ports are then removed.
const NODE_SCAN_PERIOD: Duration = Duration::from_secs(2);

/// M agent processes.
#[derive(Debug)]
pub struct IpcFleet {
    ports: Option<OrchestratorPorts>,
    experiment: Experiment,
    /// Each UAV's setup message (sent again to a restarted agent).
    setups: Vec<Setup>,
    /// Each UAV's process; `None` while it is dead.
    children: Vec<Option<Child>>,
    expected: Vec<u64>,
    /// Sequence number of the last reply accepted from each agent process.
    last_reply_seq: Vec<Option<u64>>,
    /// Agents found dead by the fleet itself, not yet reported to the loop.
    noticed: Vec<u32>,
    /// Replies read but not yet taken.
    inbox: std::collections::VecDeque<Reply>,
    last_check: Instant,
    last_scan: Instant,
    rejected: RejectionCounts,
    reported: [u64; KINDS],
    experiment_id: u64,
    /// Cells of the grid.
    cells: u32,
    run: u32,
    seq: u64,
    journal_dir: PathBuf,
    keep_journals: bool,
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
        clean(&experiment, "a dead earlier run left", true);
        let (journal_dir, keep_journals) = match &options.journal_dir {
            Some(dir) => (dir.clone(), true),
            None => (
                std::env::temp_dir().join("arson-journals").join(&name),
                false,
            ),
        };
        if !keep_journals {
            let _ = std::fs::remove_dir_all(&journal_dir);
        }
        std::fs::create_dir_all(&journal_dir).map_err(|e| IpcError::Journal {
            path: journal_dir.clone(),
            message: e.to_string(),
        })?;
        let sizing = Sizing {
            agents: cfg.agents as usize,
            peer_buffer: peer_buffer(cfg),
        };
        let ports = OrchestratorPorts::create(&experiment, sizing)?;
        let m = cfg.agents as usize;
        let experiment_id = cfg.experiment_id();
        let mut fleet = Self {
            ports: Some(ports),
            experiment,
            setups: (0..cfg.agents)
                .map(|uav| {
                    cfg.agent_config(uav, experiment_id)
                        .to_setup(ORCHESTRATOR_ID)
                })
                .collect(),
            children: (0..m).map(|_| None).collect(),
            expected: vec![0; m],
            last_reply_seq: vec![None; m],
            noticed: Vec::new(),
            inbox: std::collections::VecDeque::new(),
            last_check: Instant::now(),
            last_scan: Instant::now(),
            rejected: RejectionCounts::default(),
            reported: [0; KINDS],
            experiment_id,
            cells: cfg.cells() as u32,
            run: 0,
            seq: 0,
            journal_dir,
            keep_journals,
            options,
            _lock: lock,
        };
        for uav in 0..cfg.agents {
            fleet.spawn(uav)?;
        }
        match fleet.configure_all() {
            Ok(()) => {}
            Err(WaitError::Died) => {
                // Killed while starting: start them again one by one.
                tracing::warn!("an agent died while starting: starting the agents one by one");
                for slot in &mut fleet.children {
                    if let Some(mut child) = slot.take() {
                        let _ = child.kill();
                        let _ = child.wait();
                    }
                }
                for uav in 0..cfg.agents {
                    fleet.respawn_retrying(uav, &Phase::Starting)?;
                }
            }
            Err(WaitError::Failed(e)) => return Err(e),
        }
        fleet.noticed.clear();
        tracing::info!(experiment = %name, agents = cfg.agents, "agent processes ready");
        Ok(fleet)
    }

    /// The experiment's name.
    pub fn experiment_name(&self) -> &str {
        self.experiment.name()
    }

    /// Process ids of the live agents, by UAV id (0 for a dead one).
    pub fn agent_pids(&self) -> Vec<u32> {
        self.children
            .iter()
            .map(|c| c.as_ref().map_or(0, Child::id))
            .collect()
    }

    /// The folder of the agents' run journals.
    pub fn journal_dir(&self) -> &std::path::Path {
        &self.journal_dir
    }

    fn ports(&self) -> Result<&OrchestratorPorts, IpcError> {
        self.ports.as_ref().ok_or(IpcError::Interrupted)
    }

    fn header(&mut self) -> Header {
        let h = Header::new(ORCHESTRATOR_ID, self.experiment_id, self.run, self.seq);
        self.seq += 1;
        h
    }

    fn is_alive(&self, uav: u32) -> bool {
        self.children.get(uav as usize).is_some_and(Option::is_some)
    }

    fn spawn(&mut self, uav: u32) -> Result<(), IpcError> {
        use std::os::unix::process::CommandExt as _;
        let pid = std::process::id().to_string();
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
            .arg("--journal-dir")
            .arg(&self.journal_dir)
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
        self.children[uav as usize] = Some(child);
        self.last_reply_seq[uav as usize] = None;
        Ok(())
    }

    /// Reaps every agent that exited: marks it dead and notes it for the loop. Returns whether
    /// any died.
    fn check_children(&mut self) -> bool {
        self.last_check = Instant::now();
        let mut any = false;
        for (uav, slot) in self.children.iter_mut().enumerate() {
            let exited = match slot {
                Some(child) => match child.try_wait() {
                    Ok(Some(status)) => Some(status.to_string()),
                    Ok(None) => None,
                    Err(e) => Some(e.to_string()),
                },
                None => None,
            };
            if let Some(status) = exited {
                tracing::warn!(uav, %status, "agent process ended");
                *slot = None;
                self.noticed.push(uav as u32);
                any = true;
            }
        }
        if any {
            // The dead node's ports, so that a restarted agent finds room and nobody waits on it.
            clean(&self.experiment, "a dead agent left", false);
        }
        any
    }

    /// Checks `r` before it is used; a refused reply is counted (and logged the first time of
    /// its kind).
    fn accept(&mut self, r: &Reply) -> bool {
        let m = self.children.len() as u32;
        let h = &r.header;
        let verdict = if h.version != PROTOCOL_VERSION {
            Err(Rejection::Version)
        } else if h.sender >= m {
            Err(Rejection::Uav)
        } else if r.kind != reply::READY
            && (h.experiment_id != self.experiment_id
                || (matches!(r.kind, reply::DECISION | reply::RESUMED) && h.run != self.run))
        {
            Err(Rejection::Run)
        } else {
            match self.last_reply_seq[h.sender as usize] {
                Some(last) if h.seq == last => Err(Rejection::Duplicate),
                Some(last) if h.seq < last => Err(Rejection::OutOfOrder),
                _ if r.kind == reply::DECISION => self.check_decision(r),
                _ => Ok(()),
            }
        };
        match verdict {
            Ok(()) => {
                self.last_reply_seq[h.sender as usize] = Some(h.seq);
                true
            }
            Err(kind) => {
                if self.rejected.count(kind) {
                    tracing::warn!(
                        sender = h.sender,
                        "reply refused: {kind} (further ones of this kind are counted, not logged)"
                    );
                }
                false
            }
        }
    }

    /// The cells and the plan a decision reply carries must fit the grid.
    fn check_decision(&self, r: &Reply) -> Result<(), Rejection> {
        let plan = &r.packet.plan;
        if plan.len as usize > MAX_PLAN_LEN || r.n_confirmed as usize > r.confirmed.len() {
            return Err(Rejection::PlanLength);
        }
        let inside = |c: &u32| *c < self.cells;
        let evidence_ok = r.packet.has_evidence == 0 || inside(&r.packet.evidence.cell);
        if !inside(&r.next_cell)
            || !evidence_ok
            || !plan.cells().iter().all(inside)
            || !r.confirmed().iter().all(inside)
        {
            return Err(Rejection::Cell);
        }
        Ok(())
    }

    /// The next valid reply, if one is queued. Replies are read in batches and taken in
    /// (sender, sequence number) order: a batch holds everything sent before it was read, so a
    /// republished copy (which comes after its original) cannot overtake an earlier reply of the
    /// same agent and make it look out of order.
    fn try_reply(&mut self) -> Result<Option<Reply>, IpcError> {
        loop {
            if self.inbox.is_empty() {
                while let Some(r) = self.ports()?.try_reply()? {
                    self.inbox.push_back(r);
                }
                if self.inbox.len() > 1 {
                    self.inbox
                        .make_contiguous()
                        .sort_by_key(|r| (r.header.sender, r.header.seq));
                }
            }
            let Some(r) = self.inbox.pop_front() else {
                return Ok(None);
            };
            if self.accept(&r) {
                return Ok(Some(r));
            }
        }
    }

    /// The next valid reply, polling for the spin time, then sleeping on the event in short
    /// steps that check the agents and the interrupt flag, never longer than the timeout.
    /// `Died` when `waiting_for` (if any) dies first.
    fn next_reply(&mut self, waiting_for: Option<u32>, during: &Phase) -> Result<Reply, WaitError> {
        let start = Instant::now();
        loop {
            if let Some(r) = self.try_reply()? {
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
            if let Some(r) = self.try_reply()? {
                return Ok(r);
            }
            if INTERRUPTED.load(Ordering::SeqCst) {
                return Err(IpcError::Interrupted.into());
            }
            if self.check_children() {
                // A reply sent just before the death still counts.
                if let Some(r) = self.try_reply()? {
                    return Ok(r);
                }
            }
            // Whenever it was noticed: a dead agent will not answer.
            let dead = match waiting_for {
                Some(uav) => !self.is_alive(uav),
                None => self.children.iter().any(Option::is_none),
            };
            if dead {
                return Err(WaitError::Died);
            }
            if start.elapsed() >= self.options.timeout {
                return Err(IpcError::Timeout {
                    uav: waiting_for.unwrap_or(0),
                    timeout: self.options.timeout,
                    during: during.to_string(),
                }
                .into());
            }
        }
    }

    /// Waits for a reply of `kind` from every agent.
    fn await_all(&mut self, kind: u32, during: &Phase) -> Result<(), WaitError> {
        let m = self.children.len();
        let mut seen = vec![false; m];
        let mut missing = m;
        while missing > 0 {
            let r = self.next_reply(None, during)?;
            let uav = r.header.sender;
            expect_kind(&r, kind, during)?;
            match seen.get_mut(uav as usize) {
                Some(s) if !*s => {
                    *s = true;
                    missing -= 1;
                }
                _ => {
                    return Err(IpcError::Protocol {
                        uav,
                        message: format!("a second reply {during}"),
                    }
                    .into());
                }
            }
        }
        Ok(())
    }

    /// Waits for a reply of `kind` from `uav`; a valid reply of another agent is out of turn
    /// (counted as a wrong UAV id).
    fn await_one(&mut self, uav: u32, kind: u32, during: &Phase) -> Result<Reply, WaitError> {
        loop {
            let r = self.next_reply(Some(uav), during)?;
            if r.header.sender != uav {
                if self.rejected.count(Rejection::Uav) {
                    tracing::warn!(
                        sender = r.header.sender,
                        "reply out of turn refused (further ones are counted, not logged)"
                    );
                }
                continue;
            }
            expect_kind(&r, kind, during)?;
            return Ok(r);
        }
    }

    /// Waits until every agent is ready, then configures them all.
    fn configure_all(&mut self) -> Result<(), WaitError> {
        self.await_all(reply::READY, &Phase::Starting)?;
        for uav in 0..self.children.len() as u32 {
            let mut cmd = Command::new(self.header(), command::SETUP);
            cmd.setup = self.setups[uav as usize];
            self.ports()?.send(uav, &cmd)?;
        }
        self.await_all(reply::SETUP_OK, &Phase::Configuring)
    }

    /// [`IpcFleet::respawn`], tried again when the new process dies too (at most 5 times).
    fn respawn_retrying(&mut self, uav: u32, during: &Phase) -> Result<(), IpcError> {
        const ATTEMPTS: u32 = 5;
        for attempt in 1..=ATTEMPTS {
            match self.respawn(uav, during) {
                Ok(()) => return Ok(()),
                Err(WaitError::Died) if attempt < ATTEMPTS => {
                    tracing::warn!(uav, attempt, "agent died while starting: starting it again");
                }
                Err(WaitError::Died) => {
                    return Err(IpcError::Protocol {
                        uav,
                        message: format!("its process died {during}, {ATTEMPTS} times"),
                    });
                }
                Err(WaitError::Failed(e)) => return Err(e),
            }
        }
        Ok(())
    }

    /// Starts UAV `uav`'s agent process (again) and configures it.
    fn respawn(&mut self, uav: u32, during: &Phase) -> Result<(), WaitError> {
        if let Some(mut child) = self.children[uav as usize].take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        self.noticed.retain(|&u| u != uav);
        clean(&self.experiment, "a dead agent left", false);
        // What the dead process sent and nobody read (no other agent is talking now).
        self.inbox.clear();
        while self.ports()?.try_reply()?.is_some() {}
        self.spawn(uav)?;
        self.await_one(uav, reply::READY, during)?;
        let mut cmd = Command::new(self.header(), command::SETUP);
        cmd.setup = self.setups[uav as usize];
        self.ports()?.send(uav, &cmd)?;
        self.await_one(uav, reply::SETUP_OK, during)?;
        Ok(())
    }

    /// Sends `cmd` (with a fresh header) to every live agent but `except`.
    fn broadcast(&mut self, mut cmd: Command, except: u32) -> Result<(), IpcError> {
        cmd.header = self.header();
        for uav in 0..self.children.len() as u32 {
            if uav != except && self.is_alive(uav) {
                self.ports()?.send(uav, &cmd)?;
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
        for child in self.children.iter_mut().filter_map(Option::as_mut) {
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
        clean(&self.experiment, "dead agents left", true);
        if !self.keep_journals {
            let _ = std::fs::remove_dir_all(&self.journal_dir);
        }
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
        let previous = self.run;
        self.run = start.header.run;
        // Every run starts with all M UAVs: agents lost in the previous run come back afresh.
        self.check_children();
        for uav in 0..self.children.len() as u32 {
            if !self.is_alive(uav) {
                self.respawn_retrying(uav, &Phase::Restarting { run: self.run })?;
            }
        }
        self.noticed.clear();
        if !self.keep_journals && previous != self.run {
            for uav in 0..self.children.len() as u32 {
                let _ = std::fs::remove_file(journal_path(&self.journal_dir, uav, previous));
            }
        }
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

    fn decide(
        &mut self,
        uav: u32,
        obs: &Observation,
        out: &mut Outbox,
    ) -> Result<Outcome, IpcError> {
        // Once per decision, so a Ctrl-C is noticed even when no wait ever runs out.
        if INTERRUPTED.load(Ordering::Relaxed) {
            return Err(IpcError::Interrupted);
        }
        if self.last_check.elapsed() >= CHILD_CHECK_PERIOD {
            self.check_children();
            if self.last_scan.elapsed() >= NODE_SCAN_PERIOD {
                self.last_scan = Instant::now();
                clean(&self.experiment, "dead processes left", false);
            }
        }
        if !self.is_alive(uav) {
            // Found dead just now: the loop hears of it as a loss at this decision.
            self.noticed.retain(|&u| u != uav);
            return Ok(Outcome::Lost);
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
        let last = loop {
            let r = match self.await_one(uav, reply::DECISION, &during) {
                Ok(r) => r,
                Err(WaitError::Died) => {
                    // The messages it was to take wait for its restart.
                    self.expected[uav as usize] += cmd.expected_messages;
                    self.noticed.retain(|&u| u != uav);
                    out.confirmations.clear();
                    return Ok(Outcome::Lost);
                }
                Err(WaitError::Failed(e)) => return Err(e),
            };
            out.confirmations
                .extend(r.confirmed().iter().map(|&cell| Confirmation {
                    header: r.header,
                    t_s: obs.t_s,
                    cell,
                    reserved: 0,
                }));
            if r.more == 0 {
                break r;
            }
        };
        let packet = last.packet;
        if packet.plan.header.sender != uav
            || packet.plan.len == 0
            || packet.plan.cells[0] != last.next_cell
        {
            return Err(IpcError::Protocol {
                uav,
                message: "its plan and its reply disagree".into(),
            });
        }
        let mut rejected = [0; KINDS];
        rejected.copy_from_slice(&last.rejected);
        self.rejected.add(&rejected);
        out.posterior = (!last.posterior.is_nan()).then_some(last.posterior);
        out.belief_digest = last.belief_digest;
        out.evidence = (packet.has_evidence == 1).then_some(packet.evidence);
        out.plan = packet.plan;
        Ok(Outcome::Done)
    }

    fn kill(&mut self, uav: u32) -> Result<(), IpcError> {
        if let Some(mut child) = self.children[uav as usize].take() {
            tracing::info!(uav, pid = child.id(), "killing the agent (scheduled fault)");
            let _ = child.kill();
            let _ = child.wait();
            clean(&self.experiment, "a killed agent left", false);
        }
        self.noticed.retain(|&u| u != uav);
        Ok(())
    }

    fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), IpcError> {
        let mut cmd = Command::new(Header::default(), command::PEER_LOST);
        cmd.peer = lost;
        cmd.first_invalid_seq = first_invalid_seq;
        self.broadcast(cmd, lost)
    }

    fn restart(&mut self, uav: u32, resume: &Resume) -> Result<Outcome, IpcError> {
        let during = Phase::Restarting { run: self.run };
        let restarted = self.respawn(uav, &during).and_then(|()| {
            // Who is lost, and which of their messages count, before it takes up the run.
            for &(peer, first_invalid_seq) in &resume.lost {
                let mut cmd = Command::new(self.header(), command::PEER_LOST);
                cmd.peer = peer;
                cmd.first_invalid_seq = first_invalid_seq;
                self.ports()?.send(uav, &cmd)?;
            }
            let mut cmd = Command::new(self.header(), command::RESUME);
            cmd.run_start = resume.start;
            cmd.completed_decisions = resume.completed_decisions;
            cmd.alive = resume.alive;
            self.ports()?.send(uav, &cmd)?;
            self.await_one(uav, reply::RESUMED, &during)
        });
        match restarted {
            Ok(r) => {
                tracing::info!(uav, caught_up = r.detail, "agent restarted");
                Ok(Outcome::Done)
            }
            Err(WaitError::Died) => {
                self.noticed.retain(|&u| u != uav);
                Ok(Outcome::Lost)
            }
            // A peer it was catching up from died meanwhile: try again later, when that peer is
            // known lost and its messages are asked of another.
            Err(WaitError::Failed(IpcError::Refused { code, .. }))
                if code == error::RESUME_FAILED
                    && (self.check_children() || self.noticed.iter().any(|&u| u != uav)) =>
            {
                tracing::warn!(uav, "a peer died during the catch-up: restart put off");
                self.kill(uav)?;
                Ok(Outcome::Lost)
            }
            Err(WaitError::Failed(e)) => Err(e),
        }
    }

    fn peer_back(&mut self, uav: u32) -> Result<(), IpcError> {
        let mut cmd = Command::new(Header::default(), command::PEER_BACK);
        cmd.peer = uav;
        self.broadcast(cmd, uav)
    }

    fn take_lost(&mut self) -> Vec<u32> {
        let mut lost = std::mem::take(&mut self.noticed);
        lost.sort_unstable();
        lost.dedup();
        lost
    }

    fn take_rejected(&mut self) -> [u64; KINDS] {
        let mut delta = [0; KINDS];
        for (i, d) in delta.iter_mut().enumerate() {
            *d = self.rejected.counts[i] - self.reported[i];
        }
        self.reported = self.rejected.counts;
        delta
    }
}
