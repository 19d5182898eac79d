//! An agent as an OS process: one UAV's [`Agent`] state machine behind its iceoryx2 ports.
//!
//! The loop waits (blocking, no CPU) for a command from the orchestrator, with a short deadline so
//! it notices when the orchestrator is gone; on `DECIDE` it drains the peer topic into the state
//! machine, decides, publishes its packet for the other UAVs and replies. It exits on `SHUTDOWN`,
//! or by itself when its parent (the orchestrator) has died.
//!
//! Every input of the state machine goes to the run's [`Journal`] before it acts. A restarted
//! process (`RESUME`) replays its journal up to the decisions the orchestrator saw complete, then
//! asks the live UAVs over request-response for the messages it missed while down. Peer messages
//! the state machine refuses are counted per kind, logged once per kind, and reported with the
//! next decision.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use arson_protocol::agent_to_agent::{PeerMessage, PeerPacket};
use arson_protocol::agent_to_orchestrator::{MAX_CONFIRMATIONS_PER_REPLY, Reply, error, reply};
use arson_protocol::link::AgentLink;
use arson_protocol::orchestrator_to_agent::{Command, PriorChunk, RunStart, Setup, command};
use arson_protocol::rejection::{KINDS, Rejection, RejectionCounts};
use arson_protocol::secret::Secret;
use arson_protocol::transport::{AgentPorts, Experiment, TransportError};
use arson_protocol::zenoh_link::{Endpoint, ZenohAgent};
use arson_protocol::{Header, PROTOCOL_VERSION};

mod resume;
mod store;

use crate::agent::{Agent, ArrivalError, Delivery};
use crate::config::{AgentConfig, SetupError};
use crate::journal::{Journal, JournalError, JournaledMessage, Record, Retention, journal_path};
use crate::prior::PriorMapError;

/// How an agent process was started. An option given twice takes its last value (the binaries
/// set `args_override_self`), so that a launch template can override what `{args}` says, e.g. a
/// `--journal-dir` on the remote host.
#[derive(Debug, Clone, clap::Args)]
pub struct AgentArgs {
    /// The experiment's name (its iceoryx2 prefix).
    #[arg(long)]
    pub experiment: String,
    /// This agent's UAV id.
    #[arg(long, visible_alias = "uav")]
    pub uav_id: u32,
    /// Process id of the orchestrator; the agent exits when it is no longer its parent. Required
    /// without `--connect`.
    #[arg(long)]
    pub orchestrator_pid: Option<u32>,
    /// Talk to the orchestrator over Zenoh at this endpoint (e.g. `tcp/10.0.0.1:7447`) instead
    /// of iceoryx2 on this host; the agent exits when the orchestrator's session vanishes.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Option<String>,
    /// With `--connect`: the experiment's secret (a file from `arson keygen`, readable by its
    /// owner only), or `-` to read it on standard input (how launched agents get it).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// With `--connect`: how long to keep trying to reach the orchestrator (it may start later)
    /// before giving up: seconds, or a duration with a unit (90s, 2min).
    #[arg(long, value_name = "S", default_value_t = CONNECT_BOUND.as_secs_f64(),
          value_parser = parse_connect_timeout)]
    pub connect_timeout_s: f64,
    /// Microseconds to poll for the next command before sleeping on the event.
    #[arg(long, default_value_t = 0)]
    pub spin_us: u64,
    /// Microseconds to poll (yielding the processor) after a wake-up that brought no command:
    /// the orchestrator wakes the UAV likely to decide next ahead of its command.
    #[arg(long, default_value_t = 0)]
    pub warm_us: u64,
    /// Folder of the journals (`uav-<id>.journal`, one per agent for the experiment); without it
    /// the agent keeps none and cannot be restarted.
    #[arg(long, value_name = "DIR")]
    pub journal_dir: Option<PathBuf>,
    /// Keep every run in the journal (else it holds the run under way only).
    #[arg(long)]
    pub journal_all_runs: bool,
}

