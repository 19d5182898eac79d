//! The agent's durable journal: every input its state machine was fed, evidence first, run by run.
//!
//! The agent is a deterministic state machine of its inputs (the run start, the messages delivered
//! to it, the lost and back notices, the observations it decided on), so a journal of those inputs
//! rebuilds it exactly, belief, policy streams and sequence numbers included: a restarted agent
//! process replays its journal and goes on as if it had never died.
//!
//! File format: a sequence of frames `[len: u32 LE][crc32 of the payload: u32 LE][payload]`, the
//! payload a postcard-encoded [`Record`]. Records are framed one by one as they are known and
//! written out with one `write(2)` ([`Journal::flush`]) before anything they feed leaves the process
//! (a published packet, a reply, a catch-up answer): a killed process can lose only records whose
//! effects nobody saw, and a decision costs one system call, not one per record. A torn or corrupt
//! frame ends the journal: it and anything after it are skipped, and the journal is rewritten from
//! its whole records when the agent resumes.
//!
//! One file per agent for the whole experiment (`uav-<id>.journal`), opened once: a run costs no
//! file creation, rename or `fsync`. Each run begins with its [`Record::RunStart`]; with
//! [`Retention::LastRun`] (the default, on a tmpfs) the file is truncated there, so it holds one
//! run; with [`Retention::AllRuns`] (`--journal-dir`) runs follow each other and
//! [`ReadJournal::run`] finds one.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart};
use serde::{Deserialize, Serialize};

pub mod rebuild;
pub mod replay;

pub use crate::journaled::JournaledMessage;

/// One input of the agent state machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Record {
    /// The run began (always the first record).
    RunStart {
        /// The experiment.
        experiment_id: u64,
        /// The run.
        run: u32,
        /// The run's seed.
        run_seed: u64,
        /// The fires told (psychic only).
        fires: Vec<u32>,
    },
    /// A peer message was delivered and accepted.
    Delivered(JournaledMessage),
    /// A UAV was lost.
    PeerLost {
        /// The UAV.
        uav: u32,
        /// The first of its sequence numbers that no longer counts.
        first_invalid_seq: u64,
    },
    /// A UAV is back.
    PeerBack {
        /// The UAV.
        uav: u32,
        /// The incarnation of the process that took its run up.
        incarnation: u32,
    },
    /// The agent published a message (written before it is published, after its decision's
    /// record). Not an input: replay skips it; a restarted peer reads a lost UAV's messages here.
    Published(JournaledMessage),
    /// The agent decided on an observation.
    Decide {
        /// The observation's sequence number.
        seq: u64,
        /// Its time, seconds.
        t_s: f64,
        /// Its cell.
        cell: u32,
        /// Its sample code.
        sample: u32,
    },
    /// The agent's whole state after a number of decisions: replay restores it and goes on from
    /// there, so what came before it is no longer needed ([`Journal::compact`]).
    Checkpoint {
        /// Decisions of the run completed before it.
        decisions: u64,
        /// Time of the last of them, seconds.
        t_s: f64,
        /// [`Agent::checkpoint`](crate::agent::Agent::checkpoint)'s bytes.
        state: Vec<u8>,
        /// The messages the agent kept to serve catch-ups (every sender, in sender then
        /// sequence order); the older of a journal's two checkpoints keeps none.
        store: Vec<JournaledMessage>,
    },
}

impl Record {
    /// The record of a run start.
    pub fn run_start(start: &RunStart) -> Self {
        Record::RunStart {
            experiment_id: start.header.experiment_id,
            run: start.header.run,
            run_seed: start.run_seed,
            fires: start.fires().to_vec(),
        }
    }

    /// The record of a decision on `obs`.
    pub fn decide(obs: &Observation) -> Self {
        Record::Decide {
            seq: obs.header.seq,
            t_s: obs.t_s,
            cell: obs.cell,
            sample: obs.sample,
        }
    }
}

/// What went wrong with a journal.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// The file could not be read or written.
    #[error("journal {}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// A record could not be encoded.
    #[error("cannot encode a journal record: {0}")]
    Encode(String),
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> JournalError + '_ {
    move |e| JournalError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Which runs a journal keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Retention {
    /// Only the run under way: the file is truncated at each run start (bounded size).
    LastRun,
    /// Every run, one after the other (for a journal folder the user keeps).
    AllRuns,
}

/// An agent's journal, open for appending.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    retention: Retention,
    /// Where the run under way starts in the file (0 under [`Retention::LastRun`]).
    run_offset: usize,
    /// Framed records not yet written.
    pending: Vec<u8>,
    scratch: Vec<u8>,
}

