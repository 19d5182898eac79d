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

pub mod flight;
mod link;
mod options;
mod phase;
mod process;
mod replies;
mod run_slot;
mod runs;
mod slots;
mod stderr;
pub mod wake;

use std::os::unix::process::ExitStatusExt as _;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use arson_agents::prior::PriorMap;
use arson_protocol::agent_to_orchestrator::{Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{Command, Control, PriorChunk, Setup, command};
use arson_protocol::rejection::{KINDS, RejectionCounts};
use arson_protocol::{Header, ORCHESTRATOR_ID};
use arson_transport::ipc::{Experiment, Sizing};
use arson_transport::link::OrchestratorLink;

use link::Link;
pub use options::{AgentCommand, IpcError, IpcOptions, Launch, SPIN_PER_WAKE_UP, SPIN_RANGE_US};
use phase::{Phase, WaitError};
use process::AgentProcess;
pub use slots::LOCK_DIR;
use slots::{NameLock, clean, lock_name};

use run_slot::RunSlot;

use crate::config::RunConfig;

pub use crate::engine::incident::{Incident, IncidentKind};
pub use crate::ipc_limits::{MAX_IPC_AGENTS, MAX_PEER_BUFFER, SLOTS};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Marks the experiment as interrupted (Ctrl-C): every wait of the engine returns with
/// [`IpcError::Interrupted`], and the fleet shuts down on drop.
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Lets experiments run again after [`interrupt`] (a program that goes on after an
/// interrupted experiment: ARSOn's Python package).
pub fn clear_interrupt() {
    INTERRUPTED.store(false, Ordering::SeqCst);
}

/// How often, at least, the agents' processes are checked between decisions.
const CHILD_CHECK_PERIOD: Duration = Duration::from_millis(10);

/// The crash signal an exit status names, if it names one (`SIGSEGV`, `SIGBUS`, `SIGABRT`).
fn crash_signal(status: &str) -> Option<&'static str> {
    ["SIGSEGV", "SIGBUS", "SIGABRT"]
        .into_iter()
        .find(|s| status.contains(s))
}

/// How long the failure of one agent waits for others that fail with it.
const FAILURE_GRACE: Duration = Duration::from_millis(200);

/// How often iceoryx2's node list is scanned for dead processes the fleet did not spawn (a killed
/// rogue or tool), whose ports are then removed.
const NODE_SCAN_PERIOD: Duration = Duration::from_secs(2);

/// M agent processes.
#[derive(Debug)]
pub struct IpcFleet {
    ports: Option<Link>,
    experiment: Experiment,
    /// Each UAV's setup message (sent again to a restarted agent).
    setups: Vec<Setup>,
    /// The per-cell prior, sent in pieces before every setup.
    prior_map: Option<Arc<PriorMap>>,
    /// Each UAV's process; `None` while it is dead.
    children: Vec<Option<AgentProcess>>,
    /// The runs in flight, one per slot of the agents (one run at a time: slot 0 only).
    slots: Vec<RunSlot>,
    /// Per UAV: commands not yet sent ([`IpcFleet::flush`] sends each agent's with one
    /// wake-up).
    pending: Vec<Vec<Command>>,
    /// Agents to wake after the next flush (the loop's hints).
    wakes: Vec<u32>,
    /// Sequence number of the last reply accepted from each agent process.
    last_reply_seq: Vec<Option<u64>>,
    /// Per UAV: how many agent processes were started for it (the last one's `--incarnation`
    /// is one less). Hand-started agents are not counted: they cannot be told theirs.
    started: Vec<u32>,
    /// Per UAV: how its last agent process ended, as the error of one that cannot start says.
    last_ended: Vec<Option<String>>,
    /// Hangs and crashes since the last [`IpcFleet::take_incidents`].
    incidents: Vec<Incident>,
    /// Replies read but not yet taken.
    inbox: std::collections::VecDeque<Reply>,
    /// Whether each agent process was configured (it acknowledged its setup).
    configured: Vec<bool>,
    /// Agents that failed by themselves once configured (UAV, how it ended): the experiment
    /// ends with an error naming them all.
    failures: Vec<(u32, String)>,
    last_check: Instant,
    last_scan: Instant,
    rejected: RejectionCounts,
    reported: [u64; KINDS],
    experiment_id: u64,
    /// Cells of the grid.
    cells: u32,
    seq: u64,
    journal_dir: PathBuf,
    keep_journals: bool,
    options: IpcOptions,
    _lock: NameLock,
}

impl IpcFleet {
    /// Claims an experiment name, starts `cfg.agents` agent processes and configures them.
    pub fn start(cfg: &RunConfig, options: IpcOptions) -> Result<Self, IpcError> {
        if let Some(name) = &options.experiment {
            let _ = Experiment::new(name)?;
            let lock = lock_name(name)?.ok_or_else(|| IpcError::NameInUse(name.clone()))?;
            return Self::start_as(cfg, options.clone(), name.clone(), lock);
        }
        for slot in 0..SLOTS {
            let name = format!("arson{slot}");
            let Some(lock) = lock_name(&name)? else {
                continue;
            };
            match Self::start_as(cfg, options.clone(), name.clone(), lock) {
                // A slot whose shared memory cannot be repaired is left for a human to look
                // at; the next one is tried.
                Err(IpcError::Damaged { name, message }) => {
                    tracing::warn!("skipping the automatic slot {name}: {message}");
                }
                other => return other,
            }
        }
        Err(IpcError::NoFreeSlot)
    }

    /// [`IpcFleet::start`] under the claimed name `name`.
    fn start_as(
        cfg: &RunConfig,
        options: IpcOptions,
        name: String,
        lock: NameLock,
    ) -> Result<Self, IpcError> {
        let experiment = Experiment::new(&name)?;
        await_name_free(&experiment, &name)?;
        clean(&experiment, "a dead earlier run left", true);
        // What needs no folder is checked before one is made.
        arson_transport::ipc::raise_open_file_limit(crate::ipc_limits::open_files_needed(
            cfg.agents,
        ))?;
        let (journal_dir, keep_journals, made) = journal_folder(&options, &name)?;
        let sizing = Sizing {
            agents: cfg.agents as usize,
            peer_buffer: cfg.peer_buffer(),
            in_flight: cfg.in_flight as usize,
        };
        let mut options = options;
        let ports = Link::open(cfg.transport, &mut options, &experiment, sizing, &name)?;
        let m = cfg.agents as usize;
        let in_flight = cfg.in_flight;
        let experiment_id = cfg.experiment_id();
        let mut fleet = Self {
            ports: Some(ports),
            experiment,
            setups: (0..cfg.agents)
                .map(|uav| {
                    let mut setup = cfg
                        .agent_config(uav, experiment_id)
                        .to_setup(ORCHESTRATOR_ID);
                    setup.in_flight = in_flight;
                    setup
                })
                .collect(),
            prior_map: cfg.shared_prior_map(),
            children: (0..m).map(|_| None).collect(),
            slots: (0..in_flight).map(|_| RunSlot::new(m)).collect(),
            pending: vec![Vec::new(); m],
            wakes: Vec::new(),
            last_reply_seq: vec![None; m],
            started: vec![0; m],
            last_ended: vec![None; m],
            incidents: Vec::new(),
            inbox: std::collections::VecDeque::new(),
            configured: vec![false; m],
            failures: Vec::new(),
            last_check: Instant::now(),
            last_scan: Instant::now(),
            rejected: RejectionCounts::default(),
            reported: [0; KINDS],
            experiment_id,
            cells: cfg.cells() as u32,
            seq: 0,
            journal_dir,
            keep_journals,
            options,
            _lock: lock,
        };
        // The fleet owns the folder now: its shutdown removes it.
        made.disarm();
        fleet.start_agents()?;
        fleet.slots.iter_mut().for_each(|s| s.noticed.clear());
        tracing::info!(experiment = %name, agents = cfg.agents, "agent processes ready");
        Ok(fleet)
    }

    /// The hangs and crashes of agents since the last call, in the order they happened.
    pub fn take_incidents(&mut self) -> Vec<Incident> {
        std::mem::take(&mut self.incidents)
    }

    /// UAV `uav` did not answer within the timeout: its process is killed and the UAV is lost
    /// (restarted if the run says so), like one killed from outside.
    fn lose_hung(&mut self, uav: u32, during: &Phase) {
        let timeout = self.options.timeout;
        tracing::warn!(
            uav,
            "UAV {uav} did not answer within {timeout:?} {during}: its process is killed and \
             the UAV is lost"
        );
        if let Some(mut child) = self.children[uav as usize].take() {
            self.stop(uav, &mut child);
        }
        self.configured[uav as usize] = false;
        self.pending[uav as usize].clear();
        self.notice_everywhere(uav);
        self.incidents.push(Incident {
            uav,
            kind: IncidentKind::Hung,
            detail: format!("no answer within {timeout:?} {during}; killed"),
        });
        self.clean("a hung agent left", false);
    }

    /// Removes what dead agents left in shared memory (nothing to do over Zenoh).
    fn clean(&self, what: &str, wipe: bool) {
        if self
            .ports
            .as_ref()
            .is_none_or(OrchestratorLink::in_shared_memory)
        {
            clean(&self.experiment, what, wipe);
        }
    }

    fn ports(&self) -> Result<&Link, IpcError> {
        self.ports.as_ref().ok_or(IpcError::Interrupted)
    }

    /// A header of the run in slot `slot`.
    fn header_in(&mut self, slot: usize) -> Header {
        let run = self.slots.get(slot).map_or(0, |s| s.run);
        let h = Header::new(ORCHESTRATOR_ID, self.experiment_id, run, self.seq);
        self.seq += 1;
        h
    }

    /// Every run in flight is to hear that `uav` was found dead, and holds it lost: a process
    /// started again for one run holds nothing of the others, until each takes it up again.
    fn notice_everywhere(&mut self, uav: u32) {
        lose_everywhere(&mut self.slots, uav);
    }

    fn is_alive(&self, uav: u32) -> bool {
        self.children.get(uav as usize).is_some_and(Option::is_some)
    }
}

/// [`IpcFleet::notice_everywhere`] over the slots alone.
fn lose_everywhere(slots: &mut [RunSlot], uav: u32) {
    for s in slots {
        // A run that lost it already (a scheduled loss in that run alone) knows.
        if !s.lost.contains(&uav) {
            if !s.noticed.contains(&uav) {
                s.noticed.push(uav);
            }
            s.lost.push(uav);
        }
    }
}

/// Waits (at most 3 s) until no process of an earlier orchestrator's experiment of this name
/// is alive: agents of one that was killed live on for up to their liveness period.
fn await_name_free(experiment: &Experiment, name: &str) -> Result<(), IpcError> {
    let deadline = Instant::now() + Duration::from_secs(3);
    loop {
        match experiment.alive_nodes() {
            Ok(0) => return Ok(()),
            Ok(_) if Instant::now() > deadline => {
                return Err(IpcError::NameInUse(name.to_string()));
            }
            Ok(_) => {}
            // Node files that cannot be read: damaged. Whoever used them is gone once the
            // longest an orphaned agent lives has passed (the name is ours).
            Err(e) if Instant::now() > deadline => {
                tracing::warn!(experiment = %name, "cannot list the nodes ({e}): removing them");
                return Ok(());
            }
            Err(_) => {}
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The agents' journal folder (`--journal-dir`, kept, or a temporary one of the experiment's
/// name, removed at the end), made and checked writable; with the guard that removes it
/// again if the start fails before the fleet owns it.
fn journal_folder(
    options: &IpcOptions,
    name: &str,
) -> Result<(PathBuf, bool, MadeFolder), IpcError> {
    let (journal_dir, keep_journals) = match &options.journal_dir {
        Some(dir) => (dir.clone(), true),
        None => (default_journal_root().join(name), false),
    };
    if !keep_journals {
        let _ = std::fs::remove_dir_all(&journal_dir);
    }
    // A given folder is removed only if this made it and it is still empty.
    let made = MadeFolder {
        path: journal_dir.clone(),
        whole: !keep_journals,
        armed: !journal_dir.exists(),
    };
    // Agents must be able to write there, or every one would fail at its first run.
    let probe = journal_dir.join(".arson-probe");
    std::fs::create_dir_all(&journal_dir)
        .and_then(|()| std::fs::write(&probe, b""))
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| IpcError::Journal {
            path: journal_dir.clone(),
            message: e.to_string(),
        })?;
    Ok((journal_dir, keep_journals, made))
}

impl IpcFleet {
    /// Starts every agent and configures it; when one dies while starting, starts them again
    /// one by one.
    fn start_agents(&mut self) -> Result<(), IpcError> {
        let agents = self.children.len() as u32;
        let started = Instant::now();
        for uav in 0..agents {
            self.spawn(uav)?;
        }
        tracing::debug!(
            agents,
            spawn_s = started.elapsed().as_secs_f64(),
            "agent processes spawned"
        );
        match self.configure_all() {
            Ok(()) => Ok(()),
            Err(WaitError::Died) => {
                tracing::warn!("an agent died while starting: starting the agents one by one");
                for slot in &mut self.children {
                    if let Some(mut child) = slot.take() {
                        child.kill_and_reap();
                    }
                }
                for uav in 0..agents {
                    self.respawn_retrying(0, uav, &Phase::Starting)?;
                }
                Ok(())
            }
            Err(WaitError::Failed(e)) => Err(e),
        }
    }

    /// The arguments agent `uav` is started with (`{args}` of a launch template).
    fn agent_args(&self, uav: u32) -> Vec<String> {
        let mut args = vec![
            "--experiment".to_string(),
            self.experiment.name().to_string(),
            "--uav-id".to_string(),
            uav.to_string(),
        ];
        if self.options.launch == Launch::Spawn {
            // Its parent: it exits when that is gone (a launched one watches the Zenoh
            // session instead, its parent being a shell or ssh).
            args.extend([
                "--orchestrator-pid".to_string(),
                std::process::id().to_string(),
            ]);
        }
        if let Some(link) = &self.ports {
            args.extend(link.agent_args(&self.options));
        }
        args.extend([
            "--spin-us".to_string(),
            self.options.agent_spin.as_micros().to_string(),
            "--warm-us".to_string(),
            self.options
                .prewake
                .unwrap_or_default()
                .as_micros()
                .to_string(),
            "--journal-dir".to_string(),
            self.journal_dir.display().to_string(),
            "--incarnation".to_string(),
            self.started[uav as usize].to_string(),
        ]);
        if self.keep_journals {
            args.push("--journal-all-runs".to_string());
        }
        args
    }

    /// Starts UAV `uav`'s agent as the launch says: a child, a child through the template, or
    /// (by hand) nothing to do but forget the last session and wait for its first message.
    fn spawn(&mut self, uav: u32) -> Result<(), IpcError> {
        use std::os::unix::process::CommandExt as _;
        let a = &self.options.agent;
        let args = self.agent_args(uav);
        let (program, mut command) = match &self.options.launch {
            Launch::Hand { .. } => {
                self.children[uav as usize] = Some(AgentProcess::Remote);
                self.last_reply_seq[uav as usize] = None;
                return Ok(());
            }
            Launch::Spawn => {
                let mut c = std::process::Command::new(&a.program);
                c.args(&a.leading_args).args(&args);
                (a.program.clone(), c)
            }
            Launch::Template(template) => {
                let line = Launch::command_line(template, uav, &args);
                tracing::debug!(uav, %line, "launching the agent");
                let mut c = std::process::Command::new("sh");
                c.args(["-c", &line]);
                (PathBuf::from(line), c)
            }
        };
        let secret = self
            .ports
            .as_ref()
            .and_then(|link| link.secret_for_agents(&self.options));
        let mut child = command
            .stdin(if secret.is_some() {
                Stdio::piped()
            } else {
                Stdio::null()
            })
            .stdout(Stdio::null())
            .stderr(stderr::for_agent(uav))
            // Their own process group: a Ctrl-C reaches the orchestrator only, which then
            // shuts the agents down in order (and a kill reaches all a template started).
            .process_group(0)
            .spawn()
            .map_err(|e| IpcError::Spawn {
                uav,
                program,
                message: e.to_string(),
            })?;
        if let (Some(secret), Some(mut stdin)) = (secret, child.stdin.take()) {
            use std::io::Write as _;
            // About 1 KB, within any pipe's buffer: this does not block. An agent that died
            // before reading it is found lost like any other.
            if let Err(e) = stdin.write_all(secret.to_pem().as_bytes()) {
                tracing::debug!(uav, "handing the secret to the agent: {e}");
            }
        }
        self.children[uav as usize] = Some(AgentProcess::Child(child));
        self.last_reply_seq[uav as usize] = None;
        self.started[uav as usize] += 1;
        Ok(())
    }

    /// The `--incarnation` of UAV `uav`'s process, the only one whose replies are taken; `None`
    /// for a hand-started agent (it was not told one: every agent started by hand says 0).
    pub(super) fn told_incarnation(&self, uav: u32) -> Option<u32> {
        match self.options.launch {
            Launch::Hand { .. } => None,
            Launch::Spawn | Launch::Template(_) => {
                Some(self.started.get(uav as usize)?.saturating_sub(1))
            }
        }
    }

    /// Ends agent `uav`'s process: SIGKILL to a child, `SHUTDOWN` to a hand-started one (the
    /// fleet cannot signal a process on another host).
    fn stop(&self, uav: u32, process: &mut AgentProcess) {
        if process.is_child() {
            process.kill_and_reap();
        } else if let Some(ports) = &self.ports {
            let run = self.slots.first().map_or(0, |s| s.run);
            let cmd = Command::new(
                Header::new(ORCHESTRATOR_ID, self.experiment_id, run, 0),
                command::SHUTDOWN,
            );
            let _ = ports.send(uav, &cmd);
        }
    }

    /// Reaps every agent that exited: marks it dead and notes it for the loop. Returns whether
    /// any died.
    fn check_children(&mut self) -> bool {
        self.last_check = Instant::now();
        let mut any = false;
        for (uav, slot) in self.children.iter_mut().enumerate() {
            let vanished = self.ports.as_ref().is_some_and(|l| l.vanished(uav as u32));
            let exited = match slot {
                Some(child) => match child.try_wait() {
                    // Killed (by a signal), or exited by itself: with an error, since nothing
                    // but a shutdown or a dead orchestrator ends an agent normally. One that
                    // says it lost the orchestrator, which is alive, lost its link (over Zenoh,
                    // cut: its side of the lease may run out before ours): a lost UAV, not a
                    // failure (regression: the cut-link test failed when the agent exited
                    // first).
                    Ok(Some(status))
                        if status.code()
                            == Some(i32::from(arson_agents::EXIT_ORCHESTRATOR_GONE)) =>
                    {
                        Some((
                            format!("{status}: it lost its link to the orchestrator"),
                            false,
                        ))
                    }
                    Ok(Some(status)) => Some((status.to_string(), status.signal().is_none())),
                    // Over Zenoh: its session is gone (the link to its host cut, the host
                    // down) while the process we started (e.g. ssh) still runs.
                    Ok(None) if vanished => {
                        child.kill_and_reap();
                        Some(("its Zenoh session vanished".to_string(), false))
                    }
                    Ok(None) => None,
                    Err(e) => Some((e.to_string(), false)),
                },
                None => None,
            };
            if let Some((status, by_itself)) = exited {
                *slot = None;
                self.last_ended[uav] = Some(status.clone());
                match crash_signal(&status) {
                    Some(signal) => {
                        tracing::warn!(
                            uav,
                            %status,
                            "agent process crashed ({signal}): a bug or damaged shared memory, \
                             not a fault injection; the UAV is lost"
                        );
                        self.incidents.push(Incident {
                            uav: uav as u32,
                            kind: IncidentKind::Crashed,
                            detail: format!("{signal} ({status})"),
                        });
                    }
                    None => tracing::warn!(uav, %status, "agent process ended"),
                }
                // An agent that fails once configured is a fault of the tool or the machine,
                // not a lost UAV: the experiment ends with it (one that fails while starting is
                // started again, a few times).
                if by_itself && self.configured[uav] {
                    self.failures.push((uav as u32, status.clone()));
                }
                self.configured[uav] = false;
                self.pending[uav].clear();
                lose_everywhere(&mut self.slots, uav as u32);
                any = true;
            }
        }
        if any {
            // The dead node's ports, so that a restarted agent finds room and nobody waits on it.
            self.clean("a dead agent left", false);
        }
        any
    }

    /// Runs `f` with the reply timeout set to `bound`, then restores it.
    fn with_timeout<T>(
        &mut self,
        bound: Duration,
        f: impl FnOnce(&mut Self) -> Result<T, WaitError>,
    ) -> Result<T, WaitError> {
        let timeout = std::mem::replace(&mut self.options.timeout, bound);
        let result = f(self);
        self.options.timeout = timeout;
        result
    }

    /// Waits until every agent is ready (hand-started ones within their bound), then configures
    /// them all.
    fn configure_all(&mut self) -> Result<(), WaitError> {
        if let Launch::Hand { wait } = self.options.launch {
            tracing::info!(
                "waiting up to {wait:?} for {} hand-started agents: arson-agent --connect {} \
                 --experiment {} --uav ID --key-file FILE",
                self.children.len(),
                self.options.zenoh_listen.as_deref().unwrap_or("ENDPOINT"),
                self.experiment.name()
            );
            self.with_timeout(wait, |fleet| {
                fleet.await_all(reply::READY, &Phase::WaitingForAgents)
            })?;
        } else {
            self.await_all(reply::READY, &Phase::Starting)?;
        }
        if let Some(map) = self.prior_map.clone() {
            for chunk in PriorChunk::split(map.values()) {
                for uav in 0..self.children.len() as u32 {
                    self.send_with_control(uav, command::PRIOR, |c| c.prior = chunk)?;
                }
                self.await_all(reply::PRIOR_OK, &Phase::Configuring)?;
            }
        }
        for uav in 0..self.children.len() as u32 {
            let setup = self.setups[uav as usize];
            self.send_with_control(uav, command::SETUP, |c| c.setup = setup)?;
        }
        self.await_all(reply::SETUP_OK, &Phase::Configuring)
            .map_err(|e| self.name_missing_policy(e))?;
        for (uav, c) in self.configured.iter_mut().enumerate() {
            *c = self.children[uav].is_some();
        }
        Ok(())
    }

    /// An agent's refusal of its setup for want of the policy, as [`IpcError::LacksPolicy`].
    fn name_missing_policy(&self, e: WaitError) -> WaitError {
        match e {
            WaitError::Failed(IpcError::Refused {
                uav,
                code: error::UNKNOWN_POLICY,
                ..
            }) => WaitError::Failed(IpcError::LacksPolicy {
                uav,
                policy: self
                    .setups
                    .get(uav as usize)
                    .map_or_else(String::new, |s| s.policy.lossy()),
            }),
            other => other,
        }
    }

    /// [`IpcFleet::respawn`], tried again when the new process dies too (at most 5 times).
    fn respawn_retrying(&mut self, slot: usize, uav: u32, during: &Phase) -> Result<(), IpcError> {
        const ATTEMPTS: u32 = 5;
        for attempt in 1..=ATTEMPTS {
            match self.respawn(slot, uav, during) {
                Ok(()) => return Ok(()),
                Err(WaitError::Died) if attempt < ATTEMPTS => {
                    tracing::warn!(uav, attempt, "agent died while starting: starting it again");
                }
                Err(WaitError::Died) => {
                    let address_space = options::address_space_limit();
                    return Err(IpcError::CannotStart {
                        uav,
                        attempts: ATTEMPTS,
                        during: during.to_string(),
                        last: self.last_ended[uav as usize]
                            .clone()
                            .unwrap_or_else(|| "no end seen".to_string()),
                        address_space,
                    });
                }
                Err(WaitError::Failed(e)) => return Err(e),
            }
        }
        Ok(())
    }

    /// Starts UAV `uav`'s agent process (again) for the run in `slot` and configures it.
    fn respawn(&mut self, slot: usize, uav: u32, during: &Phase) -> Result<(), WaitError> {
        if let Some(mut child) = self.children[uav as usize].take() {
            self.stop(uav, &mut child);
            self.notice_everywhere(uav);
        }
        // Started for this run: its loop knows.
        self.slots[slot].noticed.retain(|&u| u != uav);
        self.slots[slot].lost.retain(|&u| u != uav);
        self.pending[uav as usize].clear();
        self.clean("a dead agent left", false);
        if let Some(link) = &self.ports {
            if !link.await_gone(uav) {
                tracing::warn!(
                    uav,
                    "the last session of UAV {uav}'s agent is still seen alive twice Zenoh's \
                     lease after it ended; starting it again anyway"
                );
            }
            link.forget(uav);
        }
        // What the dead process sent and nobody read goes; the others' replies (of other runs in
        // flight) stay for their runs.
        self.inbox.retain(|r| r.header.sender != uav);
        while let Some(r) = self.ports()?.try_reply()? {
            if r.header.sender != uav {
                self.inbox.push_back(r);
            }
        }
        self.spawn(uav)?;
        if let Launch::Hand { wait } = self.options.launch {
            tracing::warn!(
                uav,
                "waiting up to {wait:?} for UAV {uav}'s agent to be started again by hand (or \
                 by its host's supervisor): arson-agent --connect {} --experiment {} --uav {uav} \
                 --key-file FILE",
                self.options.zenoh_listen.as_deref().unwrap_or("ENDPOINT"),
                self.experiment.name()
            );
            self.with_timeout(wait, |fleet| {
                fleet.await_one(slot, uav, reply::READY, &Phase::WaitingForAgents)
            })?;
        } else {
            self.await_one(slot, uav, reply::READY, during)?;
        }
        if let Some(map) = self.prior_map.clone() {
            for chunk in PriorChunk::split(map.values()) {
                self.send_with_control(uav, command::PRIOR, |c| c.prior = chunk)?;
                self.await_one(slot, uav, reply::PRIOR_OK, during)?;
            }
        }
        let setup = self.setups[uav as usize];
        self.send_with_control(uav, command::SETUP, |c| c.setup = setup)?;
        self.await_one(slot, uav, reply::SETUP_OK, during)
            .map_err(|e| self.name_missing_policy(e))?;
        self.configured[uav as usize] = true;
        // The other runs in flight it is lost in: the new process hears nothing of them until
        // each takes it up again (`RESUME`) or ends.
        for other in 0..self.slots.len() {
            if other != slot && self.slots[other].lost.contains(&uav) {
                self.forget_in(other, uav).map_err(WaitError::Failed)?;
            }
        }
        Ok(())
    }

    /// Sends a command of `kind` to `uav` with its control part, filled in place by `fill`.
    fn send_with_control(
        &mut self,
        uav: u32,
        kind: u32,
        fill: impl FnOnce(&mut Control),
    ) -> Result<(), IpcError> {
        self.send_with_control_in(0, uav, kind, fill)
    }

    /// [`IpcFleet::send_with_control`] for the run in `slot`: the control part goes at once, the
    /// command with the next batch (after it).
    fn send_with_control_in(
        &mut self,
        slot: usize,
        uav: u32,
        kind: u32,
        fill: impl FnOnce(&mut Control),
    ) -> Result<(), IpcError> {
        let header = self.header_in(slot);
        self.ports()?.send_control(uav, header, fill)?;
        self.queue(uav, Command::new(header, kind));
        Ok(())
    }

    /// The failure of the agents that ended by themselves, if any did. Agents failing together
    /// (a broken machine, a bad binary) rarely exit in the same instant: the others are waited
    /// for a moment (at most [`FAILURE_GRACE`]), so that the error names them all.
    fn take_failure(&mut self) -> Option<IpcError> {
        if self.failures.is_empty() {
            return None;
        }
        let until = Instant::now() + FAILURE_GRACE;
        while Instant::now() < until && self.children.iter().any(Option::is_some) {
            std::thread::sleep(Duration::from_millis(5));
            self.check_children();
        }
        Some(IpcError::AgentFailed {
            failed: std::mem::take(&mut self.failures),
        })
    }

    /// Queues `cmd` for every live agent but `except`.
    fn broadcast(&mut self, cmd: Command, except: u32) {
        // Not to a UAV lost in the command's run alone: it hears nothing of that run.
        let slot = self.slot_of(cmd.header.run);
        for uav in 0..self.children.len() as u32 {
            let lost_here = slot.is_some_and(|s| self.slots[s].lost.contains(&uav));
            if uav != except && self.is_alive(uav) && !lost_here {
                self.queue(uav, cmd);
            }
        }
    }

    fn shutdown(&mut self) {
        if let Some(ports) = &self.ports {
            let run = self.slots.first().map_or(0, |s| s.run);
            for uav in 0..self.children.len() as u32 {
                let cmd = Command::new(
                    Header::new(ORCHESTRATOR_ID, self.experiment_id, run, 0),
                    command::SHUTDOWN,
                );
                let _ = ports.send(uav, &cmd);
            }
        }
        let deadline = Instant::now() + Duration::from_secs(2);
        let children = self.children.iter_mut().filter_map(Option::as_mut);
        for child in children.filter(|c| c.is_child()) {
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(2))
                    }
                    _ => {
                        child.kill_and_reap();
                        break;
                    }
                }
            }
        }
        // A hand-started agent cannot be waited on as a process: its session is, within the
        // link's bound, before ours closes. Closing at once could lose the shutdown in flight,
        // and the agent would take the orchestrator for vanished and exit with 3 (seen in CI,
        // 2026-12-25: hand_started_agents_are_waited_for_and_give_the_runs_of_inproc).
        if let Some(ports) = &self.ports {
            for (uav, agent) in self.children.iter().enumerate() {
                if agent.as_ref().is_some_and(|a| !a.is_child()) && !ports.await_gone(uav as u32) {
                    tracing::warn!(uav, "a hand-started agent is still seen after its shutdown");
                }
            }
        }
        self.children.clear();
        drop(self.ports.take());
        self.clean("dead agents left", true);
        // iceoryx2's counter of node ids outlives the last node: removed with the name's other
        // files once no process of the experiment is left (issue 14: every name left one).
        if self.experiment.alive_nodes().is_ok_and(|n| n == 0) {
            self.experiment.wipe_all();
        }
        if !self.keep_journals {
            let _ = std::fs::remove_dir_all(&self.journal_dir);
        }
    }
}

