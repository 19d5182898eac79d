//! An agent as an OS process: one UAV's [`Agent`](crate::agent::Agent) state machine behind its iceoryx2 ports.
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
//! Every input of the state machine goes to the run's [`Journal`](crate::journal::Journal) before it acts. A restarted
//! process (`RESUME`) replays its journal up to the decisions the orchestrator saw complete, then
//! asks the live UAVs over request-response for the messages it missed while down. Peer messages
//! the state machine refuses are counted per kind, logged once per kind, and reported with the
//! next decision.

use std::time::{Duration, Instant};

use arson_protocol::agent_to_orchestrator::reply;
use arson_protocol::orchestrator_to_agent::{Command, command};
use arson_transport::ipc::{AgentPorts, Experiment, TransportError};
use arson_transport::link::AgentLink;
use arson_transport::secret::Secret;
use arson_transport::zenoh_link::{Endpoint, ZenohAgent};

mod args;
pub mod entry;
mod host;
mod resume;
mod runs;
mod store;

pub use args::{
    AgentArgs, CATCHUP_TIMEOUT, CONNECT_BOUND, EXIT_ORCHESTRATOR_GONE, LIVENESS_PERIOD, MAX_HELD,
    MAX_PRIOR_CELLS, ORPHAN_CLEANUP_BOUND, ProcessError,
};
use runs::Process;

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
        if !arson_transport::services::is_valid_experiment_name(&args.experiment) {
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
    std::process::ExitCode::from(exit_code(args))
}

/// [`main`]'s exit code as a number (for an agent hosted by another runtime, ARSOn's Python
/// package, which exits with it).
pub fn exit_code(args: &AgentArgs) -> u8 {
    arson_transport::ipc::quiet_logs();
    match serve(args) {
        Ok(Exit::Shutdown) => 0,
        Ok(Exit::OrchestratorGone) => {
            tracing::warn!(uav = args.uav_id, "orchestrator gone: exiting");
            EXIT_ORCHESTRATOR_GONE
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
            if refused { 2 } else { 1 }
        }
    }
}
