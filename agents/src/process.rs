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

use arson_protocol::agent_to_agent::{
    CATCHUP_CHUNK, CATCHUP_SENDERS, CatchupChunk, CatchupEntry, CatchupRequest, PeerMessage,
    PeerPacket,
};
use arson_protocol::agent_to_orchestrator::{MAX_CONFIRMATIONS_PER_REPLY, Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{
    Command, MAX_NOTICES, Notice, RunStart, Setup, checkpoint_every, command, set_contains,
};
use arson_protocol::rejection::{KINDS, Rejection, RejectionCounts};
use arson_protocol::transport::{AgentPorts, Experiment, TransportError};
use arson_protocol::{AGENT_SET_WORDS, Header, PROTOCOL_VERSION};

use crate::agent::{Agent, ArrivalError, Delivery};
use crate::config::AgentConfig;
use crate::journal::{
    self, Journal, JournalError, JournaledMessage, Record, Retention, journal_path,
};

/// How an agent process was started.
#[derive(Debug, Clone, clap::Args)]
pub struct AgentArgs {
    /// The experiment's name (its iceoryx2 prefix).
    #[arg(long)]
    pub experiment: String,
    /// This agent's UAV id.
    #[arg(long)]
    pub uav_id: u32,
    /// Process id of the orchestrator; the agent exits when it is no longer its parent.
    #[arg(long)]
    pub orchestrator_pid: u32,
    /// Microseconds to poll for the next command before sleeping on the event [default: 0].
    #[arg(long, default_value_t = 0)]
    pub spin_us: u64,
    /// Microseconds to poll (yielding the processor) after a wake-up that brought no command:
    /// the orchestrator wakes the UAV likely to decide next ahead of its command [default: 0].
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
}

/// Longest wait for one catch-up answer of a peer.
pub const CATCHUP_TIMEOUT: Duration = Duration::from_secs(2);

/// Longest wait of an orphaned agent for the removal of what the dead orchestrator left.
pub const ORPHAN_CLEANUP_BOUND: Duration = Duration::from_millis(800);

/// Most packets of another run a waiting agent holds for its next run start.
pub const MAX_HELD: usize = 4096;

/// How often a waiting agent checks that its orchestrator is alive.
pub const LIVENESS_PERIOD: Duration = Duration::from_millis(200);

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

/// Runs the agent process until shutdown.
pub fn serve(args: &AgentArgs) -> Result<Exit, ProcessError> {
    let exp = Experiment::new(&args.experiment)?;
    let ports = AgentPorts::open(&exp, args.uav_id)?;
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
    };
    ports.send_reply(&Reply::new(host.header(), reply::READY))?;
    let waits = Waits {
        spin: Duration::from_micros(args.spin_us),
        warm: Duration::from_micros(args.warm_us),
    };
    loop {
        let cmd = match next_command(&ports, &mut host, waits, args.orchestrator_pid)? {
            Some(cmd) => cmd,
            None => {
                // Nobody else will remove what the dead orchestrator left: the agents do, each
                // as it leaves (bounded, so that it leaves within its 2 s).
                if let Err(e) = exp.remove_dead_nodes_within(ORPHAN_CLEANUP_BOUND) {
                    tracing::warn!(uav = args.uav_id, "cleanup after the orchestrator: {e}");
                }
                return Ok(Exit::OrchestratorGone);
            }
        };
        if cmd.kind == command::SHUTDOWN {
            return Ok(Exit::Shutdown);
        }
        host.handle(&ports, &cmd)?;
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
    ports: &AgentPorts,
    host: &mut Host,
    waits: Waits,
    orchestrator: u32,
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
        if !orchestrator_alive(orchestrator) {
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
}

impl Host {
    fn header(&mut self) -> Header {
        let experiment = self.agent.as_ref().map_or(0, |a| a.config().experiment_id);
        let h = Header::new(self.uav, experiment, self.run.unwrap_or(0), self.seq);
        self.seq += 1;
        h
    }

    fn refuse(&mut self, ports: &AgentPorts, code: u32, detail: u64) -> Result<(), ProcessError> {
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
    fn drain(&mut self, ports: &AgentPorts) -> Result<(), ProcessError> {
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
    fn drain_waiting(&mut self, ports: &AgentPorts) -> Result<(), ProcessError> {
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

    fn handle(&mut self, ports: &AgentPorts, cmd: &Command) -> Result<(), ProcessError> {
        if cmd.header.version != PROTOCOL_VERSION {
            tracing::error!(
                uav = self.uav,
                version = cmd.header.version,
                "command of another protocol version"
            );
            return self.refuse(ports, error::VERSION, u64::from(cmd.header.version));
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
            command::RESUME => self.resume(ports, cmd),
            command::DECIDE => self.decide(ports, cmd),
            other => self.refuse(ports, error::UNKNOWN_COMMAND, u64::from(other)),
        }
    }

    fn setup(&mut self, ports: &AgentPorts, setup: &Setup) -> Result<(), ProcessError> {
        match AgentConfig::from_setup(setup) {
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

    fn run_start(&mut self, ports: &AgentPorts, start: &RunStart) -> Result<(), ProcessError> {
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

    /// Takes up a run after a restart: replay, then catch up from the live UAVs.
    fn resume(&mut self, ports: &AgentPorts, cmd: &Command) -> Result<(), ProcessError> {
        let (Some(agent), Some(dir)) = (&self.agent, &self.journal_dir) else {
            return self.refuse(ports, error::OUT_OF_ORDER, 0);
        };
        let config = *agent.config();
        let dir = dir.clone();
        let Some((start, alive, notices)) = ports.take_control(&cmd.header, |c| {
            (c.run_start, c.alive, c.notices().map(<[_]>::to_vec))
        })?
        else {
            return self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind));
        };
        let start = &start;
        let path = journal_path(&dir, self.uav);
        let read = journal::read(&path)?;
        let (run_at, run_records) = read.restorable(config.experiment_id, start.header.run);
        if read.skipped_bytes > 0 {
            tracing::warn!(
                uav = self.uav,
                bytes = read.skipped_bytes,
                stretches = read.gaps.len() + 1,
                "journal {} holds torn or corrupt records: skipped",
                path.display()
            );
        }
        let replayed = match journal::replay(config, start, &run_records, cmd.completed_decisions) {
            Ok(r) => r,
            Err(e) => {
                let checkpoint = run_records
                    .iter()
                    .rfind(|r| matches!(r, Record::Checkpoint { .. }));
                // The journal is corrupt or gone: the other UAVs hold everything this one
                // published and heard (under the perfect channel), so the run is taken again
                // from that.
                tracing::warn!(
                    uav = self.uav,
                    "journal {} cannot be replayed ({e}): rebuilding the run from what the \
                     other UAVs hold",
                    path.display()
                );
                match self.rebuild_from_peers(
                    ports,
                    &config,
                    start,
                    &alive,
                    notices.as_deref(),
                    cmd.completed_decisions,
                    checkpoint,
                ) {
                    Ok(r) => r,
                    Err(why) => {
                        tracing::error!(
                            uav = self.uav,
                            "cannot resume: the journal cannot be replayed ({e}) and the run \
                             cannot be rebuilt from the other UAVs ({why})"
                        );
                        return self.refuse(ports, error::RESUME_FAILED, 0);
                    }
                }
            }
        };
        let mut agent = replayed.agent;
        let mut records = replayed.records;
        // Notices sent while this process was down: who is lost now, and who is alive.
        for notice in std::mem::take(&mut self.notices) {
            match notice {
                Record::PeerLost {
                    uav,
                    first_invalid_seq,
                } => agent.peer_lost(uav, first_invalid_seq),
                Record::PeerBack { uav } => agent.peer_back(uav),
                _ => continue,
            }
            records.push(notice);
        }
        for peer in 0..config.agents {
            if peer == self.uav {
                continue;
            }
            if set_contains(&alive, peer) {
                agent.peer_back(peer);
                records.push(Record::PeerBack { uav: peer });
            } else if !agent.is_lost(peer) {
                agent.peer_lost(peer, u64::MAX);
                records.push(Record::PeerLost {
                    uav: peer,
                    first_invalid_seq: u64::MAX,
                });
            }
        }
        self.store = vec![Vec::new(); config.agents as usize];
        let held = replayed.kept.iter().chain(&replayed.published);
        for msg in held.chain(&replayed.received) {
            if let Some(list) = self.store.get_mut(msg.header().sender as usize) {
                list.push(*msg);
            }
        }
        for list in &mut self.store {
            list.sort_by_key(|m| m.header().seq);
            list.dedup_by_key(|m| m.header().seq);
        }
        self.decisions = cmd.completed_decisions;
        self.last_decision_t_s = replayed.last_decision_t_s;
        self.run_start = records.first().cloned();
        self.last_checkpoint = records
            .iter()
            .rfind(|r| matches!(r, Record::Checkpoint { .. }))
            .cloned()
            .map(without_store);
        match &mut self.journal {
            Some(j) => j.rewrite_run(&read, run_at, &records)?,
            None => return self.refuse(ports, error::OUT_OF_ORDER, 0),
        }
        self.agent = Some(agent);
        self.run = Some(start.header.run);

        let caught_up = match self.catch_up(ports, &config, &alive) {
            Ok(n) => n,
            Err(ProcessError::Transport(e)) => {
                tracing::error!(uav = self.uav, "catch-up failed: {e}");
                return self.refuse(ports, error::RESUME_FAILED, 1);
            }
            Err(e) => return Err(e),
        };
        tracing::info!(
            uav = self.uav,
            run = start.header.run,
            decisions = cmd.completed_decisions,
            caught_up,
            "resumed"
        );
        self.flush_journal()?;
        let mut r = Reply::new(self.header(), reply::RESUMED);
        r.detail = caught_up.min(u64::from(u32::MAX)) as u32;
        Ok(ports.send_reply(&r)?)
    }

    /// Asks every live UAV (request-response) for what it published after its last message this
    /// agent holds, and reads what each lost UAV published from that UAV's own journal. Returns
    /// how many messages came.
    fn catch_up(
        &mut self,
        ports: &AgentPorts,
        config: &AgentConfig,
        alive: &[u64; AGENT_SET_WORDS],
    ) -> Result<u64, ProcessError> {
        let run = self.run.unwrap_or(0);
        let next_wanted = |host: &Host, p: u32| {
            host.agent
                .as_ref()
                .and_then(|a| a.last_seq_from(p))
                .map_or(0, |s| s + 1)
        };
        let mut got = 0;
        let me = self.uav;
        for peer in (0..config.agents).filter(|&p| p != me) {
            if set_contains(alive, peer) && peer < CATCHUP_SENDERS as u32 {
                let mut request = CatchupRequest::new(self.header());
                request.wanted[peer as usize] = next_wanted(self, peer);
                let batch = self.fetch_from(ports, peer, request)?;
                got += batch.len() as u64;
                self.take_all(batch)?;
            } else if let Some(dir) = self.journal_dir.clone() {
                // A lost UAV cannot answer; its journal holds every message it published (those
                // of a decision that never completed are ignored by the state machine).
                let read = journal::read(&journal_path(&dir, peer))?;
                let from = next_wanted(self, peer);
                let experiment_id = config.experiment_id;
                let (_, records) = read.restorable(experiment_id, run);
                let batch: Vec<PeerMessage> =
                    journal::published(&records, peer, experiment_id, run)
                        .into_iter()
                        .filter(|m| m.header().seq >= from)
                        .collect();
                got += batch.len() as u64;
                self.take_all(batch)?;
            }
        }
        Ok(got)
    }

    /// Every message live UAV `peer` holds that `request` wants, chunk after chunk.
    fn fetch_from(
        &mut self,
        ports: &AgentPorts,
        peer: u32,
        mut request: CatchupRequest,
    ) -> Result<Vec<PeerMessage>, ProcessError> {
        let mut all = Vec::new();
        loop {
            let (batch, more) = ports.catch_up_from(peer, &request, CATCHUP_TIMEOUT, |chunk| {
                let batch: Vec<PeerMessage> = chunk
                    .entries()
                    .iter()
                    .filter_map(CatchupEntry::message)
                    .collect();
                (batch, chunk.more != 0 && chunk.len != 0)
            })?;
            for msg in &batch {
                let h = *msg.header();
                if let Some(w) = request.wanted.get_mut(h.sender as usize) {
                    *w = (*w).max(h.seq + 1);
                }
            }
            all.extend(batch);
            if !more {
                return Ok(all);
            }
            request.header = self.header();
        }
    }

    /// The run so far rebuilt without this agent's journal: every live UAV is asked for every
    /// message of the run it holds (its own, this UAV's, the others') from `checkpoint` on (the
    /// last whole one of the journal, if any; else from the start), and this UAV's decisions
    /// after it are taken again from them ([`journal::records_from_messages`]). What they
    /// publish again must be what the others heard from it, else the rebuild is refused (a
    /// limited channel may have kept some of it from every live UAV; the others keep messages
    /// only back to the checkpoints the orchestrator's mark allows).
    #[allow(clippy::too_many_arguments)]
    fn rebuild_from_peers(
        &mut self,
        ports: &AgentPorts,
        config: &AgentConfig,
        start: &RunStart,
        alive: &[u64; AGENT_SET_WORDS],
        notices: Option<&[Notice]>,
        completed_decisions: u64,
        checkpoint: Option<&Record>,
    ) -> Result<journal::Replayed, String> {
        let notices = notices.ok_or_else(|| {
            format!(
                "the run had more than {MAX_NOTICES} losses and returns, more than RESUME carries"
            )
        })?;
        let restored = match checkpoint {
            Some(record @ Record::Checkpoint { state, .. }) => match Agent::restore(*config, state)
            {
                Ok(agent) => Some((record, agent)),
                Err(e) => {
                    tracing::warn!(uav = self.uav, "its last checkpoint cannot be used: {e}");
                    None
                }
            },
            _ => None,
        };
        self.run = Some(start.header.run);
        let senders = (config.agents as usize).min(CATCHUP_SENDERS);
        let me = self.uav;
        let wanted_from = |sender: u32| match &restored {
            Some((_, agent)) if sender == me => agent.next_seq(),
            Some((_, agent)) => agent.last_seq_from(sender).map_or(0, |s| s + 1),
            None => 0,
        };
        let mut held = Vec::new();
        let mut asked = 0;
        for peer in (0..senders as u32).filter(|&p| p != me && set_contains(alive, p)) {
            let mut request = CatchupRequest::new(self.header());
            for (sender, w) in request.wanted[..senders].iter_mut().enumerate() {
                *w = wanted_from(sender as u32);
            }
            held.extend(
                self.fetch_from(ports, peer, request)
                    .map_err(|e| format!("asking UAV {peer}: {e}"))?,
            );
            asked += 1;
        }
        if asked == 0 {
            return Err("no other UAV is alive to ask".into());
        }
        let (mut mine, others): (Vec<PeerMessage>, Vec<PeerMessage>) =
            held.into_iter().partition(|m| m.header().sender == me);
        mine.sort_by_key(|m| m.header().seq);
        mine.dedup_by_key(|m| m.header().seq);
        let first = wanted_from(me);
        if mine.first().is_some_and(|m| m.header().seq > first) {
            return Err(format!(
                "the other UAVs hold its messages from #{} on, not from #{first}: they keep \
                 messages only back to the checkpoints of the slowest UAV",
                mine[0].header().seq
            ));
        }
        let from = restored.as_ref().map(|(record, agent)| (*record, agent));
        let records = journal::records_from_messages(start, me, &mine, &others, notices, from);
        let replayed = journal::replay(*config, start, &records, completed_decisions)
            .map_err(|e| e.to_string())?;
        let again = &replayed.published;
        if mine.get(..again.len()) != Some(&again[..]) {
            return Err(format!(
                "its {} decisions taken again published other messages than the {} the other \
                 UAVs heard from it",
                completed_decisions,
                mine.len()
            ));
        }
        tracing::info!(
            uav = self.uav,
            decisions = completed_decisions,
            from_checkpoint = replayed.checkpoint_decisions,
            messages = mine.len() + others.len(),
            "run rebuilt from the other UAVs"
        );
        Ok(replayed)
    }

    /// Answers a catch-up request from what this agent holds, into `chunk` (an empty chunk in
    /// shared memory).
    fn answer(&mut self, request: &CatchupRequest, chunk: &mut CatchupChunk) {
        chunk.header = self.header();
        let valid = request.header.version == PROTOCOL_VERSION
            && self
                .agent
                .as_ref()
                .is_some_and(|a| a.config().experiment_id == request.header.experiment_id)
            && Some(request.header.run) == self.run;
        if !valid {
            let kind = if request.header.version != PROTOCOL_VERSION {
                Rejection::Version
            } else {
                Rejection::Run
            };
            self.count_rejection(kind, request.header.sender);
            return;
        }
        let mut n = 0;
        for (sender, list) in self.store.iter().enumerate().take(CATCHUP_SENDERS) {
            let from = request.wanted[sender];
            if from == u64::MAX {
                continue;
            }
            let first = list.partition_point(|m| m.header().seq < from);
            for msg in &list[first..] {
                if n == CATCHUP_CHUNK {
                    chunk.more = 1;
                    break;
                }
                chunk.entries[n] = CatchupEntry::new(msg);
                n += 1;
            }
            if chunk.more == 1 {
                break;
            }
        }
        chunk.len = n as u32;
    }

    /// Forgets the messages (of every sender) made before `t_s`: nobody will ask for them again
    /// (the orchestrator's mark, see [`checkpoint_every`]).
    fn forget_before(&mut self, t_s: f64) {
        for list in &mut self.store {
            let n = list.partition_point(|m| m.t_s() < t_s);
            if n > 0 {
                list.drain(..n);
            }
        }
    }

    /// Every [`checkpoint_every`] decisions: the journal is compacted to the run start, the
    /// last checkpoint (without its store) and a new one (the agent's state and its store), so
    /// it stays bounded however long the run.
    fn checkpoint_if_due(&mut self) -> Result<(), ProcessError> {
        let (Some(agent), Some(journal), Some(run_start)) =
            (&self.agent, &mut self.journal, &self.run_start)
        else {
            return Ok(());
        };
        let n = self.decisions;
        let every = checkpoint_every(agent.config().agents);
        let done = matches!(self.last_checkpoint, Some(Record::Checkpoint { decisions, .. })
            if decisions == n);
        if n == 0 || !n.is_multiple_of(every) || done {
            return Ok(());
        }
        let state = agent
            .checkpoint()
            .map_err(|e| JournalError::Encode(e.to_string()))?;
        let new = Record::Checkpoint {
            decisions: n,
            t_s: self.last_decision_t_s,
            state,
            store: self
                .store
                .iter()
                .flatten()
                .map(JournaledMessage::new)
                .collect(),
        };
        let mut records = vec![run_start.clone()];
        records.extend(self.last_checkpoint.take());
        records.push(new);
        journal.compact(&records)?;
        self.last_checkpoint = records.pop().map(without_store);
        Ok(())
    }

    fn decide(&mut self, ports: &AgentPorts, cmd: &Command) -> Result<(), ProcessError> {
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

/// A checkpoint record with an empty store (the older checkpoint of a journal keeps none).
fn without_store(record: Record) -> Record {
    match record {
        Record::Checkpoint {
            decisions,
            t_s,
            state,
            ..
        } => Record::Checkpoint {
            decisions,
            t_s,
            state,
            store: Vec::new(),
        },
        other => other,
    }
}

/// The body of an agent binary: runs [`serve`] and maps its end to an exit code (0 on shutdown,
/// 3 when the orchestrator vanished, 1 on error).
pub fn main(args: &AgentArgs) -> std::process::ExitCode {
    arson_protocol::transport::quiet_logs();
    match serve(args) {
        Ok(Exit::Shutdown) => std::process::ExitCode::SUCCESS,
        Ok(Exit::OrchestratorGone) => {
            tracing::warn!(uav = args.uav_id, "orchestrator gone: exiting");
            std::process::ExitCode::from(3)
        }
        Err(e) => {
            eprintln!("arson-agent {}: error: {e}", args.uav_id);
            std::process::ExitCode::FAILURE
        }
    }
}
