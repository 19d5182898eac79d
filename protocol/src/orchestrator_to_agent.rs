//! Messages from the orchestrator to one agent.

use bytemuck::{Pod, Zeroable};

use crate::channel::ChannelParams;
use crate::params::{PlannerParams, SensorModel};
use crate::{AGENT_SET_WORDS, Header, MAX_FIRES};

/// Longest policy name, in bytes, that a [`Setup`] carries ([`PolicyName`]).
pub const MAX_POLICY_NAME: usize = 32;

/// The name of a UAV's search policy on the wire: UTF-8, at most [`MAX_POLICY_NAME`] bytes,
/// padded with zero bytes. Which names exist is not the wire's business: the agent looks the
/// name up in its policy registry and refuses a setup whose policy it lacks, by name.
#[derive(Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
#[repr(C)]
pub struct PolicyName {
    bytes: [u8; MAX_POLICY_NAME],
}

/// Why a string cannot be a [`PolicyName`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PolicyNameError {
    /// Empty, longer than [`MAX_POLICY_NAME`] bytes, or holding a byte outside `a-z`, `0-9`
    /// and `-`.
    #[error(
        "policy name {0:?} is not 1 to {MAX_POLICY_NAME} characters of lower-case letters, digits and '-'"
    )]
    Invalid(String),
}

impl PolicyName {
    /// No name: every agent refuses it.
    pub const NONE: PolicyName = PolicyName {
        bytes: [0; MAX_POLICY_NAME],
    };

    /// The wire form of `name`: 1 to [`MAX_POLICY_NAME`] bytes of `a-z`, `0-9` and `-`.
    pub fn new(name: &str) -> Result<Self, PolicyNameError> {
        let fits = !name.is_empty()
            && name.len() <= MAX_POLICY_NAME
            && name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-');
        if !fits {
            return Err(PolicyNameError::Invalid(name.to_string()));
        }
        let mut bytes = [0; MAX_POLICY_NAME];
        bytes[..name.len()].copy_from_slice(name.as_bytes());
        Ok(Self { bytes })
    }

    /// The name, or `None` when the bytes received are not one [`PolicyName::new`] makes.
    pub fn as_str(&self) -> Option<&str> {
        let len = self
            .bytes
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(MAX_POLICY_NAME);
        let name = std::str::from_utf8(&self.bytes[..len]).ok()?;
        let padded = self.bytes[len..].iter().all(|&b| b == 0);
        (padded && PolicyName::new(name).is_ok()).then_some(name)
    }

    /// The name as received, lossily printable (for an error about a name that is not one).
    pub fn lossy(&self) -> String {
        String::from_utf8_lossy(&self.bytes)
            .trim_end_matches('\0')
            .to_string()
    }
}

impl std::fmt::Debug for PolicyName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PolicyName({:?})", self.lossy())
    }
}

/// Everything an agent needs to know about the experiment, sent once before the first run.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Setup {
    /// Message header.
    pub header: Header,
    /// This agent's UAV id, `0..agents`.
    pub uav_id: u32,
    /// Number of UAVs `M` in the experiment.
    pub agents: u32,
    /// Cells along x, `A`.
    pub grid_a: u32,
    /// Cells along y, `B`.
    pub grid_b: u32,
    /// Cell width `d_cell`, metres.
    pub cell_m: f64,
    /// The sensor and the belief thresholds (with a per-cell prior, `prior` is its mean).
    pub sensor: SensorModel,
    /// The policy's name, which the agent's registry must hold.
    pub policy: PolicyName,
    /// The plan's length, replanning and the particle swarm (planned policies).
    pub planner: PlannerParams,
    /// The radio link between UAVs.
    pub channel: ChannelParams,
    /// Loiter circle length `d_circle`, metres (the odds-time policies' cost of a loiter).
    pub circle_m: f64,
    /// Cells of the per-cell prior map sent before this setup in `PRIOR` commands (`A B`), or 0:
    /// every cell at `prior`, which with a map is the map's mean.
    pub prior_cells: u32,
    /// Runs of the experiment under way at once in this agent, `1..=MAX_IN_FLIGHT`: it holds
    /// one state of its UAV for each (see [`RunStart::slot`]).
    pub in_flight: u32,
}

/// Most runs one agent holds under way at once ([`Setup::in_flight`]).
pub const MAX_IN_FLIGHT: u32 = 256;

/// Values of a per-cell prior map one `PRIOR` command carries (4 KiB).
pub const PRIOR_CHUNK: usize = 512;