/// Why an agent process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The journal could not be written.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// Neither `--orchestrator-pid` nor `--connect` was given.
    #[error(
        "give --orchestrator-pid (iceoryx2, started by the orchestrator) or --connect ENDPOINT (Zenoh)"
    )]
    NoOrchestrator,
    /// `--connect` without `--key-file`.
    #[error(
        "an agent over Zenoh needs the experiment's secret: --key-file FILE (the file the \
         orchestrator was given, from `arson keygen`) or --key-file - (on standard input)"
    )]
    NoSecret,
    /// `--connect` with an endpoint of the wrong form.
    #[error("--connect {0:?}: allowed: {allowed}", allowed = arson_protocol::zenoh_link::ENDPOINT_ALLOWED)]
    Endpoint(String),
    /// The orchestrator's session was not seen within `--connect-timeout-s`.
    #[error(
        "no orchestrator of experiment {experiment:?} answered at {endpoint} within {bound:?} \
         (if it runs there, check that --key-file is its secret: a session without it is \
         refused)"
    )]
    NotConnected {
        /// The experiment asked for.
        experiment: String,
        /// Where.
        endpoint: String,
        /// How long it tried.
        bound: Duration,
    },
}

/// Longest wait of an agent started with `--connect` for the orchestrator to listen and its
/// session to appear, unless `--connect-timeout-s` says otherwise.
pub const CONNECT_BOUND: Duration = Duration::from_secs(20);

fn parse_connect_timeout(text: &str) -> Result<f64, String> {
    crate::duration::parse_duration_s(text)
        .ok()
        .filter(|s| *s > 0.0 && *s <= 86_400.0)
        .ok_or_else(|| {
            format!(
                "{text:?}: allowed: a duration more than 0 and at most 24h, in seconds or with \
                 a unit (20, 20s, 2min, 1.5h)"
            )
        })
}

/// Longest wait for one catch-up answer of a peer.
pub const CATCHUP_TIMEOUT: Duration = Duration::from_secs(2);

/// Longest wait of an orphaned agent for the removal of what the dead orchestrator left.
pub const ORPHAN_CLEANUP_BOUND: Duration = Duration::from_millis(800);

/// Most packets of another run a waiting agent holds for its next run start.
pub const MAX_HELD: usize = 4096;

/// Most cells of a prior map an agent takes (the grid's own bound, `2^31`).
pub const MAX_PRIOR_CELLS: usize = 1 << 31;

/// How often a waiting agent checks that its orchestrator is alive.
pub const LIVENESS_PERIOD: Duration = Duration::from_millis(200);

/// Exit code of an agent that saw its orchestrator vanish (its parent died, or over Zenoh its
/// session's token vanished: the orchestrator ended or the link to it was cut).
pub const EXIT_ORCHESTRATOR_GONE: u8 = 3;

/// How an agent process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// The orchestrator said `SHUTDOWN`.
    Shutdown,
    /// The orchestrator is gone.
    OrchestratorGone,
}

fn orchestrator_alive(pid: u32) -> bool {
    std::os::unix::process::parent_id() == pid
}

/// Runs the agent process until shutdown, over Zenoh with `--connect`, else over iceoryx2.
pub fn serve(args: &AgentArgs) -> Result<Exit, ProcessError> {
    if let Some(endpoint) = &args.connect {
        if !arson_protocol::services::is_valid_experiment_name(&args.experiment) {
            return Err(TransportError::Name(args.experiment.clone()).into());
        }
        // Started by hand, it may come before the orchestrator listens: it tries again until
        // the bound.
        let bound = Duration::from_secs_f64(args.connect_timeout_s);
        let deadline = Instant::now() + bound;
        let at =
            Endpoint::parse(endpoint).ok_or_else(|| ProcessError::Endpoint(endpoint.clone()))?;
        let key_file = args.key_file.as_ref().ok_or(ProcessError::NoSecret)?;
        let secret = Secret::read(key_file).map_err(TransportError::from)?;
        let link = loop {
            match ZenohAgent::connect(&args.experiment, args.uav_id, &at, &secret) {
                Ok(link) => break link,
                Err(_) if Instant::now() >= deadline => {
                    return Err(ProcessError::NotConnected {
                        experiment: args.experiment.clone(),
                        endpoint: endpoint.clone(),
                        bound,
                    });
                }
                Err(_) => std::thread::sleep(Duration::from_millis(250)),
            }
        };
        if !link.await_orchestrator(deadline.saturating_duration_since(Instant::now())) {
            return Err(ProcessError::NotConnected {
                experiment: args.experiment.clone(),
                endpoint: endpoint.clone(),
                bound,
            });
        }
        return serve_on(&link, args, || !link.orchestrator_gone(), || {});
    }
    let pid = args.orchestrator_pid.ok_or(ProcessError::NoOrchestrator)?;
    let exp = Experiment::new(&args.experiment)?;
    let ports = AgentPorts::open(&exp, args.uav_id)?;
    serve_on(
        &ports,
        args,
        || orchestrator_alive(pid),
        || {
            // Nobody else will remove what the dead orchestrator left: the agents do, each as it
            // leaves (bounded, so that it leaves within its 2 s).
            if let Err(e) = exp.remove_dead_nodes_within(ORPHAN_CLEANUP_BOUND) {
                tracing::warn!(uav = args.uav_id, "cleanup after the orchestrator: {e}");
            }
        },
    )
}

