//! How the multi-process engine starts agents, its options and its errors.

use std::path::PathBuf;
use std::time::Duration;

use arson_transport::ipc::TransportError;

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
    /// `--agent-bin` if given, else `$ARSON_AGENT_BIN`, else `NAME-agent` beside this
    /// executable `NAME` (`arson-agent` beside `arson`, `arson-example-agent` beside
    /// `arson-example`), else this executable's hidden `agent` subcommand (the same agent code
    /// and policies).
    pub fn resolve(flag: Option<PathBuf>) -> Self {
        let explicit = flag.or_else(|| std::env::var_os("ARSON_AGENT_BIN").map(PathBuf::from));
        if let Some(program) = explicit {
            return Self {
                program,
                leading_args: Vec::new(),
            };
        }
        let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("arson"));
        let stem = exe
            .file_stem()
            .map_or_else(|| "arson".into(), |s| s.to_string_lossy().into_owned());
        let beside = exe.with_file_name(format!("{stem}-agent{}", std::env::consts::EXE_SUFFIX));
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

/// How the agent processes come to be.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Launch {
    /// The fleet starts each as its child on this host (the default).
    #[default]
    Spawn,
    /// The fleet starts each through `sh -c TEMPLATE`, with `{uav}` replaced by the UAV id and
    /// `{args}` by the agent's arguments, shell-quoted (`ssh host{uav} arson-agent {args}`,
    /// `ip netns exec ns{uav} arson-agent {args}`). Zenoh only.
    Template(String),
    /// Someone starts each by hand (`arson-agent --connect ENDPOINT --experiment NAME --uav
    /// ID`); the fleet waits at most this long for all of them. Such agents cannot be started
    /// again by the fleet (no restarts); a scheduled loss shuts one down. Zenoh only.
    Hand {
        /// The bound on the wait for every agent's first message.
        wait: Duration,
    },
}

impl Launch {
    /// `{args}` of the template: each argument in single quotes (a quote inside written as
    /// `'\''`), so that one more shell (`ssh`'s on the remote host) reads them back unchanged.
    pub fn shell_quote(args: &[String]) -> String {
        args.iter()
            .map(|a| format!("'{}'", a.replace('\'', "'\\''")))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The shell command that starts UAV `uav` with `args` under [`Launch::Template`].
    pub fn command_line(template: &str, uav: u32, args: &[String]) -> String {
        template
            .replace("{uav}", &uav.to_string())
            .replace("{args}", &Self::shell_quote(args))
    }
}

/// Options of the multi-process engine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcOptions {
    /// How to start agents.
    pub agent: AgentCommand,
    /// Who starts them: the fleet, a command template, or a human (Zenoh only for the last two).
    pub launch: Launch,
    /// The experiment name to use instead of a free slot.
    pub experiment: Option<String>,
    /// Longest wait for any one reply of an agent.
    pub timeout: Duration,
    /// How long the orchestrator polls for a reply before it sleeps on the event.
    pub orchestrator_spin: Duration,
    /// How long an agent polls for its next command before it sleeps (0 unless each process
    /// has a core of its own).
    pub agent_spin: Duration,
    /// Whether the UAV likely to decide next is woken while the current decision runs, and how
    /// long it then polls for its command, yielding the processor (none by default).
    pub prewake: Option<Duration>,
    /// Folder for the agents' run journals, kept afterwards; without it a temporary folder is
    /// used and removed at the end.
    pub journal_dir: Option<PathBuf>,
    /// Zenoh instead of iceoryx2 (issue 16): the endpoint the orchestrator listens on, which
    /// the agents are told to connect to (`tcp/HOST:PORT`).
    pub zenoh_listen: Option<String>,
    /// Zenoh only: the experiment's secret (its TLS authority). Without it the fleet makes a
    /// new one and hands it to the agents it starts (on their standard input); agents started
    /// by hand need it given here and to each of them as a key file.
    pub zenoh_secret: Option<arson_transport::secret::Secret>,
}