/// One piece of a per-cell prior map: `values[..len]` are the priors of cells `offset ..
/// offset + len` (linear index order). The pieces of a map come in order, before the `SETUP`
/// that announces it.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct PriorChunk {
    /// The linear index of the first cell.
    pub offset: u32,
    /// Valid entries of `values`, `1..=PRIOR_CHUNK`.
    pub len: u32,
    /// The priors.
    pub values: [f64; PRIOR_CHUNK],
}

impl PriorChunk {
    /// The valid values (none when `len` is out of range).
    #[inline]
    pub fn values(&self) -> &[f64] {
        self.values.get(..self.len as usize).unwrap_or(&[])
    }

    /// The chunks of `map`, in order.
    pub fn split(map: &[f64]) -> impl Iterator<Item = PriorChunk> + '_ {
        map.chunks(PRIOR_CHUNK).enumerate().map(|(k, part)| {
            let mut values = [0.0; PRIOR_CHUNK];
            values[..part.len()].copy_from_slice(part);
            PriorChunk {
                offset: (k * PRIOR_CHUNK) as u32,
                len: part.len() as u32,
                values,
            }
        })
    }
}

/// Starts run `header.run`: the agent resets its belief, its plans and its random streams.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct RunStart {
    /// Message header.
    pub header: Header,
    /// The run's seed, from which every random stream of the run derives.
    pub run_seed: u64,
    /// How many entries of `fires` are valid (only the psychic policy is told the fires).
    pub n_fires: u32,
    /// Which of the agent's [`Setup::in_flight`] slots holds the run (`0..in_flight`): a run
    /// start replaces the run its slot held, and the slot's journal is the run's.
    pub slot: u32,
    /// Linear indices of the fire cells (oracle, psychic only).
    pub fires: [u32; MAX_FIRES],
}

impl RunStart {
    /// The fire cells carried by this message.
    #[inline]
    pub fn fires(&self) -> &[u32] {
        &self.fires[..(self.n_fires as usize).min(MAX_FIRES)]
    }
}

/// The UAV has arrived at its waypoint `cell` at `t_s` and its sensor returned `sample` (or, at
/// `t = 0`, takes its first decision without a sample).
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Observation {
    /// Message header.
    pub header: Header,
    /// Simulation time of the arrival, seconds.
    pub t_s: f64,
    /// Linear index of the sampled cell (the UAV's waypoint).
    pub cell: u32,
    /// One of the [`sample`] codes.
    pub sample: u32,
}

/// Sample codes of [`Observation::sample`].
pub mod sample {
    /// No sample: the decision at `t = 0`, at the start cell.
    pub const NONE: u32 = 0;
    /// A negative sample.
    pub const NEGATIVE: u32 = 1;
    /// A positive sample.
    pub const POSITIVE: u32 = 2;
    /// No sample: a restarted UAV resumes at its last waypoint and goes on along its route.
    pub const RESUME: u32 = 3;
}

/// What a [`Command`] asks of an agent.
pub mod command {
    /// Configure the agent with the [`super::Control::setup`] published with the command. The
    /// agent replies `SETUP_OK`.
    pub const SETUP: u32 = 1;
    /// Begin the run of the [`super::Control::run_start`] published with the command. No reply.
    pub const RUN_START: u32 = 2;
    /// Decide: [`super::Command::observation`] is valid. The agent replies with its decision.
    pub const DECIDE: u32 = 3;
    /// Exit cleanly.
    pub const SHUTDOWN: u32 = 4;
    /// UAV [`super::Command::peer`] is lost: drop its plan, and its messages numbered
    /// [`super::Command::first_invalid_seq`] or above (sent in a decision the orchestrator never
    /// saw complete). No reply.
    pub const PEER_LOST: u32 = 5;
    /// UAV [`super::Command::peer`] is back (restarted): accept its plans again. No reply.
    pub const PEER_BACK: u32 = 6;
    /// A restarted agent takes up the run of the [`super::Control::run_start`] published with the
    /// command where it was: it replays its journal up to
    /// [`super::Command::completed_decisions`] decisions, asks the live UAVs in
    /// [`super::Control::alive`] for what it missed, and replies `RESUMED`.
    pub const RESUME: u32 = 7;
    /// The next piece of the prior map, the [`super::Control::prior`] published with the
    /// command (offset 0 starts a new map). The agent replies `PRIOR_OK`.
    pub const PRIOR: u32 = 8;
    /// With runs in flight, the UAV is lost in the command's run only: the agent drops its
    /// state of that run, as the run's process would be gone, and hears nothing more of it
    /// (peer packets, notices) until a `RESUME` of the run takes it up again from its journal.
    /// Its other runs in flight go on. The [`super::Control::run_start`] published with the
    /// command names the run's slot (`slot`, the rest zero): a process started after the UAV
    /// was lost in that run (its old process died while it held several runs) holds nothing of
    /// the run and only keeps it as forgotten there. No reply.
    pub const FORGET: u32 = 9;
}