/// The command loop on `link` until shutdown or until `orchestrator_alive` says no (then
/// `orphaned` runs).
fn serve_on(
    link: &impl AgentLink,
    args: &AgentArgs,
    orchestrator_alive: impl Fn() -> bool,
    orphaned: impl FnOnce(),
) -> Result<Exit, ProcessError> {
    let ports = link;
    let mut host = Host {
        uav: args.uav_id,
        agent: None,
        seq: 0,
        run: None,
        journal_dir: args.journal_dir.clone(),
        retention: if args.journal_all_runs {
            Retention::AllRuns
        } else {
            Retention::LastRun
        },
        journal: None,
        store: Vec::new(),
        rejected: RejectionCounts::default(),
        reported: [0; KINDS],
        notices: Vec::new(),
        held: Vec::new(),
        decisions: 0,
        last_decision_t_s: 0.0,
        run_start: None,
        last_checkpoint: None,
        pending_prior: Vec::new(),
        told_experiment: 0,
    };
    ports.send_reply(&Reply::new(host.header(), reply::READY))?;
    let waits = Waits {
        spin: Duration::from_micros(args.spin_us),
        warm: Duration::from_micros(args.warm_us),
    };
    loop {
        let cmd = match next_command(ports, &mut host, waits, &orchestrator_alive)? {
            Some(cmd) => cmd,
            None => {
                orphaned();
                return Ok(Exit::OrchestratorGone);
            }
        };
        if cmd.kind == command::SHUTDOWN {
            return Ok(Exit::Shutdown);
        }
        host.handle(ports, &cmd)?;
    }
}

/// How an agent waits for its next command.
#[derive(Debug, Clone, Copy)]
struct Waits {
    /// Busy polling after each command, before sleeping.
    spin: Duration,
    /// Polling (yielding the processor) after a wake-up without a command.
    warm: Duration,
}

/// Polls for `waits.spin`, then sleeps on the event in [`LIVENESS_PERIOD`] steps; `None` once the
/// orchestrator is gone. A wake-up without a command (the orchestrator's hint that this UAV
/// decides next) is followed by `waits.warm` of polling that yields the processor. Catch-up
/// requests of restarted peers (which wake this agent through its command event) are answered
/// while it waits.
fn next_command(
    ports: &impl AgentLink,
    host: &mut Host,
    waits: Waits,
    orchestrator_alive: &impl Fn() -> bool,
) -> Result<Option<Command>, ProcessError> {
    let start = Instant::now();
    loop {
        if let Some(cmd) = ports.try_command()? {
            return Ok(Some(cmd));
        }
        if start.elapsed() >= waits.spin {
            break;
        }
        std::hint::spin_loop();
    }
    loop {
        let signalled = ports.wait(LIVENESS_PERIOD)?;
        if let Some(cmd) = ports.try_command()? {
            return Ok(Some(cmd));
        }
        if signalled && !waits.warm.is_zero() {
            let warm = Instant::now();
            while warm.elapsed() < waits.warm {
                if let Some(cmd) = ports.try_command()? {
                    return Ok(Some(cmd));
                }
                std::thread::yield_now();
            }
        }
        // Hold everything published so far before answering.
        host.drain_waiting(ports)?;
        host.flush_journal()?;
        ports.serve_catchups(|request, chunk| host.answer(request, chunk))?;
        if !orchestrator_alive() {
            return Ok(None);
        }
    }
}

