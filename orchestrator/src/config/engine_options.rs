//! The options of the multi-process engines ([`EngineArgs`]: how the agent processes are
//! started and reached), validated like the rest of the configuration, against it.

use std::path::PathBuf;

use super::error::ConfigError;
use super::{RunConfig, Transport};
use crate::engine::ipc::{AgentCommand, IpcOptions, Launch};

/// How the agent processes of `--transport ipc` and `zenoh` are started and reached: options of
/// the command line only (not of config files: they are about this host, not the experiment).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct EngineArgs {
    /// With --transport zenoh: the endpoint the orchestrator listens on and the agents connect
    /// to, e.g. tcp/10.0.0.1:7447 [default: loopback, a free port].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// With --transport zenoh: start each agent through this shell command instead of as a
    /// child, `{uav}` replaced by its UAV id (from 0) and `{args}` by its arguments, quoted,
    /// e.g. 'ssh host{uav} arson-agent {args}' or 'ip netns exec ns{uav} arson-agent {args}'.
    #[arg(long, value_name = "TEMPLATE")]
    pub agent_launch: Option<String>,
    /// With --transport zenoh, --listen and --ipc-name: start no agent, wait at most T (300,
    /// 300s, 5min, 1h) for agents started by hand with `arson-agent --connect ENDPOINT
    /// --experiment NAME --uav ID`, and for each one lost to be started again [default when
    /// given without T: 5min].
    #[arg(long, value_name = "T", num_args = 0..=1, default_missing_value = "5min")]
    pub wait_for_agents: Option<String>,
    /// With --transport zenoh: the experiment's secret, a file from `arson keygen` (required
    /// with --wait-for-agents: the hand-started agents are given the same file) [default: a new
    /// secret for this experiment, handed to the agents it starts on their standard input].
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// Agent program for --transport ipc and zenoh [default: $ARSON_AGENT_BIN, else NAME-agent
    /// beside this executable NAME (arson-agent beside arson), else this executable in agent
    /// mode].
    #[arg(long, value_name = "PATH")]
    pub agent_bin: Option<PathBuf>,
    /// Experiment name of the agent processes, instead of a free slot arson0..arson63 (1 to 22
    /// letters, digits, '-', '_').
    #[arg(long, value_name = "NAME", visible_alias = "experiment")]
    pub ipc_name: Option<String>,
    /// Longest wait for one agent reply under --transport ipc: seconds, or with a unit (30s,
    /// 2min) [default: 30].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = super::seconds)]
    pub ipc_timeout_s: Option<f64>,
    /// Keep the agents' run journals in DIR under --transport ipc [default: a temporary folder,
    /// removed at the end].
    #[arg(long, value_name = "DIR")]
    pub journal_dir: Option<PathBuf>,
}

/// The engine options of `args` for the experiment `cfg`, each checked against the others
/// and the configuration (a Zenoh option needs `--transport zenoh`).
pub fn ipc_options(args: &EngineArgs, cfg: &RunConfig) -> Result<IpcOptions, ConfigError> {
    let agent = AgentCommand::resolve(args.agent_bin.clone());
    // The wake-up cost is measured (nine pauses of 500 µs) only for an engine of processes;
    // in-process the options go unused.
    let mut options = if cfg.transport.is_multi_process() {
        IpcOptions::new(agent, cfg.agents)
    } else {
        IpcOptions::for_machine(agent, cfg.agents, 1, std::time::Duration::ZERO)
    };
    if let Some(name) = &args.ipc_name {
        if !arson_transport::services::is_valid_experiment_name(name) {
            return Err(ConfigError::Invalid {
                key: "ipc-name",
                value: format!("{name:?}"),
                allowed: format!(
                    "1 to {} ASCII letters, digits, '-' or '_'",
                    arson_transport::services::MAX_EXPERIMENT_NAME_LEN
                ),
            });
        }
        options.experiment = Some(name.clone());
    }
    if let Some(listen) = &args.listen {
        if cfg.transport != Transport::Zenoh {
            return Err(ConfigError::Invalid {
                key: "listen",
                value: format!("{listen:?}"),
                allowed: "only with --transport zenoh".into(),
            });
        }
        if arson_transport::zenoh_link::Endpoint::parse(listen).is_none() {
            return Err(ConfigError::Invalid {
                key: "listen",
                value: format!("{listen:?}"),
                allowed: arson_transport::zenoh_link::ENDPOINT_ALLOWED.into(),
            });
        }
        options.zenoh_listen = Some(listen.clone());
    }
    if let Some(path) = &args.key_file {
        if cfg.transport != Transport::Zenoh {
            return Err(ConfigError::Invalid {
                key: "key-file",
                value: format!("{:?}", path.display().to_string()),
                allowed: "only with --transport zenoh (iceoryx2 stays on one host, behind its \
                          user's file permissions)"
                    .into(),
            });
        }
        let secret =
            arson_transport::secret::Secret::read(path).map_err(|e| ConfigError::Invalid {
                key: "key-file",
                value: format!("{:?}", path.display().to_string()),
                allowed: e.to_string(),
            })?;
        options.zenoh_secret = Some(secret);
    }
    if let Some(launch) = launch_of(args, cfg)? {
        options.launch = launch;
    }
    if let Some(t) = args.ipc_timeout_s {
        if !(t.is_finite() && t > 0.0 && t <= 86_400.0) {
            return Err(ConfigError::Invalid {
                key: "ipc-timeout-s",
                value: t.to_string(),
                allowed: "a positive number of seconds, at most 86400".into(),
            });
        }
        options.timeout = std::time::Duration::from_secs_f64(t);
    }
    options.journal_dir = args.journal_dir.clone();
    Ok(options)
}