/// Where the agents' journals live when no `--journal-dir` is given: a tmpfs (`/dev/shm`, else
/// `$XDG_RUNTIME_DIR`), so that a journal write is a copy into memory that outlives a killed
/// process, else the temporary folder.
fn default_journal_root() -> PathBuf {
    let tmpfs = [
        Some(PathBuf::from("/dev/shm")),
        std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from),
    ];
    tmpfs
        .into_iter()
        .flatten()
        .find(|d| d.is_dir())
        .unwrap_or_else(std::env::temp_dir)
        .join("arson-journals")
}

/// A journal folder made by a start that may still fail: removed on drop unless disarmed.
struct MadeFolder {
    path: PathBuf,
    /// The whole folder (the fleet's own) rather than only an empty one (a given one).
    whole: bool,
    armed: bool,
}

impl MadeFolder {
    fn disarm(mut self) {
        self.armed = false;
    }
}

impl Drop for MadeFolder {
    fn drop(&mut self) {
        if !self.armed {
            return;
        }
        let _ = if self.whole {
            std::fs::remove_dir_all(&self.path)
        } else {
            std::fs::remove_dir(&self.path)
        };
    }
}

impl Drop for IpcFleet {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Whether the fleet starts its agents as children on this host (the only launch that keeps
/// their journals at hand for a restart).
fn launch_is_spawn(options: &IpcOptions) -> bool {
    options.launch == Launch::Spawn
}