/// The journal file of UAV `uav`, in folder `dir`: that of its first slot of runs in flight
/// (the only one with one run at a time), see [`slot_journal_path`].
pub fn journal_path(dir: &Path, uav: u32) -> PathBuf {
    slot_journal_path(dir, uav, 0)
}

/// The journal file of slot `slot` of UAV `uav`'s runs in flight, in folder `dir`: each slot's
/// runs follow each other in it (`uav-<id>.journal` for slot 0, `uav-<id>.slot-<n>.journal` for
/// the others).
pub fn slot_journal_path(dir: &Path, uav: u32, slot: u32) -> PathBuf {
    if slot == 0 {
        dir.join(format!("uav-{uav}.journal"))
    } else {
        dir.join(format!("uav-{uav}.slot-{slot}.journal"))
    }
}

/// Appends the frame of `record` to `out`, encoding it in `scratch` (reused: no allocation once
/// it has grown); `out` is untouched if encoding fails.
fn encode_frame(
    record: &Record,
    scratch: &mut Vec<u8>,
    out: &mut Vec<u8>,
) -> Result<(), JournalError> {
    let mut buf = std::mem::take(scratch);
    buf.clear();
    let buf = postcard::to_extend(record, buf).map_err(|e| JournalError::Encode(e.to_string()))?;
    out.extend_from_slice(&(buf.len() as u32).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&buf).to_le_bytes());
    out.extend_from_slice(&buf);
    *scratch = buf;
    Ok(())
}

impl Journal {
    /// Opens the journal at `path` for appending, creating it (and its folder) if needed; what it
    /// holds stays until the next [`Journal::begin_run`].
    pub fn open(path: &Path, retention: Retention) -> Result<Self, JournalError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        // Readable too: a compaction copies the earlier runs from the open file, which holds
        // them even when its name was removed.
        let file = File::options()
            .create(true)
            .read(true)
            .append(true)
            .open(path)
            .map_err(io_err(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
            retention,
            run_offset: 0,
            pending: Vec::new(),
            scratch: Vec::new(),
        })
    }

    /// Starts run `start`: under [`Retention::LastRun`] the file is emptied first (one
    /// `ftruncate`); the run start record is appended (written by the next flush).
    pub fn begin_run(&mut self, start: &RunStart) -> Result<(), JournalError> {
        self.pending.clear();
        if self.vanished() {
            self.write_again()?;
        }
        if self.retention == Retention::LastRun {
            self.file.set_len(0).map_err(io_err(&self.path))?;
        }
        let len = self.file.metadata().map_err(io_err(&self.path))?.len();
        self.run_offset = usize::try_from(len).unwrap_or(usize::MAX);
        self.append(&Record::run_start(start))
    }

    /// Replaces the run under way with `records` (its run start and checkpoints): what the
    /// file held of the run, and what was appended and not yet written, is superseded. Written
    /// to a temporary file first, then renamed, so a crash leaves the old or the new journal
    /// whole. Under [`Retention::AllRuns`] the earlier runs are copied along (the cost grows
    /// with them).
    pub fn compact(&mut self, records: &[Record]) -> Result<(), JournalError> {
        let tmp = self.path.with_extension("journal.tmp");
        let mut bytes = self.written(self.run_offset)?;
        for r in records {
            encode_frame(r, &mut self.scratch, &mut bytes)?;
        }
        self.replace_with(&tmp, &bytes)
    }

    /// The first `len` bytes of the file, read through the open file (its name may be gone).
    fn written(&self, len: usize) -> Result<Vec<u8>, JournalError> {
        use std::os::unix::fs::FileExt as _;
        let mut bytes = vec![0; len];
        self.file
            .read_exact_at(&mut bytes, 0)
            .map_err(io_err(&self.path))?;
        Ok(bytes)
    }

    /// Whether the journal's name no longer leads to the file this writes (an outside clean-up
    /// removed it, or its folder): what is written from then on would be found by no restart.
    /// One `stat` of the name and one of the file.
    pub fn vanished(&self) -> bool {
        use std::os::unix::fs::MetadataExt as _;
        match (std::fs::metadata(&self.path), self.file.metadata()) {
            (Ok(named), Ok(open)) => named.dev() != open.dev() || named.ino() != open.ino(),
            (Err(_), _) => true,
            (_, Err(_)) => false,
        }
    }

    /// Writes the whole file again under its name (and its folder, if that went too), from
    /// what the open file holds.
    pub fn write_again(&mut self) -> Result<(), JournalError> {
        let len = self.file.metadata().map_err(io_err(&self.path))?.len();
        let bytes = self.written(usize::try_from(len).unwrap_or(usize::MAX))?;
        let pending = std::mem::take(&mut self.pending);
        let tmp = self.path.with_extension("journal.tmp");
        self.replace_with(&tmp, &bytes)?;
        self.pending = pending;
        Ok(())
    }

    fn replace_with(&mut self, tmp: &Path, bytes: &[u8]) -> Result<(), JournalError> {
        // The folder too: an outside clean-up may have removed it with the journal.
        if let Some(dir) = self.path.parent() {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        std::fs::write(tmp, bytes).map_err(io_err(tmp))?;
        std::fs::rename(tmp, &self.path).map_err(io_err(&self.path))?;
        self.file = File::options()
            .read(true)
            .append(true)
            .open(&self.path)
            .map_err(io_err(&self.path))?;
        self.pending.clear();
        Ok(())
    }

    /// Replaces the records of the run that `read` (this file, read) holds from record
    /// `from_record` on with `records`, keeping every earlier run: written to a temporary file
    /// first, then renamed, so a crash leaves the old or the new journal whole. For a resume,
    /// never on the path of a run.
    pub fn rewrite_run(
        &mut self,
        read: &ReadJournal,
        from_record: usize,
        records: &[Record],
    ) -> Result<(), JournalError> {
        let tmp = self.path.with_extension("journal.tmp");
        self.run_offset = read.offset_of(from_record);
        let mut bytes = read.bytes[..self.run_offset].to_vec();
        for r in records {
            encode_frame(r, &mut self.scratch, &mut bytes)?;
        }
        self.replace_with(&tmp, &bytes)
    }

    /// Appends one record (written out by the next [`Journal::flush`]).
    pub fn append(&mut self, record: &Record) -> Result<(), JournalError> {
        encode_frame(record, &mut self.scratch, &mut self.pending)
    }

    /// Writes every appended record with one `write(2)`: they survive the process from then on.
    pub fn flush(&mut self) -> Result<(), JournalError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let r = self
            .file
            .write_all(&self.pending)
            .map_err(io_err(&self.path));
        self.pending.clear();
        r
    }
}

