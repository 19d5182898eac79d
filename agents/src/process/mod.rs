//! An agent as an OS process: one UAV's [`Agent`] state machine behind its iceoryx2 ports.
//!
//! The loop waits (blocking, no CPU) for a command from the orchestrator, with a short deadline so
//! it notices when the orchestrator is gone; on `DECIDE` it drains the peer topic into the state
//! machine, decides, publishes its packet for the other UAVs and replies. It answers every
//! command queued before it wakes the orchestrator, once. It exits on `SHUTDOWN`, or by itself
//! when its parent (the orchestrator) has died.
//!
//! With runs in flight the process holds one [`Agent`](crate::agent::Agent) per slot
//! (`host.rs`), and routes each command, packet and catch-up request to the slot of its run
//! (`runs.rs`).
//!
//! Every input of the state machine goes to the run's [`Journal`] before it acts. A restarted
//! process (`RESUME`) replays its journal up to the decisions the orchestrator saw complete, then
//! asks the live UAVs over request-response for the messages it missed while down. Peer messages
//! the state machine refuses are counted per kind, logged once per kind, and reported with the
//! next decision.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use arson_protocol::agent_to_orchestrator::reply;
use arson_protocol::link::AgentLink;
use arson_protocol::orchestrator_to_agent::{Command, command};
use arson_protocol::secret::Secret;
use arson_protocol::transport::{AgentPorts, Experiment, TransportError};
use arson_protocol::zenoh_link::{Endpoint, ZenohAgent};

mod host;
mod resume;
mod runs;
mod store;

use crate::journal::JournalError;
use runs::Process;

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
/// `orphaned` runs). Every command already queued is answered before the orchestrator is woken,
/// once: with runs in flight, a batch of decisions costs one wake-up each way.
fn serve_on(
    link: &impl AgentLink,
    args: &AgentArgs,
    orchestrator_alive: impl Fn() -> bool,
    orphaned: impl FnOnce(),
) -> Result<Exit, ProcessError> {
    let ports = link;
    let mut process = Process::new(args);
    process.reply(ports, reply::READY)?;
    ports.wake_orchestrator()?;
    let waits = Waits {
        spin: Duration::from_micros(args.spin_us),
        warm: Duration::from_micros(args.warm_us),
    };
    loop {
        let mut next = next_command(ports, &mut process, waits, &orchestrator_alive)?;
        if next.is_none() {
            orphaned();
            return Ok(Exit::OrchestratorGone);
        }
        while let Some(cmd) = next {
            if cmd.kind == command::SHUTDOWN {
                process.wake_if_replied(ports)?;
                return Ok(Exit::Shutdown);
            }
            process.handle(ports, &cmd)?;
            next = ports.try_command()?;
        }
        process.wake_if_replied(ports)?;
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
    process: &mut Process,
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
        process.drain(ports)?;
        process.flush_journals()?;
        ports.serve_catchups(|request, chunk| process.answer(request, chunk))?;
        if !orchestrator_alive() {
            return Ok(None);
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