/// Whether UAV `uav` is in the bit set `set` (see [`Control::alive`]).
#[inline]
pub fn set_contains(set: &[u64; AGENT_SET_WORDS], uav: u32) -> bool {
    let i = uav as usize;
    i < AGENT_SET_WORDS * 64 && set[i / 64] & (1 << (i % 64)) != 0
}

/// Adds UAV `uav` to the bit set `set` (ids beyond [`crate::MAX_AGENTS`] are ignored).
#[inline]
pub fn set_insert(set: &mut [u64; AGENT_SET_WORDS], uav: u32) {
    let i = uav as usize;
    if i < AGENT_SET_WORDS * 64 {
        set[i / 64] |= 1 << (i % 64);
    }
}

/// The payload of an agent's command topic: small, so that a `DECIDE` moves only what it
/// carries; `kind` says which part is valid. The large parts of `SETUP`, `RUN_START` and `RESUME`
/// travel as a [`Control`] on the UAV's control topic, published just before the command.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Command {
    /// Message header (sender = the orchestrator).
    pub header: Header,
    /// One of the [`command`] codes.
    pub kind: u32,
    /// With `PEER_LOST` and `PEER_BACK`: the UAV concerned.
    pub peer: u32,
    /// With `PEER_BACK`: the incarnation of the process that takes the UAV's run up again (its
    /// headers' [`Header::incarnation`]). Messages of the UAV numbered from its loss's
    /// `first_invalid_seq` on that an earlier process sent, sent in a decision that never
    /// completed and brought back by a replay, are ignored.
    pub peer_incarnation: u32,
    /// Zero: keeps the message free of padding bytes.
    pub reserved: u32,
    /// With `PEER_LOST`: the first sequence number of the lost UAV that the orchestrator did not
    /// see acknowledged (its messages from there on no longer count; `u64::MAX`: all count).
    pub first_invalid_seq: u64,
    /// With `RESUME`: decisions of the run the orchestrator saw the UAV complete.
    pub completed_decisions: u64,
    /// With `DECIDE`: how many peer messages of this run the channel delivered to the agent since
    /// its last decision. The agent checks that it drained exactly these, so nothing is lost
    /// silently.
    pub expected_messages: u64,
    /// With `DECIDE`: messages (of any sender) made before this time, seconds, will never be
    /// asked for again by a catch-up or a rebuild: the agent may forget them (`0` or less:
    /// keep all).
    /// See [`checkpoint_every`].
    pub keep_from_t_s: f64,
    /// With `DECIDE`.
    pub observation: Observation,
}

/// After how many completed decisions of a run an agent of an `agents`-UAV experiment
/// checkpoints its state into its journal (after decision `n` when `n` is a multiple of this),
/// so that its journal and what it keeps for others are bounded by the grid and `M`, not by the
/// length of the run. Both sides compute it: the orchestrator places the
/// [`Command::keep_from_t_s`] mark by it.
///
/// Each agent keeps the messages of every sender back to the older of the two last checkpoints
/// of the slowest UAV, about `2 * checkpoint_every * 2 * M` messages, so the interval shrinks
/// as `M` grows (4096 / M decisions, at least 16): some 16 000 messages each whatever `M`.
pub fn checkpoint_every(agents: u32) -> u64 {
    (4096 / u64::from(agents.max(1))).max(16)
}

impl Command {
    /// A command of `kind` with every part zeroed.
    pub fn new(header: Header, kind: u32) -> Self {
        Self {
            header,
            kind,
            peer: 0,
            peer_incarnation: 0,
            reserved: 0,
            first_invalid_seq: u64::MAX,
            completed_decisions: 0,
            expected_messages: 0,
            keep_from_t_s: 0.0,
            observation: Observation {
                header,
                t_s: 0.0,
                cell: 0,
                sample: sample::NONE,
            },
        }
    }
}

/// Most notices of a run a `RESUME` carries (see [`Notice`]).
pub const MAX_NOTICES: usize = 64;

/// Kinds of a [`Notice`].
pub mod notice {
    /// A UAV was lost.
    pub const LOST: u32 = 1;
    /// A lost UAV is back.
    pub const BACK: u32 = 2;
}

