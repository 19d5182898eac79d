//! An agent as an OS process: one UAV's [`Agent`] state machine behind its iceoryx2 ports.
//!
//! The loop waits (blocking, no CPU) for a command from the orchestrator, with a short deadline so
//! it notices when the orchestrator is gone; on `DECIDE` it drains the peer topic into the state
//! machine, decides, publishes its packet for the other UAVs and replies. It exits on `SHUTDOWN`,
//! or by itself when its parent (the orchestrator) has died.

use std::time::{Duration, Instant};

use arson_protocol::agent_to_agent::PeerPacket;
use arson_protocol::agent_to_orchestrator::{MAX_CONFIRMATIONS_PER_REPLY, Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{Command, command};
use arson_protocol::transport::{AgentPorts, Experiment, TransportError};
use arson_protocol::{Header, PROTOCOL_VERSION};

use crate::agent::{Agent, AgentConfig};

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
}

/// Why an agent process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
}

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
    };
    ports.send_reply(&Reply::new(host.header(), reply::READY))?;
    let spin = Duration::from_micros(args.spin_us);
    loop {
        let cmd = match next_command(&ports, spin, args.orchestrator_pid)? {
            Some(cmd) => cmd,
            None => return Ok(Exit::OrchestratorGone),
        };
        if cmd.kind == command::SHUTDOWN {
            return Ok(Exit::Shutdown);
        }
        host.handle(&ports, &cmd)?;
    }
}

/// Polls for `spin`, then sleeps on the event in [`LIVENESS_PERIOD`] steps; `None` once the
/// orchestrator is gone.
fn next_command(
    ports: &AgentPorts,
    spin: Duration,
    orchestrator: u32,
) -> Result<Option<Command>, TransportError> {
    let start = Instant::now();
    loop {
        if let Some(cmd) = ports.try_command()? {
            return Ok(Some(cmd));
        }
        if start.elapsed() >= spin {
            break;
        }
        std::hint::spin_loop();
    }
    loop {
        ports.wait(LIVENESS_PERIOD)?;
        if let Some(cmd) = ports.try_command()? {
            return Ok(Some(cmd));
        }
        if !orchestrator_alive(orchestrator) {
            return Ok(None);
        }
    }
}

struct Host {
    uav: u32,
    agent: Option<Agent>,
    seq: u64,
    run: Option<u32>,
}

impl Host {
    fn header(&mut self) -> Header {
        let experiment = self.agent.as_ref().map_or(0, |a| a.config().experiment_id);
        let h = Header::new(self.uav, experiment, self.run.unwrap_or(0), self.seq);
        self.seq += 1;
        h
    }

    fn refuse(&mut self, ports: &AgentPorts, code: u32, detail: u64) -> Result<(), TransportError> {
        let mut r = Reply::new(self.header(), reply::ERROR);
        r.error = code;
        r.detail = detail.min(u64::from(u32::MAX)) as u32;
        ports.send_reply(&r)
    }

    fn handle(&mut self, ports: &AgentPorts, cmd: &Command) -> Result<(), TransportError> {
        if cmd.header.version != PROTOCOL_VERSION {
            tracing::error!(
                uav = self.uav,
                version = cmd.header.version,
                "command of another protocol version"
            );
            return self.refuse(ports, error::VERSION, u64::from(cmd.header.version));
        }
        match cmd.kind {
            command::SETUP => match AgentConfig::from_setup(&cmd.setup) {
                Ok(config) if config.uav_id == self.uav => {
                    self.agent = Some(Agent::new(config));
                    let r = Reply::new(self.header(), reply::SETUP_OK);
                    ports.send_reply(&r)
                }
                Ok(_) => self.refuse(ports, error::BAD_SETUP, 0),
                Err(e) => {
                    tracing::error!(uav = self.uav, "setup refused: {e}");
                    self.refuse(ports, error::BAD_SETUP, 0)
                }
            },
            command::RUN_START => {
                let Some(agent) = &mut self.agent else {
                    return self.refuse(ports, error::OUT_OF_ORDER, 0);
                };
                agent.begin_run(&cmd.run_start);
                self.run = Some(cmd.run_start.header.run);
                Ok(())
            }
            command::DECIDE => self.decide(ports, cmd),
            other => self.refuse(ports, error::UNKNOWN_COMMAND, u64::from(other)),
        }
    }

    fn decide(&mut self, ports: &AgentPorts, cmd: &Command) -> Result<(), TransportError> {
        let (Some(agent), Some(run)) = (&mut self.agent, self.run) else {
            return self.refuse(ports, error::OUT_OF_ORDER, 0);
        };
        // Everything the other UAVs published before this command is in the queue: drain it.
        let mut drained = 0u64;
        while let Some(packet) = ports.try_peer()? {
            let sender = packet.plan.header.sender;
            if sender == self.uav {
                continue;
            }
            if packet.plan.header.run != run {
                // Left from the previous run: published after this agent's last decision there.
                continue;
            }
            for msg in packet.messages() {
                drained += 1;
                if let Err(e) = agent.deliver(msg) {
                    tracing::warn!(uav = self.uav, "peer message refused: {e}");
                }
            }
        }
        if drained != cmd.expected_messages {
            tracing::error!(
                uav = self.uav,
                drained,
                expected = cmd.expected_messages,
                "peer messages lost"
            );
            return self.refuse(ports, error::LOST_MESSAGES, drained);
        }
        let outbox = match agent.decide(&cmd.observation) {
            Ok(o) => o,
            Err(e) => {
                tracing::error!(uav = self.uav, "observation refused: {e}");
                return self.refuse(ports, error::BAD_OBSERVATION, 0);
            }
        };
        let packet = PeerPacket::new(outbox.evidence, outbox.plan);
        ports.publish(&packet)?;
        let next_cell = outbox.next_cell();
        let outbox_posterior = outbox.posterior;
        let t_s = cmd.observation.t_s;
        let cells: Vec<u32> = outbox.confirmations.iter().map(|c| c.cell).collect();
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
            r.posterior = outbox_posterior.unwrap_or(f64::NAN);
            ports.send_reply(&r)?;
            if r.more == 0 {
                return Ok(());
            }
        }
    }
}

/// The body of an agent binary: runs [`serve`] and maps its end to an exit code (0 on shutdown,
/// 3 when the orchestrator vanished, 1 on error).
pub fn main(args: &AgentArgs) -> std::process::ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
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