/// The state of the agent process around its state machine: the journal, what it can serve to a
/// restarted peer, and the counts it reports.
struct Host {
    uav: u32,
    agent: Option<Agent>,
    /// Sequence number of this process's replies.
    seq: u64,
    run: Option<u32>,
    journal_dir: Option<PathBuf>,
    retention: Retention,
    /// Open from the setup on, for the whole experiment (when there is a journal folder).
    journal: Option<Journal>,
    /// Per sender: every message of the run this agent holds (its own and those it accepted), in
    /// sequence order, to serve catch-ups.
    store: Vec<Vec<PeerMessage>>,
    rejected: RejectionCounts,
    reported: [u64; KINDS],
    /// Lost and back notices received before a resume, applied after the replay.
    notices: Vec<Record>,
    /// Packets of another run drained while waiting, for the next run start.
    held: Vec<PeerPacket>,
    /// Decisions of the run completed.
    decisions: u64,
    /// Time of the last of them, seconds.
    last_decision_t_s: f64,
    /// The journal record of the run's start (the first of a compacted journal).
    run_start: Option<Record>,
    /// The run's last checkpoint, without its store: the older one of the next compaction.
    last_checkpoint: Option<Record>,
    /// The prior map's pieces received so far, for the setup that announces it.
    pending_prior: Vec<f64>,
    /// The experiment id of the commands before the setup, for the headers of the replies to
    /// them (the orchestrator refuses replies of another experiment).
    told_experiment: u64,
}

impl Host {
    fn header(&mut self) -> Header {
        let experiment = self
            .agent
            .as_ref()
            .map_or(self.told_experiment, |a| a.config().experiment_id);
        let h = Header::new(self.uav, experiment, self.run.unwrap_or(0), self.seq);
        self.seq += 1;
        h
    }

    fn refuse(
        &mut self,
        ports: &impl AgentLink,
        code: u32,
        detail: u64,
    ) -> Result<(), ProcessError> {
        let mut r = Reply::new(self.header(), reply::ERROR);
        r.error = code;
        r.detail = detail.min(u64::from(u32::MAX)) as u32;
        Ok(ports.send_reply(&r)?)
    }

    fn journal(&mut self, record: &Record) -> Result<(), ProcessError> {
        if let Some(j) = &mut self.journal {
            j.append(record)?;
        }
        Ok(())
    }

    /// Writes out the journaled records: called before anything they feed leaves the process.
    fn flush_journal(&mut self) -> Result<(), ProcessError> {
        if let Some(j) = &mut self.journal {
            j.flush()?;
        }
        Ok(())
    }

    fn count_rejection(&mut self, kind: Rejection, sender: u32) {
        if self.rejected.count(kind) {
            tracing::warn!(
                uav = self.uav,
                sender,
                "peer message refused: {kind} (further ones of this kind are counted, not logged)"
            );
        }
    }

    /// Hands one peer message to the state machine; journals and keeps it when accepted.
    fn take(&mut self, msg: PeerMessage) -> Result<(), ProcessError> {
        let Some(agent) = &mut self.agent else {
            return Ok(());
        };
        match agent.deliver(msg) {
            Ok(Delivery::Accepted) => {
                self.journal(&Record::Delivered(JournaledMessage::new(&msg)))?;
                if let Some(list) = self.store.get_mut(msg.header().sender as usize) {
                    list.push(msg);
                }
            }
            Ok(Delivery::Ignored) => {}
            Err(kind) => self.count_rejection(kind, msg.header().sender),
        }
        Ok(())
    }

    /// Drains the peer topic into the state machine.
    ///
    /// The batch is taken in (sender, sequence number) order. A drain holds every message
    /// published before it, so a copy that some other process republished (which comes after
    /// its original) never reaches the state machine before an earlier message of the same
    /// sender: it can only be refused as a duplicate, never make a real message look out of
    /// order.
    fn drain(&mut self, ports: &impl AgentLink) -> Result<(), ProcessError> {
        let Some(run) = self.run else {
            return Ok(());
        };
        let mut batch = Vec::new();
        while let Some(packet) = ports.try_peer()? {
            if packet.plan.header.sender == self.uav && packet.plan.header.run == run {
                continue;
            }
            batch.extend(packet.messages());
        }
        self.take_all(batch)
    }