impl IpcOptions {
    /// Defaults for `agents` UAVs on this machine: [`IpcOptions::for_machine`] with the
    /// processors this process may use and the wake-up cost measured here
    /// ([`super::wake::wake_up_cost`], once per process).
    pub fn new(agent: AgentCommand, agents: u32) -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Self::for_machine(agent, agents, cores, super::wake::wake_up_cost())
    }

    /// Defaults for `agents` UAVs on `cores` processors where waking a process asleep on an
    /// idle core takes `wake_up`: a 30 s timeout, and the wake-up strategy per role:
    /// - the orchestrator, which every hand-over goes through, polls [`SPIN_PER_WAKE_UP`]
    ///   wake-ups (within [`SPIN_RANGE_US`]) for a reply before it sleeps, so a reply that comes
    ///   sooner costs it no wake-up and one that comes later pays at most the spin on top;
    /// - with a core for every process (`cores > agents`) every agent polls as long for its next
    ///   command; otherwise agents sleep between their commands (an idle agent uses no processor
    ///   time, and a core shared by a polling agent is a core taken from the one that decides);
    /// - nobody is woken ahead (`prewake`: none).
    ///
    /// Chosen by measurement on the project's machine (2-vCPU AMD EPYC, 2026-12-23;
    /// `cargo bench -p arson-orchestrator --bench ipc`, part 5, and whole experiments; see
    /// docs/PERFORMANCE.md): with fewer cores than processes, the orchestrator polling and
    /// nobody woken ahead was the fastest at M = 4 and as fast as the best at M = 16 with one
    /// run in flight, and within the noise of the rest with 32 in flight. The spins are
    /// multiples of the wake-up cost, so that another machine scales them by its own.
    pub fn for_machine(agent: AgentCommand, agents: u32, cores: usize, wake_up: Duration) -> Self {
        let us = (wake_up.as_secs_f64() * 1e6 * f64::from(SPIN_PER_WAKE_UP)).round() as u64;
        let spin = Duration::from_micros(us.clamp(SPIN_RANGE_US[0], SPIN_RANGE_US[1]));
        let agent_spin = if cores > agents as usize {
            spin
        } else {
            Duration::ZERO
        };
        Self {
            agent,
            launch: Launch::Spawn,
            experiment: None,
            timeout: Duration::from_secs(30),
            orchestrator_spin: spin,
            agent_spin,
            prewake: None,
            journal_dir: None,
            zenoh_listen: None,
            zenoh_secret: None,
        }
    }
}