/// What reading a journal found.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadJournal {
    /// Every whole record, in order.
    pub records: Vec<Record>,
    /// Byte offset of each record's frame in the file.
    pub offsets: Vec<usize>,
    /// Bytes that are not whole records (a torn tail, or corrupt frames), skipped.
    pub skipped_bytes: usize,
    /// Indices of the records that follow skipped bytes (a corrupt stretch before them).
    pub gaps: Vec<usize>,
    /// Where the last whole record ends.
    end: usize,
    /// The file's bytes.
    bytes: Vec<u8>,
}

impl ReadJournal {
    /// Where record `index` starts (the end of the whole records for `index == records.len()`).
    pub fn offset_of(&self, index: usize) -> usize {
        self.offsets.get(index).copied().unwrap_or(self.end)
    }

    /// The records of run `run` of experiment `experiment_id`: from its last run start up to the
    /// next run start, as `(index of the first, records)`; none (at the end) if the journal does
    /// not hold it.
    pub fn run(&self, experiment_id: u64, run: u32) -> (usize, &[Record]) {
        let start = self.records.iter().rposition(|r| {
            matches!(r, Record::RunStart { experiment_id: e, run: n, .. }
                if *e == experiment_id && *n == run)
        });
        let Some(start) = start else {
            return (self.records.len(), &[]);
        };
        let end = self.records[start + 1..]
            .iter()
            .position(|r| matches!(r, Record::RunStart { .. }))
            .map_or(self.records.len(), |k| start + 1 + k);
        (start, &self.records[start..end])
    }

    /// The records of run `run` that can be replayed as one, as `(index of its run start,
    /// records)`: all of them when nothing was skipped; else the run start, then from the last
    /// whole checkpoint (which restores everything before it) up to the next skipped stretch,
    /// or from the start up to the first one when there is no checkpoint. A replay of less than
    /// the completed decisions falls back on what the other UAVs hold.
    pub fn restorable(&self, experiment_id: u64, run: u32) -> (usize, Vec<Record>) {
        let (at, records) = self.run(experiment_id, run);
        let gap_after = |from: usize| {
            self.gaps
                .iter()
                .filter_map(|&g| g.checked_sub(at))
                .find(|&g| g > from && g <= records.len())
                .unwrap_or(records.len())
        };
        let last_checkpoint = records
            .iter()
            .rposition(|r| matches!(r, Record::Checkpoint { .. }));
        let kept = match last_checkpoint {
            Some(c) => {
                // From the start of the stretch that holds the checkpoint (so the one before
                // it stays when nothing between them was skipped).
                let from = self
                    .gaps
                    .iter()
                    .filter_map(|&g| g.checked_sub(at))
                    .filter(|&g| g > 0 && g <= c)
                    .max()
                    .unwrap_or(1);
                let mut kept = vec![records[0].clone()];
                kept.extend_from_slice(&records[from..gap_after(c)]);
                kept
            }
            None => records[..gap_after(0)].to_vec(),
        };
        (at, kept)
    }
}

