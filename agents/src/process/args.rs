//! How an agent process is started (its arguments), why it stops with an error, and the bounds
//! of its waits and of what it holds.

use std::path::PathBuf;
use std::time::Duration;

use arson_transport::ipc::TransportError;

use crate::journal::JournalError;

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
    /// Which start of this UAV's agent this process is (0 for the first; the orchestrator
    /// counts them): every reply carries it, and the orchestrator refuses replies of any other.
    #[arg(long, default_value_t = 0)]
    pub incarnation: u32,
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
    #[error("--connect {0:?}: allowed: {allowed}", allowed = arson_transport::zenoh_link::ENDPOINT_ALLOWED)]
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

pub(super) fn parse_connect_timeout(text: &str) -> Result<f64, String> {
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

pub use crate::EXIT_ORCHESTRATOR_GONE;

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