    /// The drain of a waiting agent: packets of the run under way go to the state machine;
    /// any other is held for the next run start, which may already wait in the command queue
    /// (its packets must not be judged by the run that is ending).
    ///
    /// Regression: a waiting agent drained packets of the next run before reading its
    /// `RUN_START`, refused them as of a wrong run, and then refused its first decision with
    /// `LOST_MESSAGES`; it showed once the orchestrator woke agents ahead of their commands.
    fn drain_waiting(&mut self, ports: &impl AgentLink) -> Result<(), ProcessError> {
        let Some(run) = self.run else {
            return Ok(());
        };
        let mut batch = Vec::new();
        while let Some(packet) = ports.try_peer()? {
            let of = packet.plan.header.run;
            if of != run && self.held.len() < MAX_HELD {
                self.held.push(packet);
            } else if of != run {
                // More than any run start can follow: refused and counted like any packet of
                // a wrong run.
                self.count_rejection(Rejection::Run, packet.plan.header.sender);
            } else if packet.plan.header.sender != self.uav {
                batch.extend(packet.messages());
            }
        }
        self.take_all(batch)
    }

    /// [`Host::take`] for every message of `batch`, in (sender, sequence number) order.
    fn take_all(&mut self, batch: Vec<PeerMessage>) -> Result<(), ProcessError> {
        // Sort small keys, not the messages (a plan is some 300 bytes).
        let mut order: Vec<(u32, u64, usize)> = batch
            .iter()
            .enumerate()
            .map(|(i, m)| (m.header().sender, m.header().seq, i))
            .collect();
        order.sort_unstable();
        for (_, _, i) in order {
            self.take(batch[i])?;
        }
        Ok(())
    }

