//! Taking up a run after a restart: the journal's replay, the catch-up from the live UAVs, and
//! the rebuild from what they hold when the journal cannot be replayed.

use arson_protocol::AGENT_SET_WORDS;
use arson_protocol::agent_to_agent::{CATCHUP_SENDERS, CatchupEntry, CatchupRequest, PeerMessage};
use arson_protocol::agent_to_orchestrator::{Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{Command, MAX_NOTICES, Notice, RunStart, set_contains};
use arson_transport::link::AgentLink;

use super::host::Host;
use super::store::without_store;
use super::{CATCHUP_TIMEOUT, ProcessError};
use crate::agent::Agent;
use crate::config::AgentConfig;
use crate::journal::{self, Record, slot_journal_path};

/// What a `RESUME` asks for: the run to take up, who is alive, the losses and returns so far,
/// and how many decisions the orchestrator saw completed.
#[derive(Clone, Copy)]
struct ResumeRequest<'a> {
    config: &'a AgentConfig,
    start: &'a RunStart,
    alive: &'a [u64; AGENT_SET_WORDS],
    notices: Option<&'a [Notice]>,
    completed_decisions: u64,
}

/// Why a restart could not take up its run: the agent refuses the `RESUME` with this error code
/// and detail (the reasons are logged where they are found).
struct Refusal(u32, u64);