/// A loss or a return of a UAV the orchestrator told the live UAVs during the run, at `t_s` of
/// simulation time: with `RESUME`, so that a UAV whose journal is gone can place them among
/// its own decisions when it rebuilds its run.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Notice {
    /// When, seconds.
    pub t_s: f64,
    /// With [`notice::LOST`]: the first of its sequence numbers that no longer counts.
    pub first_invalid_seq: u64,
    /// The UAV.
    pub uav: u32,
    /// [`notice::LOST`] or [`notice::BACK`].
    pub kind: u32,
    /// With [`notice::BACK`]: the incarnation of the process that took the run up (see
    /// [`Command::peer_incarnation`]).
    pub incarnation: u32,
    /// Zero: keeps the message free of padding bytes.
    pub reserved: u32,
}

impl Notice {
    const EMPTY: Notice = Notice {
        t_s: 0.0,
        first_invalid_seq: 0,
        uav: 0,
        kind: 0,
        incarnation: 0,
        reserved: 0,
    };
}

/// What `SETUP`, `RUN_START`, `RESUME` and `PRIOR` carry, on the UAV's control topic. Its header is that of
/// the command it belongs to, so the agent takes exactly the one its command names.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Control {
    /// The header of the command this belongs to.
    pub header: Header,
    /// With `SETUP`.
    pub setup: Setup,
    /// With `RUN_START` and `RESUME`; with `FORGET`, only its `slot`.
    pub run_start: RunStart,
    /// With `RESUME`: the UAVs alive now, a bit set over UAV ids.
    pub alive: [u64; AGENT_SET_WORDS],
    /// With `RESUME`: how many of `notices` are valid; `u32::MAX` when the run had more than
    /// [`MAX_NOTICES`] (then none is sent).
    pub n_notices: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// With `RESUME`: the run's notices so far, in the order they were told.
    pub notices: [Notice; MAX_NOTICES],
    /// With `PRIOR`.
    pub prior: PriorChunk,
}

impl Control {
    /// The valid notices (`None` when the run had more than [`MAX_NOTICES`]).
    #[inline]
    pub fn notices(&self) -> Option<&[Notice]> {
        self.notices.get(..self.n_notices as usize)
    }

    /// The control part of the command with `header`, every field zeroed.
    pub fn new(header: Header) -> Self {
        Self {
            header,
            setup: Setup::zeroed(),
            run_start: RunStart {
                header,
                run_seed: 0,
                n_fires: 0,
                slot: 0,
                fires: [0; MAX_FIRES],
            },
            alive: [0; AGENT_SET_WORDS],
            n_notices: 0,
            reserved: 0,
            notices: [Notice::EMPTY; MAX_NOTICES],
            prior: PriorChunk {
                offset: 0,
                len: 0,
                values: [0.0; PRIOR_CHUNK],
            },
        }
    }
}

impl Setup {
    /// A setup with every field zero (not valid until filled in).
    pub fn zeroed() -> Self {
        Zeroable::zeroed()
    }
}

#[cfg(test)]
mod policy_name_tests {
    use super::*;

    #[test]
    fn a_name_round_trips_and_a_bad_one_is_refused() {
        let name = PolicyName::new("odds-time-pair").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(name.as_str(), Some("odds-time-pair"));
        let longest = "a".repeat(MAX_POLICY_NAME);
        assert_eq!(
            PolicyName::new(&longest)
                .unwrap_or_else(|e| panic!("{e}"))
                .as_str(),
            Some(&*longest)
        );
        for bad in [
            "",
            "Greedy",
            "greedy fee",
            "é",
            &"a".repeat(MAX_POLICY_NAME + 1),
        ] {
            assert!(PolicyName::new(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn wire_bytes_that_no_name_makes_are_not_a_name() {
        assert_eq!(PolicyName::NONE.as_str(), None);
        let mut bytes: [u8; MAX_POLICY_NAME] =
            bytemuck::cast(PolicyName::new("greedy").unwrap_or_else(|e| panic!("{e}")));
        bytes[10] = b'x'; // a byte after the padding began
        let gapped: PolicyName = bytemuck::cast(bytes);
        assert_eq!(gapped.as_str(), None);
        bytes[10] = 0;
        bytes[0] = b'G';
        assert_eq!(bytemuck::cast::<_, PolicyName>(bytes).as_str(), None);
        assert_eq!(bytemuck::cast::<_, PolicyName>(bytes).lossy(), "Greedy");
    }
}