/// `--agent-launch` or `--wait-for-agents`, checked against the other flags.
fn launch_of(args: &EngineArgs, cfg: &RunConfig) -> Result<Option<Launch>, ConfigError> {
    let zenoh_only = |key: &'static str, value: &str| ConfigError::Invalid {
        key,
        value: format!("{value:?}"),
        allowed: "only with --transport zenoh (iceoryx2 agents are children of the \
                  orchestrator on its host)"
            .into(),
    };
    match (&args.agent_launch, &args.wait_for_agents) {
        (None, None) => Ok(None),
        (Some(_), Some(wait)) => Err(ConfigError::Invalid {
            key: "wait-for-agents",
            value: format!("{wait:?}"),
            allowed: "not with --agent-launch: agents are either launched or started by hand"
                .into(),
        }),
        (Some(template), None) => {
            if cfg.transport != Transport::Zenoh {
                return Err(zenoh_only("agent-launch", template));
            }
            if !template.contains("{args}") {
                return Err(ConfigError::Invalid {
                    key: "agent-launch",
                    value: format!("{template:?}"),
                    allowed: "a shell command holding {args} (the agent's arguments) and \
                              optionally {uav}, e.g. 'ssh host{uav} arson-agent {args}'"
                        .into(),
                });
            }
            Ok(Some(Launch::Template(template.clone())))
        }
        (None, Some(wait)) => {
            if cfg.transport != Transport::Zenoh {
                return Err(zenoh_only("wait-for-agents", wait));
            }
            let bound = crate::faults::parse_duration_s(wait)
                .ok()
                .filter(|s| *s > 0.0 && *s <= 86_400.0)
                .ok_or_else(|| ConfigError::Invalid {
                    key: "wait-for-agents",
                    value: format!("{wait:?}"),
                    allowed: "a positive duration up to 24h: 300, 300s, 5min, 1h".into(),
                })?;
            if args.listen.is_none() {
                return Err(ConfigError::Invalid {
                    key: "wait-for-agents",
                    value: format!("{wait:?}"),
                    allowed: "only with --listen tcp/HOST:PORT, the address the agents \
                              started by hand connect to"
                        .into(),
                });
            }
            if args.ipc_name.is_none() {
                return Err(ConfigError::Invalid {
                    key: "wait-for-agents",
                    value: format!("{wait:?}"),
                    allowed: "only with --experiment NAME, the name the agents started by \
                              hand give"
                        .into(),
                });
            }
            if args.key_file.is_none() {
                return Err(ConfigError::Invalid {
                    key: "wait-for-agents",
                    value: format!("{wait:?}"),
                    allowed: "only with --key-file FILE, the experiment's secret that the agents \
                              started by hand are given too (make one with `arson keygen --out \
                              FILE`)"
                        .into(),
                });
            }
            Ok(Some(Launch::Hand {
                wait: std::time::Duration::from_secs_f64(bound),
            }))
        }
    }
}
