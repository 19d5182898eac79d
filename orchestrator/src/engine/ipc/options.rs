//! How the multi-process engine starts agents, its options and its errors.

use std::path::PathBuf;
use std::time::Duration;

use arson_protocol::transport::TransportError;

use crate::ipc_limits::SLOTS;

/// How to start an agent process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AgentCommand {
    /// The program.
    pub program: PathBuf,
    /// Arguments before the agent's own (e.g. `agent` when `arson` itself serves as the agent).
    pub leading_args: Vec<String>,
}

impl AgentCommand {
    /// `--agent-bin` if given, else `$ARSON_AGENT_BIN`, else `arson-agent` beside this
    /// executable, else this executable's hidden `agent` subcommand (the same agent code).
    pub fn resolve(flag: Option<PathBuf>) -> Self {
        let explicit = flag.or_else(|| std::env::var_os("ARSON_AGENT_BIN").map(PathBuf::from));
        if let Some(program) = explicit {
            return Self {
                program,
                leading_args: Vec::new(),
            };
        }
        let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("arson"));
        let beside = exe.with_file_name(format!("arson-agent{}", std::env::consts::EXE_SUFFIX));
        if beside.is_file() {
            return Self {
                program: beside,
                leading_args: Vec::new(),
            };
        }
        Self {
            program: exe,
            leading_args: vec!["agent".to_string()],
        }
    }
}

/// Options of the multi-process engine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcOptions {
    /// How to start agents.
    pub agent: AgentCommand,
    /// The experiment name to use instead of a free slot.
    pub experiment: Option<String>,
    /// Longest wait for any one reply of an agent.
    pub timeout: Duration,
    /// How long the orchestrator polls for a reply before it sleeps on the event.
    pub orchestrator_spin: Duration,
    /// How long an agent polls for its next command before it sleeps (0 unless M = 1).
    pub agent_spin: Duration,
    /// Whether the UAV likely to decide next is woken while the current decision runs (M > 1),
    /// and how long it then polls for its command, yielding the processor.
    pub prewake: Option<Duration>,
    /// Folder for the agents' run journals, kept afterwards; without it a temporary folder is
    /// used and removed at the end.
    pub journal_dir: Option<PathBuf>,
}

impl IpcOptions {
    /// Defaults for `agents` UAVs: 30 s timeout, a 50 µs orchestrator spin, and an agent spin of
    /// 50 µs only when there is one agent (otherwise a spinning agent would take a core from the
    /// one that works); with more, the UAV likely to decide next is woken ahead and polls for up
    /// to 200 µs, yielding (so it is awake when its command comes, and gives way to the one that
    /// works).
    pub fn new(agent: AgentCommand, agents: u32) -> Self {
        Self {
            agent,
            experiment: None,
            timeout: Duration::from_secs(30),
            orchestrator_spin: Duration::from_micros(50),
            agent_spin: Duration::from_micros(if agents == 1 { 50 } else { 0 }),
            prewake: (agents > 1).then_some(Duration::from_micros(200)),
            journal_dir: None,
        }
    }
}

/// What went wrong in the multi-process engine.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// iceoryx2 failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Every experiment slot is taken by a running experiment.
    #[error("all {SLOTS} experiment slots are in use by running experiments")]
    NoFreeSlot,
    /// The requested experiment name is in use by a running experiment.
    #[error("experiment name {0:?} is in use by a running experiment")]
    NameInUse(String),
    /// The lock folder could not be used.
    #[error("cannot use lock file {path}: {message}")]
    Lock {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// An agent process could not be started.
    #[error("cannot start agent process {program} for UAV {uav}: {message}")]
    Spawn {
        /// The UAV.
        uav: u32,
        /// The program.
        program: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// The journal folder could not be used.
    #[error("cannot use journal folder {path}: {message}")]
    Journal {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// An agent process ended by itself, with an error, after it was configured (a fault of the
    /// agent or the machine, not a lost UAV; its message is on standard error).
    #[error("the agent process of UAV {uav} failed ({status}); see its error above")]
    AgentFailed {
        /// The UAV.
        uav: u32,
        /// How it ended.
        status: String,
    },
    /// An agent did not answer in time.
    #[error("UAV {uav} did not answer within {timeout:?} {during}")]
    Timeout {
        /// The UAV.
        uav: u32,
        /// The bound.
        timeout: Duration,
        /// What the engine was waiting for.
        during: String,
    },
    /// An agent refused a command.
    #[error("UAV {uav} refused a command: error code {code} (detail {detail})")]
    Refused {
        /// The UAV.
        uav: u32,
        /// One of `agent_to_orchestrator::error`.
        code: u32,
        /// Detail.
        detail: u32,
    },
    /// An agent answered out of protocol.
    #[error("UAV {uav} broke the protocol: {message}")]
    Protocol {
        /// The UAV.
        uav: u32,
        /// What was wrong.
        message: String,
    },
    /// A check of the event loop failed.
    #[error(transparent)]
    Loop(#[from] crate::engine::LoopError),
    /// The experiment was interrupted (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}