    fn handle(&mut self, ports: &impl AgentLink, cmd: &Command) -> Result<(), ProcessError> {
        if cmd.header.version != PROTOCOL_VERSION {
            tracing::error!(
                uav = self.uav,
                version = cmd.header.version,
                "command of another protocol version"
            );
            return self.refuse(ports, error::VERSION, u64::from(cmd.header.version));
        }
        if self.agent.is_none() {
            self.told_experiment = cmd.header.experiment_id;
        }
        match cmd.kind {
            command::SETUP => {
                let Some(setup) = ports.take_control(&cmd.header, |c| c.setup)? else {
                    return self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind));
                };
                self.setup(ports, &setup)
            }
            command::RUN_START => match ports.take_control(&cmd.header, |c| c.run_start)? {
                Some(start) => self.run_start(ports, &start),
                None => self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind)),
            },
            command::PEER_LOST | command::PEER_BACK => {
                let (Some(agent), Some(_)) = (&mut self.agent, self.run) else {
                    // A restarted agent is told who is lost before it resumes its run.
                    if self.agent.is_none() {
                        return self.refuse(ports, error::OUT_OF_ORDER, 0);
                    }
                    self.notices.push(if cmd.kind == command::PEER_LOST {
                        Record::PeerLost {
                            uav: cmd.peer,
                            first_invalid_seq: cmd.first_invalid_seq,
                        }
                    } else {
                        Record::PeerBack { uav: cmd.peer }
                    });
                    return Ok(());
                };
                let record = if cmd.kind == command::PEER_LOST {
                    agent.peer_lost(cmd.peer, cmd.first_invalid_seq);
                    if let Some(list) = self.store.get_mut(cmd.peer as usize) {
                        list.retain(|m| m.header().seq < cmd.first_invalid_seq);
                    }
                    Record::PeerLost {
                        uav: cmd.peer,
                        first_invalid_seq: cmd.first_invalid_seq,
                    }
                } else {
                    agent.peer_back(cmd.peer);
                    Record::PeerBack { uav: cmd.peer }
                };
                self.journal(&record)?;
                self.flush_journal()
            }
            command::PRIOR => match ports.take_control(&cmd.header, |c| c.prior)? {
                Some(chunk) => self.prior_chunk(ports, &chunk),
                None => self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind)),
            },
            command::RESUME => self.resume(ports, cmd),
            command::DECIDE => self.decide(ports, cmd),
            other => self.refuse(ports, error::UNKNOWN_COMMAND, u64::from(other)),
        }
    }

    /// Takes the next piece of the prior map (offset 0 starts a new one).
    fn prior_chunk(
        &mut self,
        ports: &impl AgentLink,
        chunk: &PriorChunk,
    ) -> Result<(), ProcessError> {
        if chunk.offset == 0 {
            self.pending_prior.clear();
        }
        let values = chunk.values();
        if chunk.offset as usize != self.pending_prior.len() || values.is_empty() {
            tracing::error!(
                uav = self.uav,
                offset = chunk.offset,
                len = chunk.len,
                "prior map piece out of order"
            );
            self.pending_prior.clear();
            return self.refuse(ports, error::OUT_OF_ORDER, u64::from(chunk.offset));
        }
        if self.pending_prior.len() + values.len() > MAX_PRIOR_CELLS {
            self.pending_prior.clear();
            return self.refuse(ports, error::BAD_SETUP, u64::from(chunk.offset));
        }
        self.pending_prior.extend_from_slice(values);
        let r = Reply::new(self.header(), reply::PRIOR_OK);
        Ok(ports.send_reply(&r)?)
    }

    fn setup(&mut self, ports: &impl AgentLink, setup: &Setup) -> Result<(), ProcessError> {
        let pending = std::mem::take(&mut self.pending_prior);
        let config = AgentConfig::from_setup(setup).and_then(|config| {
            if setup.prior_cells == 0 {
                Ok(config)
            } else if pending.len() != setup.prior_cells as usize {
                Err(SetupError::PriorMap(PriorMapError::Length {
                    got: pending.len(),
                    cells: config.grid.cells(),
                }))
            } else {
                config.with_prior_values(pending)
            }
        });
        match config {
            Ok(config) if config.uav_id == self.uav => {
                if let (Some(dir), None) = (&self.journal_dir, &self.journal) {
                    self.journal =
                        Some(Journal::open(&journal_path(dir, self.uav), self.retention)?);
                }
                self.store = vec![Vec::new(); config.agents as usize];
                self.agent = Some(Agent::new(config));
                let r = Reply::new(self.header(), reply::SETUP_OK);
                Ok(ports.send_reply(&r)?)
            }
            Ok(_) => self.refuse(ports, error::BAD_SETUP, 0),
            Err(e) => {
                tracing::error!(uav = self.uav, "setup refused: {e}");
                self.refuse(ports, error::BAD_SETUP, 0)
            }
        }
    }

    fn run_start(&mut self, ports: &impl AgentLink, start: &RunStart) -> Result<(), ProcessError> {
        if self.agent.is_none() {
            return self.refuse(ports, error::OUT_OF_ORDER, 0);
        }
        // What is queued is what the others published after this agent's last decision of the
        // previous run (dropped), or already in the new run (kept: another agent may have taken
        // its first decision before this one read its RUN_START).
        let previous = self.run;
        let mut early = Vec::new();
        let held = std::mem::take(&mut self.held);
        let queued = std::iter::from_fn(|| ports.try_peer().transpose());
        for packet in held.into_iter().map(Ok).chain(queued) {
            let packet = packet?;
            let run = packet.plan.header.run;
            // Anything else is not of this experiment's runs: handed on, to be refused and counted.
            if Some(run) != previous {
                early.push(packet);
            }
        }
        if let Some(agent) = &mut self.agent {
            agent.begin_run(start);
        }
        self.run = Some(start.header.run);
        self.store.iter_mut().for_each(Vec::clear);
        self.decisions = 0;
        self.last_decision_t_s = 0.0;
        self.run_start = Some(Record::run_start(start));
        self.last_checkpoint = None;
        if let Some(j) = &mut self.journal {
            j.begin_run(start)?;
        }
        self.take_all(early.iter().flat_map(PeerPacket::messages).collect())?;
        self.flush_journal()
    }

    fn decide(&mut self, ports: &impl AgentLink, cmd: &Command) -> Result<(), ProcessError> {
        if self.agent.is_none() || self.run.is_none() {
            return self.refuse(ports, error::OUT_OF_ORDER, 0);
        }
        self.forget_before(cmd.keep_from_t_s);
        // The orchestrator took the last decision: it completed, a checkpoint of it is safe.
        self.checkpoint_if_due()?;
        // Everything the other UAVs published before this command is in the queue: drain it.
        self.drain(ports)?;
        let Some(agent) = &mut self.agent else {
            return Ok(());
        };
        // The radio must have heard every message the channel delivered by now.
        let outbox = match agent.decide_expecting(&cmd.observation, cmd.expected_messages) {
            Ok(o) => o,
            Err(ArrivalError::Undelivered { due, expected }) => {
                tracing::error!(uav = self.uav, due, expected, "peer messages lost");
                return self.refuse(ports, error::LOST_MESSAGES, due);
            }
            Err(e) => {
                tracing::error!(uav = self.uav, "observation refused: {e}");
                return self.refuse(ports, error::BAD_OBSERVATION, 0);
            }
        };
        let packet = PeerPacket::new(outbox.evidence, outbox.plan);
        let next_cell = outbox.next_cell();
        let posterior = outbox.posterior.unwrap_or(f64::NAN);
        let digest = outbox.belief_digest;
        let cells: Vec<u32> = outbox.confirmations.iter().map(|c| c.cell).collect();
        // Journaled once taken (a refused decision changed nothing), before anything leaves.
        self.journal(&Record::decide(&cmd.observation))?;
        for msg in packet.messages() {
            self.journal(&Record::Published(JournaledMessage::new(&msg)))?;
        }
        self.flush_journal()?;
        if let Some(list) = self.store.get_mut(self.uav as usize) {
            list.extend(packet.messages());
        }
        self.decisions += 1;
        self.last_decision_t_s = cmd.observation.t_s;
        ports.publish(&packet)?;
        let mut rejected = [0; KINDS];
        for (i, r) in rejected.iter_mut().enumerate() {
            *r = self.rejected.counts[i] - self.reported[i];
        }
        self.reported = self.rejected.counts;
        let t_s = cmd.observation.t_s;
        let mut chunks = cells.chunks(MAX_CONFIRMATIONS_PER_REPLY).peekable();
        loop {
            let chunk = chunks.next().unwrap_or(&[]);
            let mut r = Reply::new(self.header(), reply::DECISION);
            r.next_cell = next_cell;
            r.t_s = t_s;
            r.n_confirmed = chunk.len() as u32;
            r.confirmed[..chunk.len()].copy_from_slice(chunk);
            r.more = u32::from(chunks.peek().is_some());
            r.packet = packet;
            r.posterior = posterior;
            r.belief_digest = digest;
            if r.more == 0 {
                r.rejected = rejected;
            }
            ports.send_reply(&r)?;
            if r.more == 0 {
                return Ok(());
            }
        }
    }
}