/// How many wake-ups long a process polls before it sleeps.
pub const SPIN_PER_WAKE_UP: u32 = 2;
/// The least and most such a spin lasts, microseconds.
pub const SPIN_RANGE_US: [u64; 2] = [10, 400];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn template_arguments_survive_one_more_shell() {
        let args = vec![
            "--journal-dir".to_string(),
            "/tmp/it's here".to_string(),
            "a b".to_string(),
        ];
        let line = Launch::command_line("echo {uav} {args}", 3, &args);
        assert_eq!(line, "echo 3 '--journal-dir' '/tmp/it'\\''s here' 'a b'");
        // What the shell gives the program is the arguments unchanged.
        let out = std::process::Command::new("sh")
            .args([
                "-c",
                &Launch::command_line("printf '%s\\n' {uav} {args}", 3, &args),
            ])
            .output()
            .unwrap_or_else(|e| panic!("sh: {e}"));
        let words: Vec<String> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::to_string)
            .collect();
        assert_eq!(words[0], "3");
        assert_eq!(&words[1..], &args[..]);
    }

    #[test]
    fn the_wake_up_strategy_follows_the_cores_m_and_the_wake_up_cost() {
        let agent = || AgentCommand::resolve(None);
        let us = Duration::from_micros;
        // One UAV on two cores: both poll, two wake-ups long; nobody is woken ahead.
        let o = IpcOptions::for_machine(agent(), 1, 2, us(25));
        assert_eq!(
            (o.orchestrator_spin, o.agent_spin, o.prewake),
            (us(50), us(50), None)
        );
        // Four UAVs on two cores: the orchestrator polls, the agents sleep.
        let o = IpcOptions::for_machine(agent(), 4, 2, us(25));
        assert_eq!(
            (o.orchestrator_spin, o.agent_spin, o.prewake),
            (us(50), Duration::ZERO, None)
        );
        // Four UAVs on eight cores: a core each, all poll.
        let o = IpcOptions::for_machine(agent(), 4, 8, us(25));
        assert_eq!((o.orchestrator_spin, o.agent_spin), (us(50), us(50)));
        // A machine five times slower to wake spins five times longer, within the bounds.
        let o = IpcOptions::for_machine(agent(), 1, 2, us(125));
        assert_eq!((o.orchestrator_spin, o.agent_spin), (us(250), us(250)));
        let o = IpcOptions::for_machine(agent(), 1, 2, Duration::from_millis(20));
        assert_eq!(o.orchestrator_spin, us(SPIN_RANGE_US[1]));
        let o = IpcOptions::for_machine(agent(), 4, 2, Duration::ZERO);
        assert_eq!(o.orchestrator_spin, us(SPIN_RANGE_US[0]));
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
    /// An agent process died again and again before it was configured: the machine cannot run
    /// it (memory, file descriptors), or it fails at once (its own error is on standard error).
    #[error(
        "UAV {uav}'s agent could not be started: its process died {during}, {attempts} times \
         (the last: {last}; its own error, if it said one, is above){}",
        address_space_text(*address_space)
    )]
    CannotStart {
        /// The UAV.
        uav: u32,
        /// Starts tried.
        attempts: u32,
        /// What the fleet was doing.
        during: String,
        /// How the last process ended.
        last: String,
        /// The address-space limit (`ulimit -v`) in bytes, if there is one.
        address_space: Option<u64>,
    },
    /// An agent process ended by itself, with an error, after it was configured (a fault of the
    /// agent or the machine, not a lost UAV; its message is on standard error).
    #[error("{}; see their errors above", failed_text(failed))]
    AgentFailed {
        /// Each failed UAV and how its process ended, in the order noticed (at least one).
        failed: Vec<(u32, String)>,
    },
    /// The experiment's shared memory is damaged beyond repair, or cannot be made at all (under
    /// a small address-space limit, which the message names); an automatic slot in this state
    /// is skipped.
    #[error("experiment {name}: {message}")]
    Damaged {
        /// The experiment name.
        name: String,
        /// What failed, and where to look.
        message: String,
    },
    /// An agent did not answer in time.
    #[error("{} did not answer within {timeout:?} {during}", uav_list(uavs))]
    Timeout {
        /// The UAVs that did not answer (empty when not known).
        uavs: Vec<u32>,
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
    /// An agent program lacks the experiment's policy.
    #[error(
        "UAV {uav}'s agent program has no policy {policy:?}: give --agent-bin (or \
         $ARSON_AGENT_BIN) an agent program built with it, such as the one beside the program \
         that registers it"
    )]
    LacksPolicy {
        /// The UAV.
        uav: u32,
        /// The policy's name.
        policy: String,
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
    /// `--agent-launch` or `--wait-for-agents` without Zenoh.
    #[error("agents launched by a template or started by hand need --transport zenoh")]
    LaunchNeedsZenoh,
    /// `--wait-for-agents` without the secret the hand-started agents hold.
    #[error(
        "agents started by hand need the experiment's secret: make one with `arson keygen --out \
         FILE`, give --key-file FILE here and to every agent"
    )]
    HandNeedsSecret,
    /// The Zenoh endpoint is not one the fleet can listen on.
    #[error("cannot listen on {endpoint:?}; allowed: {allowed}")]
    Endpoint {
        /// What was given.
        endpoint: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The experiment was interrupted (Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}

/// This process's address-space limit (`ulimit -v`) in bytes, if it has one (its children
/// inherit it).
pub(super) fn address_space_limit() -> Option<u64> {
    rustix::process::getrlimit(rustix::process::Resource::As).current
}

/// What a process's address-space limit means for an agent that cannot start: each maps the
/// experiment's shared memory, so a small `ulimit -v` is the likeliest cause.
fn address_space_text(limit: Option<u64>) -> String {
    match limit {
        Some(bytes) => format!(
            "; the address-space limit (ulimit -v) is {}: each agent maps the experiment's \
             shared memory, which grows with the agents and the runs in flight, so a larger \
             limit or fewer runs in flight (--in-flight) may let it start",
            crate::input::size_text(bytes)
        ),
        None => String::new(),
    }
}

/// `the agent process of UAV 1 failed (exit status: 1)`, or of several UAVs, each named.
fn failed_text(failed: &[(u32, String)]) -> String {
    let each: Vec<String> = failed
        .iter()
        .map(|(uav, status)| format!("UAV {uav} ({status})"))
        .collect();
    match each.as_slice() {
        [one] => format!("the agent process of {one} failed"),
        _ => format!("the agent processes of {} failed", each.join(", ")),
    }
}

/// `UAV 3`, `UAVs 1, 4`, or `an agent` (none known).
fn uav_list(uavs: &[u32]) -> String {
    let ids: Vec<String> = uavs.iter().map(u32::to_string).collect();
    match ids.as_slice() {
        [] => "an agent".to_string(),
        [one] => format!("UAV {one}"),
        _ => format!("UAVs {}", ids.join(", ")),
    }
}