/// Reads the whole records of the journal at `path`; a missing file has none.
pub fn read(path: &Path) -> Result<ReadJournal, JournalError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(io_err(path)(e)),
    };
    Ok(decode_owned(bytes))
}

/// Decodes every whole frame: one that is torn, fails its checksum or does not decode is
/// skipped up to the next offset where a whole frame begins (a gap), or to the end.
pub fn decode(bytes: &[u8]) -> ReadJournal {
    decode_owned(bytes.to_vec())
}

/// The record of the whole frame at `at` and the frame's length, if one begins there.
fn frame_at(bytes: &[u8], at: usize) -> Option<(Record, usize)> {
    let head = bytes.get(at..at.checked_add(8)?)?;
    let len = u32::from_le_bytes([head[0], head[1], head[2], head[3]]) as usize;
    let crc = u32::from_le_bytes([head[4], head[5], head[6], head[7]]);
    let payload = bytes.get(at + 8..(at + 8).checked_add(len)?)?;
    if crc32fast::hash(payload) != crc {
        return None;
    }
    let record = postcard::from_bytes::<Record>(payload).ok()?;
    Some((record, 8 + len))
}

/// [`decode`] of bytes it keeps (for [`Journal::rewrite_run`]) without copying them.
fn decode_owned(bytes: Vec<u8>) -> ReadJournal {
    let mut records = Vec::new();
    let mut offsets = Vec::new();
    let mut gaps = Vec::new();
    let (mut at, mut end, mut skipped) = (0, 0, 0);
    while at < bytes.len() {
        if let Some((record, len)) = frame_at(&bytes, at) {
            records.push(record);
            offsets.push(at);
            at += len;
            end = at;
            continue;
        }
        match (at + 1..bytes.len()).find(|&o| frame_at(&bytes, o).is_some()) {
            Some(next) => {
                skipped += next - at;
                gaps.push(records.len());
                at = next;
            }
            None => {
                skipped += bytes.len() - at;
                break;
            }
        }
    }
    ReadJournal {
        records,
        offsets,
        skipped_bytes: skipped,
        gaps,
        end,
        bytes,
    }
}

