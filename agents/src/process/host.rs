//! One run in flight of an agent process: the UAV's [`Agent`] state machine for that run, its
//! journal, what it keeps for restarted peers, and the counts it reports.

use std::cell::Cell;
use std::path::PathBuf;
use std::rc::Rc;

use arson_protocol::Header;
use arson_protocol::agent_to_agent::{PeerMessage, PeerPacket};
use arson_protocol::agent_to_orchestrator::{MAX_CONFIRMATIONS_PER_REPLY, Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{Command, RunStart, command};
use arson_protocol::rejection::{KINDS, Rejection, RejectionCounts};
use arson_transport::link::AgentLink;

use super::args::ProcessError;
use crate::agent::{Agent, ArrivalError, Delivery};
use crate::journal::{Journal, JournaledMessage, Record};

/// What the hosts of one process share: its reply sequence, and whether a reply went out since
/// the orchestrator was last woken.
#[derive(Debug, Default)]
pub(super) struct Shared {
    /// Sequence number of the process's next reply (one sequence over all its runs).
    seq: Cell<u64>,
    /// Which start of the UAV's agent this process is (`--incarnation`), in every reply.
    pub(super) incarnation: u32,
    /// A reply was sent since the last wake-up of the orchestrator.
    pub(super) replied: Cell<bool>,
    /// The experiment id of the commands before the setup, for the headers of the replies to
    /// them (the orchestrator refuses replies of another experiment).
    pub(super) told_experiment: Cell<u64>,
}

/// One slot of the agent's runs in flight.
pub(super) struct Host {
    pub(super) uav: u32,
    /// Which of the process's slots this is (its journal's name says it).
    pub(super) slot: u32,
    pub(super) shared: Rc<Shared>,
    pub(super) agent: Option<Agent>,
    pub(super) run: Option<u32>,
    pub(super) journal_dir: Option<PathBuf>,
    /// Open from the setup on, for the whole experiment (when there is a journal folder).
    pub(super) journal: Option<Journal>,
    /// Per sender: every message of the run this agent holds (its own and those it accepted), in
    /// sequence order, to serve catch-ups.
    pub(super) store: Vec<Vec<PeerMessage>>,
    pub(super) rejected: RejectionCounts,
    pub(super) reported: [u64; KINDS],
    /// Lost and back notices received before a resume, applied after the replay.
    pub(super) notices: Vec<Record>,
    /// Decisions of the run completed.
    pub(super) decisions: u64,
    /// Time of the last of them, seconds.
    pub(super) last_decision_t_s: f64,
    /// The journal record of the run's start (the first of a compacted journal).
    pub(super) run_start: Option<Record>,
    /// The run's last checkpoint, without its store: the older one of the next compaction.
    pub(super) last_checkpoint: Option<Record>,
}

impl Shared {
    /// What the hosts of a process started as `--incarnation incarnation` share.
    pub(super) fn new(incarnation: u32) -> Self {
        Self {
            incarnation,
            ..Self::default()
        }
    }
}

impl Host {
    /// Slot `slot` of UAV `uav`'s process, before any setup.
    pub(super) fn new(
        uav: u32,
        slot: u32,
        shared: Rc<Shared>,
        journal_dir: Option<PathBuf>,
    ) -> Self {
        Self {
            uav,
            slot,
            shared,
            agent: None,
            run: None,
            journal_dir,
            journal: None,
            store: Vec::new(),
            rejected: RejectionCounts::default(),
            reported: [0; KINDS],
            notices: Vec::new(),
            decisions: 0,
            last_decision_t_s: 0.0,
            run_start: None,
            last_checkpoint: None,
        }
    }

    pub(super) fn header(&mut self) -> Header {
        let experiment = self
            .agent
            .as_ref()
            .map_or(self.shared.told_experiment.get(), |a| {
                a.config().experiment_id
            });
        let seq = self.shared.seq.get();
        self.shared.seq.set(seq + 1);
        Header {
            incarnation: self.shared.incarnation,
            ..Header::new(self.uav, experiment, self.run.unwrap_or(0), seq)
        }
    }

    /// Sends `r` to the orchestrator (woken once the batch of commands is answered).
    pub(super) fn send(&self, ports: &impl AgentLink, r: &Reply) -> Result<(), ProcessError> {
        ports.send_reply(r)?;
        self.shared.replied.set(true);
        Ok(())
    }

    pub(super) fn refuse(
        &mut self,
        ports: &impl AgentLink,
        code: u32,
        detail: u64,
    ) -> Result<(), ProcessError> {
        let mut r = Reply::new(self.header(), reply::ERROR);
        r.error = code;
        r.detail = detail.min(u64::from(u32::MAX)) as u32;
        self.send(ports, &r)
    }

    pub(super) fn journal(&mut self, record: &Record) -> Result<(), ProcessError> {
        if let Some(j) = &mut self.journal {
            j.append(record)?;
        }
        Ok(())
    }

    /// Writes out the journaled records: called before anything they feed leaves the process.
    pub(super) fn flush_journal(&mut self) -> Result<(), ProcessError> {
        if let Some(j) = &mut self.journal {
            j.flush()?;
        }
        Ok(())
    }

    pub(super) fn count_rejection(&mut self, kind: Rejection, sender: u32) {
        if self.rejected.count(kind) {
            tracing::warn!(
                uav = self.uav,
                sender,
                run = self.run,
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
            Ok(Delivery::Ignored | Delivery::Aside) => {}
            Err(kind) => self.count_rejection(kind, msg.header().sender),
        }
        Ok(())
    }

    /// [`Host::take`] for every message of `batch`, in (sender, sequence number) order.
    ///
    /// A drain holds every message published before it, so a copy that some other process
    /// republished (which comes after its original) never reaches the state machine before an
    /// earlier message of the same sender: it can only be refused as a duplicate, never make a
    /// real message look out of order.
    pub(super) fn take_all(&mut self, batch: Vec<PeerMessage>) -> Result<(), ProcessError> {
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

    /// `PEER_LOST` or `PEER_BACK` of the run under way: applied and journaled.
    pub(super) fn notice(&mut self, cmd: &Command) -> Result<(), ProcessError> {
        let Some(agent) = &mut self.agent else {
            return Ok(());
        };
        let mut aside = Vec::new();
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
            aside = agent.peer_back(cmd.peer, cmd.peer_incarnation);
            Record::PeerBack {
                uav: cmd.peer,
                incarnation: cmd.peer_incarnation,
            }
        };
        self.journal(&record)?;
        // What the returning UAV's process published before this was read, taken now (and
        // journaled after the return, as a replay takes it).
        for msg in aside {
            self.take(msg)?;
        }
        self.flush_journal()
    }

    /// Begins run `start` in this slot, with the packets of it that came before its start.
    pub(super) fn begin(
        &mut self,
        start: &RunStart,
        early: Vec<PeerPacket>,
    ) -> Result<(), ProcessError> {
        if let Some(agent) = &mut self.agent {
            agent.begin_run(start);
        }
        self.clear_run(Some(start));
        if let Some(j) = &mut self.journal {
            j.begin_run(start)?;
        }
        self.take_all(early.iter().flat_map(PeerPacket::messages).collect())?;
        self.flush_journal()
    }

    /// Drops the state of the run under way (`FORGET`), as a new process would hold nothing
    /// of it: a fresh state machine of the same configuration, no store, no counts. The journal
    /// stays open with everything written so far, which a `RESUME` replays.
    pub(super) fn forget(&mut self) -> Result<(), ProcessError> {
        self.flush_journal()?;
        if let Some(agent) = &self.agent {
            self.agent = Some(Agent::new(agent.config().clone()));
        }
        self.clear_run(None);
        self.rejected = RejectionCounts::default();
        self.reported = [0; KINDS];
        self.notices.clear();
        Ok(())
    }

    /// The slot's state of one run: `start`'s, fresh, or none.
    fn clear_run(&mut self, start: Option<&RunStart>) {
        self.run = start.map(|s| s.header.run);
        self.store.iter_mut().for_each(Vec::clear);
        self.decisions = 0;
        self.last_decision_t_s = 0.0;
        self.run_start = start.map(Record::run_start);
        self.last_checkpoint = None;
    }

    /// Before the peer topic is drained for a decision: the orchestrator's mark, and the
    /// checkpoint of the last decision, which the orchestrator saw complete.
    pub(super) fn before_decision(&mut self, cmd: &Command) -> Result<(), ProcessError> {
        self.forget_before(cmd.keep_from_t_s);
        self.checkpoint_if_due()
    }

    /// Decides on `cmd`'s observation (the peer topic drained), publishes the packet and replies.
    pub(super) fn decide(
        &mut self,
        ports: &impl AgentLink,
        cmd: &Command,
    ) -> Result<(), ProcessError> {
        let Some(agent) = &mut self.agent else {
            return Ok(());
        };
        let alone = agent.config().agents == 1;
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
        let packet = PeerPacket::new(outbox.evidence, outbox.plan).sent_by(self.shared.incarnation);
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
        // A lone UAV has nobody to hear it (the orchestrator reads no packets): its packet
        // would only come back to its own subscriber, to be dropped there.
        if !alone {
            ports.publish(&packet)?;
        }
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
            self.send(ports, &r)?;
            if r.more == 0 {
                return Ok(());
            }
        }
    }
}