impl Host {
    /// Takes up a run after a restart: the journal replayed (or the run rebuilt from the live
    /// UAVs), the notices and who is alive applied, the store of what others may ask for made
    /// again, the journal rewritten, then the catch-up from the live UAVs.
    pub(super) fn resume(
        &mut self,
        ports: &impl AgentLink,
        cmd: &Command,
        start: &RunStart,
        alive: &[u64; AGENT_SET_WORDS],
        notices: Option<&[Notice]>,
    ) -> Result<(), ProcessError> {
        let (Some(agent), Some(dir)) = (&self.agent, &self.journal_dir) else {
            return self.refuse(ports, error::OUT_OF_ORDER, 0);
        };
        let config = agent.config().clone();
        let path = slot_journal_path(dir, self.uav, self.slot);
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
        let taken_up = ResumeRequest {
            config: &config,
            start,
            alive,
            notices,
            completed_decisions: cmd.completed_decisions,
        };
        let replayed = match self.replay_or_rebuild(ports, &taken_up, &path, &run_records) {
            Ok(r) => r,
            Err(Refusal(code, detail)) => return self.refuse(ports, code, detail),
        };
        let mut agent = replayed.agent;
        let mut records = replayed.records;
        self.apply_liveness(&mut agent, &mut records, &config, alive);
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

        let caught_up = match self.catch_up(ports, &config, alive) {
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
        self.send(ports, &r)
    }

    /// The run replayed from the journal's `run_records` (of the journal at `path`), or, when
    /// they cannot be replayed (corrupt, or none: a restart on another host), rebuilt from what
    /// the other UAVs hold (under the perfect channel, everything this one published and heard).
    fn replay_or_rebuild(
        &mut self,
        ports: &impl AgentLink,
        request: &ResumeRequest<'_>,
        path: &std::path::Path,
        run_records: &[Record],
    ) -> Result<journal::replay::Replayed, Refusal> {
        let replay = journal::replay::replay(
            request.config.clone(),
            request.start,
            run_records,
            request.completed_decisions,
        );
        let e = match replay {
            Ok(r) => return Ok(r),
            Err(e) => e,
        };
        let checkpoint = run_records
            .iter()
            .rfind(|r| matches!(r, Record::Checkpoint { .. }));
        if !run_records.is_empty() {
            tracing::warn!(
                uav = self.uav,
                "journal {} cannot be replayed ({e}): rebuilding the run from what the other \
                 UAVs hold",
                path.display()
            );
        } else {
            tracing::info!(
                uav = self.uav,
                "journal {} holds nothing of this run (a restart on another host?): rebuilding \
                 the run from what the other UAVs hold",
                path.display()
            );
        }
        self.rebuild_from_peers(ports, request, checkpoint)
            .map_err(|why| {
                tracing::error!(
                    uav = self.uav,
                    "cannot resume: the journal cannot be replayed ({e}) and the run cannot be \
                 rebuilt from the other UAVs ({why})"
                );
                Refusal(error::RESUME_FAILED, 0)
            })
    }

    /// Applies to the taken-up `agent` (and its `records`) the notices sent while this process
    /// was down, then who is alive now: every other UAV in `alive` is back, every other one
    /// lost (from its first message on, if it was not already).
    fn apply_liveness(
        &mut self,
        agent: &mut Agent,
        records: &mut Vec<Record>,
        config: &AgentConfig,
        alive: &[u64; AGENT_SET_WORDS],
    ) {
        for notice in std::mem::take(&mut self.notices) {
            match notice {
                Record::PeerLost {
                    uav,
                    first_invalid_seq,
                } => agent.peer_lost(uav, first_invalid_seq),
                Record::PeerBack { uav, incarnation } => {
                    // Nothing is aside in a replayed agent: what it took was journaled.
                    agent.peer_back(uav, incarnation);
                }
                _ => continue,
            }
            records.push(notice);
        }
        for peer in 0..config.agents {
            if peer == self.uav {
                continue;
            }
            if set_contains(alive, peer) {
                // Its incarnation is not known here (a notice of its return names it): none
                // of its messages is ignored for coming from an earlier process.
                agent.peer_back(peer, 0);
                records.push(Record::PeerBack {
                    uav: peer,
                    incarnation: 0,
                });
            } else if !agent.is_lost(peer) {
                agent.peer_lost(peer, u64::MAX);
                records.push(Record::PeerLost {
                    uav: peer,
                    first_invalid_seq: u64::MAX,
                });
            }
        }
    }

    /// Asks every live UAV (request-response) for what it published after its last message this
    /// agent holds, and reads what each lost UAV published from that UAV's own journal if it is
    /// on this host; then asks the live UAVs for what they heard from the lost ones after that
    /// (all of it when no journal is at hand). Returns how many messages came.
    fn catch_up(
        &mut self,
        ports: &impl AgentLink,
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
                let read = journal::read(&slot_journal_path(&dir, peer, self.slot))?;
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
        // A lost UAV's journal on another host (or a restart on a host without the others'
        // journals) is out of reach: what the live UAVs heard from it stands in for it. On one
        // host with every journal this finds nothing more.
        let lost: Vec<u32> = (0..config.agents.min(CATCHUP_SENDERS as u32))
            .filter(|&p| p != me && !set_contains(alive, p))
            .collect();
        if lost.is_empty() {
            return Ok(got);
        }
        let live = (0..config.agents.min(CATCHUP_SENDERS as u32))
            .filter(|&p| p != me && set_contains(alive, p));
        for peer in live {
            let mut request = CatchupRequest::new(self.header());
            for &l in &lost {
                request.wanted[l as usize] = next_wanted(self, l);
            }
            let batch = self.fetch_from(ports, peer, request)?;
            got += batch.len() as u64;
            self.take_all(batch)?;
        }
        Ok(got)
    }

    /// Every message live UAV `peer` holds that `request` wants, chunk after chunk.
    fn fetch_from(
        &mut self,
        ports: &impl AgentLink,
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
    /// after it are taken again from them ([`journal::rebuild::records_from_messages`]). What they
    /// publish again must be what the others heard from it, else the rebuild is refused (a
    /// limited channel may have kept some of it from every live UAV; the others keep messages
    /// only back to the checkpoints the orchestrator's mark allows).
    fn rebuild_from_peers(
        &mut self,
        ports: &impl AgentLink,
        request: &ResumeRequest<'_>,
        checkpoint: Option<&Record>,
    ) -> Result<journal::replay::Replayed, String> {
        let ResumeRequest {
            config,
            start,
            alive,
            notices,
            completed_decisions,
        } = *request;
        let notices = notices.ok_or_else(|| {
            format!(
                "the run had more than {MAX_NOTICES} losses and returns, more than RESUME carries"
            )
        })?;
        let restored = match checkpoint {
            Some(record @ Record::Checkpoint { state, .. }) => {
                match Agent::restore(config.clone(), state) {
                    Ok(agent) => Some((record, agent)),
                    Err(e) => {
                        tracing::warn!(uav = self.uav, "its last checkpoint cannot be used: {e}");
                        None
                    }
                }
            }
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
        let records =
            journal::rebuild::records_from_messages(start, me, &mine, &others, notices, from);
        let replayed =
            journal::replay::replay(config.clone(), start, &records, completed_decisions)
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
}