/// The messages a journal says its UAV `uav` published, in order, with headers of
/// `experiment_id`, run `run`: those its checkpoint kept, then those published after it.
pub fn published(records: &[Record], uav: u32, experiment_id: u64, run: u32) -> Vec<PeerMessage> {
    let mut out = Vec::new();
    for r in records {
        match r {
            Record::Published(m) => out.push(m.message(experiment_id, run)),
            Record::Checkpoint { store, .. } if !store.is_empty() => {
                out.clear();
                out.extend(
                    store
                        .iter()
                        .map(|m| m.message(experiment_id, run))
                        .filter(|m| m.header().sender == uav),
                );
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::rebuild::records_from_messages;
    use super::replay::{ReplayError, replay};
    use super::*;
    use crate::agent::{Agent, Delivery};
    use crate::belief::SensorModel;
    use crate::config::AgentConfig;
    use crate::config::{PlannerParams, PsoParams};
    use crate::grid::Grid;
    use crate::policy::{Policy, registry};
    use arson_protocol::agent_to_agent::Evidence;
    use arson_protocol::orchestrator_to_agent::sample;
    use arson_protocol::orchestrator_to_agent::{Notice, notice};

    fn named_policy(name: &str) -> Policy {
        registry::find(name).unwrap_or_else(|| panic!("no policy {name}"))
    }

    use arson_protocol::{Header, MAX_FIRES, ORCHESTRATOR_ID};

    fn config(uav_id: u32) -> AgentConfig {
        AgentConfig {
            experiment_id: 9,
            uav_id,
            agents: 2,
            grid: Grid {
                a: 6,
                b: 5,
                cell_m: 100.0,
            },
            model: SensorModel {
                p_tp: 0.9,
                p_fp: 0.05,
                prior: 0.05,
                p_sure: 0.95,
            },
            policy: named_policy("planned"),
            planner: PlannerParams {
                plan_len: 4,
                replan_every: 2,
                pso: PsoParams {
                    particles: 8,
                    iterations: 8,
                    ..PsoParams::default()
                },
            },
            channel: arson_protocol::channel::ChannelParams::PERFECT,
            prior_map: None,
            circle_m: 100.0,
        }
    }

    fn start() -> RunStart {
        RunStart {
            header: Header::new(ORCHESTRATOR_ID, 9, 3, 0),
            run_seed: 77,
            n_fires: 0,
            slot: 0,
            fires: [0; MAX_FIRES],
        }
    }

    /// Drives UAV 0 through `steps` decisions with a peer's evidence between them, journaling
    /// every input; returns the agent and the records.
    fn drive(steps: u64) -> (Agent, Vec<Record>) {
        drive_checkpointed(steps, None)
    }

    /// [`drive`], with a checkpoint (no store) journaled after `checkpoint_at` decisions, as an
    /// agent process does at its next command.
    fn drive_checkpointed(steps: u64, checkpoint_at: Option<u64>) -> (Agent, Vec<Record>) {
        let mut a = Agent::new(config(0));
        let s = start();
        a.begin_run(&s);
        let mut records = vec![Record::run_start(&s)];
        let mut t_s = 0.0;
        let mut code = sample::NONE;
        let mut cell = 0;
        for k in 0..steps {
            if checkpoint_at == Some(k) {
                records.push(Record::Checkpoint {
                    decisions: k,
                    t_s: t_s - 5.0,
                    state: a.checkpoint().unwrap_or_else(|e| panic!("{e}")),
                    store: Vec::new(),
                });
            }
            // Sent by UAV 1 a second before UAV 0's decision.
            let peer = PeerMessage::Evidence(Evidence::new(
                Header::new(1, 9, 3, k),
                t_s - 1.0,
                (k * 7 % 30) as u32,
                k % 3 == 0,
            ));
            assert_eq!(a.deliver(peer), Ok(Delivery::Accepted));
            records.push(Record::Delivered(JournaledMessage::new(&peer)));
            let obs = Observation {
                header: Header::new(ORCHESTRATOR_ID, 9, 3, k + 1),
                t_s,
                cell,
                sample: code,
            };
            records.push(Record::decide(&obs));
            cell = a
                .decide(&obs)
                .map(|o| o.next_cell())
                .unwrap_or_else(|e| panic!("{e}"));
            t_s += 5.0;
            code = if k % 4 == 1 {
                sample::POSITIVE
            } else {
                sample::NEGATIVE
            };
        }
        (a, records)
    }

    /// Both agents take the same next decision (a resume at t = 100 s).
    fn assert_same_next_plan(mut a: Agent, mut b: Agent) {
        let obs = Observation {
            header: Header::new(ORCHESTRATOR_ID, 9, 3, 99),
            t_s: 100.0,
            cell: 0,
            sample: sample::RESUME,
        };
        let pa = a
            .decide(&obs)
            .map(|o| o.plan)
            .unwrap_or_else(|e| panic!("{e}"));
        let pb = b
            .decide(&obs)
            .map(|o| o.plan)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(pa, pb);
    }

    #[test]
    fn replay_rebuilds_the_agent_exactly() {
        let (a, records) = drive(12);
        let r = replay(config(0), &start(), &records, 12).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.agent.belief_digest(), a.belief_digest());
        for c in 0..30 {
            assert_eq!(r.agent.belief().counts(c), a.belief().counts(c));
        }
        assert_eq!(r.received.len(), 12);
        assert_eq!(r.agent.due_messages(100.0), 0);
        assert_eq!(r.published.len(), 12 + 11, "12 plans, 11 samples");
        // The next decision is the same too: same policy stream, same route, same seq numbers.
        assert_same_next_plan(a, r.agent);
    }

    /// Issue 14: a restart whose journal is lost rebuilds the agent from what it published and
    /// what its peer published, as the peers hold them: the same agent as the journal's replay.
    #[test]
    fn records_rebuilt_from_the_messages_replay_to_the_same_agent() {
        let (a, records) = drive(12);
        let live = replay(config(0), &start(), &records, 12).unwrap_or_else(|e| panic!("{e}"));
        // What the peers hold: UAV 0's messages (shuffled, one twice) and UAV 1's.
        let mut mine = live.published.clone();
        mine.reverse();
        mine.push(live.published[3]);
        let others: Vec<PeerMessage> = live.received.iter().rev().copied().collect();
        let rebuilt = records_from_messages(&start(), 0, &mine, &others, &[], None);
        let r = replay(config(0), &start(), &rebuilt, 12).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.published, live.published);
        assert_eq!(r.agent.belief_digest(), a.belief_digest());
        for c in 0..30 {
            assert_eq!(r.agent.belief().counts(c), a.belief().counts(c));
        }
        assert_same_next_plan(a, r.agent);
        // A decision its peers never heard of is missing, and said so.
        assert!(matches!(
            replay(config(0), &start(), &rebuilt, 13),
            Err(ReplayError::MissingDecisions { .. })
        ));
    }

    /// Losses and returns go where the orchestrator told them among the decisions: a loss
    /// before any event at its time, a return in (time, UAV id) order.
    #[test]
    fn rebuilt_notices_keep_their_place_in_event_order() {
        let (_, records) = drive(4);
        let live = replay(config(0), &start(), &records, 4).unwrap_or_else(|e| panic!("{e}"));
        let notices = [
            Notice {
                t_s: 10.0,
                first_invalid_seq: 2,
                uav: 1,
                kind: notice::LOST,
                incarnation: 0,
                reserved: 0,
            },
            Notice {
                t_s: 10.0,
                first_invalid_seq: 0,
                uav: 0,
                kind: notice::LOST,
                incarnation: 0,
                reserved: 0,
            },
            Notice {
                t_s: 15.0,
                first_invalid_seq: 0,
                uav: 1,
                kind: notice::BACK,
                incarnation: 0,
                reserved: 0,
            },
        ];
        let rebuilt =
            records_from_messages(&start(), 0, &live.published, &live.received, &notices, None);
        let kinds: Vec<String> = rebuilt
            .iter()
            .filter_map(|r| match r {
                Record::Decide { t_s, .. } => Some(format!("decide {t_s}")),
                Record::PeerLost { uav, .. } => Some(format!("lost {uav}")),
                Record::PeerBack { uav, .. } => Some(format!("back {uav}")),
                Record::Delivered(_) => Some("heard".into()),
                _ => None,
            })
            .collect();
        // UAV 1's messages at t = -1, 4, 9, 14; UAV 0's decisions at 0, 5, 10, 15; its own loss
        // is not a notice for itself; the return of UAV 1 at 15 comes after UAV 0's decision at
        // 15 (UAV 0 < UAV 1).
        assert_eq!(
            kinds,
            [
                "heard",
                "decide 0",
                "heard",
                "decide 5",
                "heard",
                "lost 1",
                "decide 10",
                "heard",
                "decide 15",
                "back 1"
            ],
            "{kinds:?}"
        );
    }

    #[test]
    fn a_decision_that_did_not_complete_is_dropped_but_its_inputs_stay() {
        let (_, records) = drive(6);
        let r = replay(config(0), &start(), &records, 5).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            r.agent.due_messages(25.0),
            1,
            "the last delivery waits for the decision taken again"
        );
        assert_eq!(
            r.records
                .iter()
                .filter(|r| matches!(r, Record::Decide { .. }))
                .count(),
            5
        );
        assert_eq!(
            replay(config(0), &start(), &records, 7).err(),
            Some(ReplayError::MissingDecisions {
                found: 6,
                expected: 7
            })
        );
        let mut other = start();
        other.header.run = 4;
        assert!(matches!(
            replay(config(0), &other, &records, 0),
            Err(ReplayError::OtherRun { .. })
        ));
    }

    /// Regression: an agent killed before its journal held anything panicked on resume
    /// (`records[1..]` of an empty journal).
    #[test]
    fn an_empty_journal_resumes_at_the_start_of_the_run() {
        let r = replay(config(0), &start(), &[], 0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.records, vec![Record::run_start(&start())]);
        assert_eq!(r.agent.run(), Some(3));
        assert_eq!(
            replay(config(0), &start(), &[], 2).err(),
            Some(ReplayError::OtherRun {
                experiment_id: 9,
                run: 3
            })
        );
    }

    #[test]
    fn a_torn_or_corrupt_tail_is_skipped() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let path = journal_path(dir.path(), 0);
        let (_, records) = drive(4);
        let mut j = Journal::open(&path, Retention::LastRun).unwrap_or_else(|e| panic!("{e}"));
        j.begin_run(&start()).unwrap_or_else(|e| panic!("{e}"));
        for (i, r) in records[1..].iter().enumerate() {
            j.append(r).unwrap_or_else(|e| panic!("{e}"));
            if i % 3 == 0 {
                j.flush().unwrap_or_else(|e| panic!("{e}"));
            }
        }
        j.flush().unwrap_or_else(|e| panic!("{e}"));
        let whole = std::fs::read(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(decode(&whole).records, records);
        // Torn in the middle of the last record.
        let torn = &whole[..whole.len() - 3];
        let d = decode(torn);
        assert_eq!(d.records, records[..records.len() - 1]);
        assert!(d.skipped_bytes > 0);
        // A flipped byte in the third record's payload: skipped, the records after it found
        // again, and a replay uses those before it only.
        let mut corrupt = whole.clone();
        let mut at = 0;
        for _ in 0..2 {
            let len = u32::from_le_bytes([
                corrupt[at],
                corrupt[at + 1],
                corrupt[at + 2],
                corrupt[at + 3],
            ]) as usize;
            at += 8 + len;
        }
        corrupt[at + 9] ^= 0x40;
        let d = decode(&corrupt);
        assert_eq!(d.records[..2], records[..2]);
        assert_eq!(d.records[2..], records[3..]);
        assert_eq!(d.gaps, vec![2]);
        assert_eq!(d.restorable(9, 3).1, records[..2]);
        assert_eq!(
            read(&dir.path().join("missing"))
                .map(|r| r.records.len())
                .ok(),
            Some(0)
        );
    }

    fn written(j: &mut Journal, records: &[Record]) {
        for r in records {
            j.append(r).unwrap_or_else(|e| panic!("{e}"));
        }
        j.flush().unwrap_or_else(|e| panic!("{e}"));
    }

    /// One file per agent for the experiment: a run start empties it (the last run only), or
    /// appends to it (every run), and a run is found and rewritten in place of its own records.
    #[test]
    fn runs_follow_each_other_in_one_file_and_one_is_found_and_rewritten() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let (_, records) = drive(3);
        let (first, second) = (start(), {
            let mut s = start();
            s.header.run = 4;
            s
        });
        let second_records: Vec<Record> = std::iter::once(Record::run_start(&second))
            .chain(records[1..].iter().cloned())
            .collect();
        for (retention, runs_kept) in [(Retention::LastRun, 1), (Retention::AllRuns, 2)] {
            let path = dir.path().join(format!("{retention:?}.journal"));
            let mut j = Journal::open(&path, retention).unwrap_or_else(|e| panic!("{e}"));
            j.begin_run(&first).unwrap_or_else(|e| panic!("{e}"));
            written(&mut j, &records[1..]);
            j.begin_run(&second).unwrap_or_else(|e| panic!("{e}"));
            written(&mut j, &second_records[1..]);
            let read = read(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                read.records.len(),
                runs_kept * records.len(),
                "{retention:?}"
            );
            let (at, run4) = read.run(9, 4);
            assert_eq!(run4, &second_records[..], "{retention:?}");
            let (_, run3) = read.run(9, 3);
            assert_eq!(run3.len(), if runs_kept == 2 { records.len() } else { 0 });
            assert_eq!(read.run(9, 5).1.len(), 0);
            // A resume rewrites its run only: the earlier run stays whole.
            j.rewrite_run(&read, at, &second_records[..2])
                .unwrap_or_else(|e| panic!("{e}"));
            written(&mut j, &second_records[2..3]);
            let again = super::read(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(again.run(9, 4).1, &second_records[..3], "{retention:?}");
            assert_eq!(again.run(9, 3).1, run3, "{retention:?}");
            // Reopened (a new process), nothing is lost before the next run start.
            drop(j);
            let j = Journal::open(&path, retention).unwrap_or_else(|e| panic!("{e}"));
            drop(j);
            assert_eq!(
                super::read(&path).map(|r| r.records).ok(),
                Some(again.records)
            );
        }
    }

    /// Issue 14 (a run's journal bounded by checkpoints): the run start, a checkpoint and the
    /// records after it replay to the agent the whole journal gives, and so does the whole
    /// journal with the checkpoint inside it.
    #[test]
    fn a_checkpoint_and_its_tail_replay_to_the_same_agent() {
        let (a, records) = drive_checkpointed(12, Some(7));
        let c = records
            .iter()
            .position(|r| matches!(r, Record::Checkpoint { .. }))
            .unwrap_or_else(|| panic!("no checkpoint"));
        let mut compacted = vec![records[0].clone()];
        compacted.extend_from_slice(&records[c..]);
        for journal in [&records, &compacted] {
            let r = replay(config(0), &start(), journal, 12).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(r.agent.belief_digest(), a.belief_digest());
            assert_eq!(r.checkpoint_decisions, 7);
            assert_eq!(
                r.published.len(),
                5 + 5,
                "decisions 8 to 12: 5 plans, 5 samples"
            );
            assert_eq!(r.records.len(), compacted.len());
            assert_same_next_plan(a.clone(), r.agent);
        }
        // A checkpoint past what the orchestrator saw complete cannot be taken back.
        assert!(matches!(
            replay(config(0), &start(), &compacted, 6),
            Err(ReplayError::Checkpoint { decisions: 7, .. })
        ));
    }

    /// Issue 14: a rebuild from the peers' messages that starts at a checkpoint places only
    /// what came after it, and replays to the same agent.
    #[test]
    fn records_rebuilt_after_a_checkpoint_replay_to_the_same_agent() {
        let (a, records) = drive_checkpointed(12, Some(7));
        let whole = replay(config(0), &start(), &records[..1], 0).map(|_| ());
        assert!(whole.is_ok());
        let (_, plain) = drive(12);
        let live = replay(config(0), &start(), &plain, 12).unwrap_or_else(|e| panic!("{e}"));
        let checkpoint = records
            .iter()
            .find(|r| matches!(r, Record::Checkpoint { .. }))
            .unwrap_or_else(|| panic!("no checkpoint"));
        let Record::Checkpoint { state, .. } = checkpoint else {
            unreachable!()
        };
        let restored = Agent::restore(config(0), state).unwrap_or_else(|e| panic!("{e}"));
        let rebuilt = records_from_messages(
            &start(),
            0,
            &live.published,
            &live.received,
            &[],
            Some((checkpoint, &restored)),
        );
        let decisions = rebuilt
            .iter()
            .filter(|r| matches!(r, Record::Decide { .. }))
            .count();
        assert_eq!(decisions, 5, "only the decisions after the checkpoint");
        let r = replay(config(0), &start(), &rebuilt, 12).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.agent.belief_digest(), a.belief_digest());
        assert_eq!(r.published, live.published[live.published.len() - 10..]);
        assert_same_next_plan(a, r.agent);
    }

    fn framed(records: &[Record]) -> (Vec<u8>, Vec<usize>) {
        let (mut bytes, mut scratch, mut starts) = (Vec::new(), Vec::new(), Vec::new());
        for r in records {
            starts.push(bytes.len());
            encode_frame(r, &mut scratch, &mut bytes).unwrap_or_else(|e| panic!("{e}"));
        }
        (bytes, starts)
    }

    /// Issue 14: a corrupt stretch mid-file no longer ends the journal: the records after it
    /// are found again, and a replay starts from the last whole checkpoint.
    #[test]
    fn a_corrupt_stretch_is_skipped_and_the_last_whole_checkpoint_restores() {
        let (_, records) = drive_checkpointed(6, Some(3));
        let checkpoint = records
            .iter()
            .find(|r| matches!(r, Record::Checkpoint { .. }))
            .cloned()
            .unwrap_or_else(|| panic!("no checkpoint"));
        let later = match &checkpoint {
            Record::Checkpoint { state, .. } => Record::Checkpoint {
                decisions: 4,
                t_s: 15.0,
                state: state.clone(),
                store: Vec::new(),
            },
            _ => unreachable!(),
        };
        let tail = records[records.len() - 3..].to_vec();
        // Run start, checkpoints A and B, three records after them.
        let mut journal = vec![records[0].clone(), checkpoint.clone(), later.clone()];
        journal.extend(tail.clone());
        let (bytes, starts) = framed(&journal);
        let corrupt = |index: usize| {
            let mut b = bytes.clone();
            let at = starts[index] + 10;
            b[at] ^= 0xff;
            decode(&b)
        };
        let clean = decode(&bytes);
        assert_eq!((clean.records.len(), clean.gaps.len()), (6, 0));
        assert_eq!(clean.restorable(9, 3).1, journal);
        // B corrupt: A restores, and what follows B cannot follow A.
        let read = corrupt(2);
        assert_eq!(read.gaps, vec![2]);
        assert!(read.skipped_bytes > 0);
        assert_eq!(
            read.records.len(),
            5,
            "the records after the stretch are found"
        );
        assert_eq!(read.restorable(9, 3).1, journal[..2].to_vec());
        // A corrupt: B and its tail.
        let mut expected = vec![journal[0].clone(), later.clone()];
        expected.extend(tail.clone());
        assert_eq!(corrupt(1).restorable(9, 3).1, expected);
        // A record of the tail corrupt: A, B and the tail before it.
        assert_eq!(corrupt(4).restorable(9, 3).1, journal[..4].to_vec());
        // No checkpoint: from the start up to the stretch (as before).
        let (plain_bytes, plain_starts) = framed(&records[..1]);
        assert_eq!(decode(&plain_bytes).restorable(9, 3).1.len(), 1);
        let _ = plain_starts;
        // A torn tail is skipped without a gap.
        let torn = decode(&bytes[..bytes.len() - 3]);
        assert_eq!((torn.records.len(), torn.gaps.len()), (5, 0));
    }
}
