//! The events of a run as `arson run --trace` writes them, one JSON object a line: the event
//! loop's own view (identical under both engines).

use arson_protocol::orchestrator_to_agent::sample;

use arson_agents::{Grid, Outbox};

use crate::output::{Ab, SensorOptions};

/// What happened in a run, one JSON line each in `arson run --trace` (cells `{"a", "b"}`,
/// 1-based; docs/OUTPUTS.md).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum TraceEvent {
    /// The build of the program that wrote the trace: the first line `arson run --trace` writes
    /// (the engines never emit it; traces written before it existed start with `start`).
    Build {
        /// arson's version.
        version: String,
        /// The git commit the binary was built from.
        git_commit: String,
        /// Whether tracked files differed from that commit.
        git_dirty: bool,
    },
    /// A run begins.
    Start {
        /// The run.
        run: u64,
        /// Its seed.
        #[serde(alias = "seed")]
        run_seed: u64,
        /// The fire cells.
        fires: Vec<Ab>,
        /// The grid's size: `a` columns, `b` rows.
        grid: Ab,
        /// Number of UAVs.
        agents: u32,
        /// The sensor model (with a prior map, `prior` is the map's mean).
        sensor: SensorOptions,
        /// The per-cell prior by linear index (`(b - 1) A + (a - 1)`), with `--prior-map`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        prior_map: Option<Vec<f64>>,
    },
    /// A UAV decided (at `t = 0`, or at an arrival after its sample).
    Decision {
        /// The run.
        run: u64,
        /// Simulation time, seconds.
        t_s: f64,
        /// The UAV.
        uav: u32,
        /// Its waypoint.
        cell: Ab,
        /// Its sample there (none at `t = 0`).
        sample: Option<bool>,
        /// Its posterior of that cell after the decision's updates.
        posterior: Option<f64>,
        /// The waypoint it flies to next.
        next: Ab,
        /// Cells it confirmed in this decision.
        confirmed: Vec<Ab>,
        /// A digest of its whole belief after the decision (equal digests: equal evidence).
        belief_digest: u64,
    },
    /// A UAV shared what it decided: its evidence or its plan, put on its way to the other UAVs
    /// as the channel judged it (only in traces; nothing else records single messages).
    Message {
        /// The run.
        run: u64,
        /// When the sender made it (its decision), seconds.
        t_s: f64,
        /// The sender.
        uav: u32,
        /// `evidence` or `plan`.
        kind: MessageKind,
        /// The sampled cell, for evidence.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        cell: Option<Ab>,
        /// The sample, for evidence.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        positive: Option<bool>,
        /// When it left the sender's queue, seconds (none: the queue was full, it never left).
        sent_s: Option<f64>,
        /// The UAVs it is on its way to, in id order.
        to: Vec<u32>,
        /// When it reaches each of `to`, seconds; empty when every one is due at `sent_s`.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        due_s: Vec<f64>,
        /// The UAVs the channel dropped it for (loss, range), in id order.
        dropped: Vec<u32>,
    },
    /// A UAV was lost.
    Lost {
        /// The run.
        run: u64,
        /// Simulation time, seconds.
        t_s: f64,
        /// The UAV.
        uav: u32,
    },
    /// A lost UAV was started again.
    Restarted {
        /// The run.
        run: u64,
        /// Simulation time, seconds.
        t_s: f64,
        /// The UAV.
        uav: u32,
    },
    /// A run ended.
    End {
        /// The run.
        run: u64,
        /// Whether every fire was found.
        found: bool,
        /// Whether it was censored.
        censored: bool,
        /// Its search time, seconds.
        search_time_s: f64,
        /// False confirmations.
        errors: u32,
    },
}

/// What a traced message carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MessageKind {
    /// One sample: the cell and whether it was positive.
    Evidence,
    /// The sender's planned waypoints.
    Plan,
}

impl TraceEvent {
    /// The event of `uav`'s decision just taken at `t_s` in run `run`, at `cell` (0-based index of
    /// `grid`), after a sample coded as in [`sample`], with what the decision produced.
    pub fn decision(
        run: u32,
        grid: &Grid,
        uav: usize,
        cell: u32,
        t_s: f64,
        sample_code: u32,
        out: &Outbox,
    ) -> TraceEvent {
        TraceEvent::Decision {
            run: u64::from(run),
            t_s,
            uav: uav as u32,
            cell: grid.one_based(cell).into(),
            sample: match sample_code {
                sample::POSITIVE => Some(true),
                sample::NEGATIVE => Some(false),
                _ => None,
            },
            belief_digest: out.belief_digest,
            posterior: out.posterior,
            next: grid.one_based(out.next_cell()).into(),
            confirmed: out
                .confirmations
                .iter()
                .map(|c| grid.one_based(c.cell).into())
                .collect(),
        }
    }
}
