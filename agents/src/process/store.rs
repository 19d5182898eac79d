//! What an agent keeps for others: the messages it serves to catch-ups, forgotten below the
//! orchestrator's mark, and the checkpoints that bound its journal.

use arson_protocol::PROTOCOL_VERSION;
use arson_protocol::agent_to_agent::{
    CATCHUP_CHUNK, CATCHUP_SENDERS, CatchupChunk, CatchupEntry, CatchupRequest,
};
use arson_protocol::orchestrator_to_agent::checkpoint_every;
use arson_protocol::rejection::Rejection;

use super::ProcessError;
use super::host::Host;
use crate::journal::{JournalError, JournaledMessage, Record};

/// Every how many decisions an agent checks that its journal is still there.
const VANISHED_CHECK_EVERY: u64 = 64;

impl Host {
    /// Answers a catch-up request from what this agent holds, into `chunk` (an empty chunk in
    /// shared memory).
    pub(super) fn answer(&mut self, request: &CatchupRequest, chunk: &mut CatchupChunk) {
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
    pub(super) fn forget_before(&mut self, t_s: f64) {
        for list in &mut self.store {
            let n = list.partition_point(|m| m.t_s() < t_s);
            if n > 0 {
                list.drain(..n);
            }
        }
    }

    /// Every [`checkpoint_every`] decisions, and as soon as the journal is found removed from
    /// outside: the journal is compacted to the run start, the last checkpoint (without its
    /// store) and a new one (the agent's state and its store), so it stays bounded however long
    /// the run, and a restart finds it.
    pub(super) fn checkpoint_if_due(&mut self) -> Result<(), ProcessError> {
        let (Some(agent), Some(journal), Some(run_start)) =
            (&self.agent, &mut self.journal, &self.run_start)
        else {
            return Ok(());
        };
        let n = self.decisions;
        let every = checkpoint_every(agent.config().agents);
        let done = matches!(self.last_checkpoint, Some(Record::Checkpoint { decisions, .. })
            if decisions == n);
        // A journal removed from outside (a clean-up of its folder) is written again at once,
        // from a checkpoint: looked for every few decisions, as it costs two `stat`s.
        let vanished = n.is_multiple_of(VANISHED_CHECK_EVERY) && journal.vanished();
        if vanished {
            tracing::warn!(
                uav = self.uav,
                decisions = n,
                "the journal was removed from outside: written again from a checkpoint"
            );
        }
        if vanished && done {
            journal.write_again()?;
            return Ok(());
        }
        if n == 0 || done || !(vanished || n.is_multiple_of(every)) {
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
}

/// A checkpoint record with an empty store (the older checkpoint of a journal keeps none).
pub(super) fn without_store(record: Record) -> Record {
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