/// The body of an agent binary: runs [`serve`] and maps its end to an exit code (0 on shutdown,
/// 3 when the orchestrator vanished, 2 on refused input: a missing or unusable secret or
/// endpoint; 1 on other errors).
pub fn main(args: &AgentArgs) -> std::process::ExitCode {
    arson_protocol::transport::quiet_logs();
    match serve(args) {
        Ok(Exit::Shutdown) => std::process::ExitCode::SUCCESS,
        Ok(Exit::OrchestratorGone) => {
            tracing::warn!(uav = args.uav_id, "orchestrator gone: exiting");
            std::process::ExitCode::from(EXIT_ORCHESTRATOR_GONE)
        }
        Err(e) => {
            eprintln!("arson-agent {}: error: {e}", args.uav_id);
            let refused = matches!(
                e,
                ProcessError::NoSecret
                    | ProcessError::Endpoint(_)
                    | ProcessError::NoOrchestrator
                    | ProcessError::Transport(TransportError::Secret(_) | TransportError::Name(_))
            );
            std::process::ExitCode::from(if refused { 2 } else { 1 })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_connect_timeout_takes_the_duration_syntax() {
        assert_eq!(parse_connect_timeout("20"), Ok(20.0));
        assert_eq!(parse_connect_timeout("2min"), Ok(120.0));
        assert_eq!(parse_connect_timeout("24h"), Ok(86_400.0));
        for bad in ["0", "0s", "25h", "-3", "5parsecs"] {
            let e = parse_connect_timeout(bad).err().unwrap_or_default();
            assert!(
                e.contains("at most 24h") && e.contains("2min"),
                "{bad}: {e}"
            );
        }
    }
}
