//! `arson run`: one configuration's Monte Carlo runs, printed as a summary or JSON.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

use arson_lab::report;
use arson_orchestrator::config::{
    ConfigError, RawConfig, RunConfig, TimeValue, Transport, validate,
};
use arson_orchestrator::engine::ipc::{AgentCommand, IpcError, IpcOptions, Launch};
use arson_orchestrator::experiment::{ExperimentError, run_experiment};

use crate::refuse::{EXIT_INTERRUPTED, refuse};

/// Options of `arson run`. Every option may also be given in `--config FILE.toml` under the same
/// name without dashes; flags override the file.
#[derive(Debug, Clone, Args, Default)]
pub struct RunArgs {
    /// TOML file with any of the options below (e.g. `ptp = 0.75`); flags override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Print one JSON document instead of the human summary.
    #[arg(long)]
    pub json: bool,
    /// Print the configuration these options give, as the TOML that --config reads back to the
    /// same run (every option set, derived defaults such as prior resolved), and exit without
    /// running.
    #[arg(long)]
    pub print_config: bool,
    /// Set any option by its config-file name, e.g. --set ptp=0.75 --set grid=20x20
    /// (repeatable); over --config, under the flags.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Number of UAVs M: 1 to 1024 in-process, at most 256 with one process each (ipc,
    /// zenoh), and at most one per cell [default: 1].
    #[arg(
        long,
        value_name = "UAVS",
        visible_alias = "uavs",
        allow_negative_numbers = true
    )]
    pub agents: Option<i64>,
    #[arg(
        long,
        value_name = "NAME",
        help = crate::policies::policy_help(),
        long_help = crate::policies::policy_long_help()
    )]
    /// The policy's name (the help lists the registered ones).
    pub policy: Option<String>,
    /// Grid of A x B cells [default: 10x10].
    #[arg(long, value_name = "AxB", allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// Cell width d_cell, metres [default: 100].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub cell_m: Option<f64>,
    /// UAV speed v, metres per second [default: 22].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Loiter circle length d_circle, metres [default: 100].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub circle_m: Option<f64>,
    /// Sensor true-positive rate P_TP [default: 0.9].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub ptp: Option<f64>,
    /// Sensor false-positive rate P_FP [default: 0.05].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub pfp: Option<f64>,
    /// Prior fire probability of every cell [default: fires / (A B)].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub prior: Option<f64>,
    /// A per-cell prior: a text file of B lines of A comma-separated probabilities in 0..1, the
    /// first line the northern row (arson prior-map makes one from GeoJSON zones). A cell of 0
    /// is never flown to; the fires are drawn from this map unless --fire-map [default: none,
    /// every cell at --prior].
    #[arg(long, value_name = "FILE")]
    pub prior_map: Option<String>,
    /// The map the fires are drawn from, in the format of --prior-map (each cell's weight), to
    /// study a wrong prior [default: the prior map, else uniform].
    #[arg(long, value_name = "FILE")]
    pub fire_map: Option<String>,
    /// Posterior that confirms a cell [default: 0.95].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub p_sure: Option<f64>,
    /// Fires per run [default: 1].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub fires: Option<i64>,
    /// Waypoints per plan L of the planned policies [default: 5].
    #[arg(long, value_name = "L", allow_negative_numbers = true)]
    pub plan_len: Option<i64>,
    /// Waypoints flown before replanning, 1..=L [default: L].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub replan_every: Option<i64>,
    /// PSO particles [default: 30].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub pso_particles: Option<i64>,
    /// PSO iterations [default: 50].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub pso_iterations: Option<i64>,
    /// PSO inertia weight w [default: 0.72].
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub pso_w: Option<f64>,
    /// PSO cognitive coefficient c1 [default: 1.49].
    #[arg(long, value_name = "C", allow_negative_numbers = true)]
    pub pso_c1: Option<f64>,
    /// PSO social coefficient c2 [default: 1.49].
    #[arg(long, value_name = "C", allow_negative_numbers = true)]
    pub pso_c2: Option<f64>,
    /// Monte Carlo runs [default: 100].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub runs: Option<i64>,
    /// Experiment seed, 0 to 2^64 - 1; run i is seeded from (seed, i) [default: 0].
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = parse_seed)]
    pub seed: Option<u64>,
    /// Censoring time of simulation time: hours, or with a unit (90min, 5400s) [default: 100].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = hours)]
    pub max_time_h: Option<f64>,
    /// Engine: ipc (one process per UAV, iceoryx2), zenoh (one process per UAV, over Zenoh;
    /// see --listen) or inproc [default: ipc].
    #[arg(long, value_name = "NAME")]
    pub transport: Option<String>,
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
    /// Agent program for --transport ipc [default: $ARSON_AGENT_BIN, else arson-agent beside
    /// this executable, else this executable in agent mode].
    #[arg(long, value_name = "PATH")]
    pub agent_bin: Option<PathBuf>,
    /// Experiment name of the agent processes, instead of a free slot arson0..arson63 (1 to 22
    /// letters, digits, '-', '_').
    #[arg(long, value_name = "NAME", visible_alias = "experiment")]
    pub ipc_name: Option<String>,
    /// Write every event of every run to FILE.jsonl (one JSON object a line); runs one after the
    /// other.
    #[arg(long, value_name = "FILE.jsonl")]
    pub trace: Option<PathBuf>,
    /// Longest wait for one agent reply under --transport ipc: seconds, or with a unit (30s,
    /// 2min) [default: 30].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = seconds)]
    pub ipc_timeout_s: Option<f64>,
    /// Lose UAVs at simulation times, e.g. 2@300s,5@20min (under ipc: SIGKILL to the agent).
    #[arg(long, value_name = "UAV@T,...")]
    pub kill: Option<String>,
    /// Lose K distinct UAVs per run at times drawn from the run seed, in (0, --kill-window]
    /// [default: 0].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub kill_random: Option<i64>,
    /// Window of the random losses, simulation time (300, 300s, 5min, 1h) [default: 1h].
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub kill_window: Option<String>,
    /// Start a lost UAV again this much simulation time later; it goes on from its last
    /// waypoint with every piece of evidence (journal plus catch-up) [default: never].
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub restart_after: Option<String>,
    /// Probability that a message is lost on its way to one receiver [default: 0].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub drop: Option<f64>,
    /// Radio range: sender and receiver within this distance at send time, metres [default:
    /// unlimited].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub range_m: Option<f64>,
    /// Delay from sending to delivery, simulation time: seconds, or with a unit (5s, 2min)
    /// [default: 0].
    #[arg(long, value_name = "T", allow_hyphen_values = true, value_parser = seconds)]
    pub latency_s: Option<f64>,
    /// Messages one UAV can send per second of simulation time; the rest wait in its queue,
    /// oldest first [default: unlimited].
    #[arg(long, value_name = "N/S", allow_negative_numbers = true)]
    pub bandwidth: Option<f64>,
    /// Messages that can wait in a sender's queue under --bandwidth; one more is dropped
    /// [default: 64].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub bandwidth_queue: Option<i64>,
    /// Take decisions one at a time even when --latency-s lets several run at once (for
    /// measuring the lookahead; the results are the same).
    #[arg(long)]
    pub lockstep: bool,
    /// Runs under way at once in the agent processes (ipc, zenoh): each agent holds its UAV in
    /// each, and their decisions travel in batches; 1 runs them one after the other. The
    /// results are the same [default: the runs, at most 32; 1 with --kill, --kill-random or
    /// --restart-after].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub in_flight: Option<i64>,
    /// Keep the agents' run journals in DIR under --transport ipc [default: a temporary folder,
    /// removed at the end].
    #[arg(long, value_name = "DIR")]
    pub journal_dir: Option<PathBuf>,
}

/// A time option named in hours (`--max-time-h`): hours, or a duration with a unit.
fn hours(text: &str) -> Result<f64, String> {
    arson_orchestrator::config::duration_in_unit(text, 3600.0)
}

/// A time option named in seconds: seconds, or a duration with a unit.
fn seconds(text: &str) -> Result<f64, String> {
    arson_orchestrator::config::duration_in_unit(text, 1.0)
}

/// A seed as the user wrote it: a whole number 0 to 2^64 - 1, refused by name otherwise.
pub(crate) fn parse_seed(text: &str) -> Result<u64, String> {
    text.trim().parse().map_err(|_| {
        format!(
            "invalid seed = {text}: a whole number from 0 to {} (2^64 - 1)",
            u64::MAX
        )
    })
}

impl RunArgs {
    fn raw(&self) -> RawConfig {
        RawConfig {
            agents: self.agents,
            policy: self.policy.clone(),
            grid: self.grid.clone(),
            cell_m: self.cell_m,
            speed: self.speed,
            circle_m: self.circle_m,
            ptp: self.ptp,
            pfp: self.pfp,
            prior: self.prior,
            prior_map: self.prior_map.clone(),
            fire_map: self.fire_map.clone(),
            p_sure: self.p_sure,
            fires: self.fires,
            plan_len: self.plan_len,
            replan_every: self.replan_every,
            pso_particles: self.pso_particles,
            pso_iterations: self.pso_iterations,
            pso_w: self.pso_w,
            pso_c1: self.pso_c1,
            pso_c2: self.pso_c2,
            runs: self.runs,
            seed: self.seed,
            max_time_h: self.max_time_h,
            transport: self.transport.clone(),
            kill: self.kill.clone(),
            kill_random: self.kill_random,
            kill_window: self.kill_window.clone().map(TimeValue::Text),
            restart_after: self.restart_after.clone().map(TimeValue::Text),
            drop: self.drop,
            range_m: self.range_m,
            latency_s: self.latency_s,
            bandwidth: self.bandwidth,
            bandwidth_queue: self.bandwidth_queue,
            lockstep: self.lockstep.then_some(true),
            in_flight: self.in_flight,
        }
    }
}

pub(crate) fn ipc_options(args: &RunArgs, cfg: &RunConfig) -> Result<IpcOptions, ConfigError> {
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
fn launch_of(args: &RunArgs, cfg: &RunConfig) -> Result<Option<Launch>, ConfigError> {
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
            let bound = arson_orchestrator::faults::parse_duration_s(wait)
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

/// The validated configuration of `args` (its file overlaid with its flags), or the refusal.
pub(crate) fn config_of(args: &RunArgs) -> Result<RunConfig, ExitCode> {
    let file = match &args.config {
        Some(path) => RawConfig::from_file(path).map_err(|e| refuse(&e))?,
        None => RawConfig::default(),
    };
    let set = RawConfig::from_assignments(&args.set).map_err(|e| refuse(&e))?;
    validate(&file.overlaid_with(&set).overlaid_with(&args.raw())).map_err(|e| refuse(&e))
}

/// `--print-config`: the configuration as TOML, headed by the build that printed it.
fn print_config(cfg: &RunConfig) -> anyhow::Result<ExitCode> {
    let text = format!(
        "# arson run configuration, printed by arson {}; run it again with\n\
         # arson run --config FILE.toml (flags given with --config override these)\n{}",
        crate::build_info::LONG_VERSION,
        cfg.to_toml()
    );
    print_out(&text, "the configuration")?;
    Ok(ExitCode::SUCCESS)
}

/// Runs `arson bound`: the lower bound on the mean search time of any policy for the
/// configuration (`orchestrator::bound`), over the same seeds as `arson run`.
pub(crate) fn bound_command(args: &RunArgs) -> anyhow::Result<ExitCode> {
    let cfg = match config_of(args) {
        Ok(cfg) => cfg,
        Err(code) => return Ok(code),
    };
    if args.print_config {
        return print_config(&cfg);
    }
    let b = arson_orchestrator::bound::bound(&cfg);
    let text = if args.json {
        crate::build_info::stamped_json(&b).context("encoding the bound as JSON")?
    } else {
        format!(
            "lower bound on the mean search time of any policy: {:.1} s (standard error {})\n\
             max posterior took {:.1} samples a run on average over {} runs ({} censored), at \
             {:.3} s a sample, shared by {} UAV(s)\n",
            b.bound_s,
            b.se_s
                .map_or_else(|| "n/a: one run".to_string(), |se| format!("{se:.1} s")),
            b.samples_mean,
            b.runs,
            b.censored,
            b.sample_cost_s,
            cfg.agents
        )
    };
    print_out(&text, "the bound")?;
    Ok(ExitCode::SUCCESS)
}

/// Writes `text` to standard output; a closed pipe (e.g. `| head`) is not an error.
pub(crate) fn print_out(text: &str, what: &str) -> anyhow::Result<()> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(e).with_context(|| format!("writing {what}")),
    }
}

/// The progress bar of `arson run` and `arson compare` (`{msg}`: the policy).
pub(crate) const RUN_BAR: &str =
    "{elapsed_precise} [{bar:40}] {pos}/{len} runs of {msg}, ETA {eta}";

pub(crate) fn run_command(args: &RunArgs, ui: &crate::ui::Ui) -> anyhow::Result<ExitCode> {
    let cfg = match config_of(args) {
        Ok(cfg) => cfg,
        Err(code) => return Ok(code),
    };
    if args.print_config {
        return print_config(&cfg);
    }
    let options = match ipc_options(args, &cfg) {
        Ok(o) => o,
        Err(e) => return Ok(refuse(&e)),
    };
    if let (Launch::Hand { wait }, Some(at), Some(name)) =
        (&options.launch, &options.zenoh_listen, &options.experiment)
    {
        eprintln!(
            "waiting up to {wait:?} for {m} agent(s) started by hand, on any host that reaches \
             {at}: arson-agent --connect {at} --experiment {name} --uav ID --key-file FILE \
             (ID 0 to {last}, FILE a copy of this experiment's secret)",
            m = cfg.agents,
            last = cfg.agents - 1
        );
    }
    if cfg.transport.is_multi_process() {
        arson_transport::ipc::quiet_logs();
        if let Err(e) = ctrlc::set_handler(arson_orchestrator::engine::ipc::interrupt) {
            tracing::warn!("cannot install the Ctrl-C handler: {e}");
        }
    }
    tracing::info!(
        policy = cfg.policy.name(),
        runs = cfg.runs,
        agents = cfg.agents,
        "experiment starts"
    );
    let bar = ui.bar(cfg.runs, RUN_BAR);
    bar.set_message(cfg.policy.name());
    let on_run = || bar.inc(1);
    let traced = match &args.trace {
        None => run_experiment(&cfg, &options, &on_run),
        Some(path) => {
            let file = std::fs::File::create(path)
                .with_context(|| format!("creating {}", path.display()))?;
            let mut w = std::io::BufWriter::new(file);
            let build = arson_orchestrator::engine::TraceEvent::Build {
                version: crate::build_info::VERSION.to_string(),
                git_commit: crate::build_info::COMMIT.to_string(),
                git_dirty: crate::build_info::DIRTY,
            };
            serde_json::to_string(&build)
                .map_err(std::io::Error::other)
                .and_then(|l| writeln!(w, "{l}"))
                .with_context(|| format!("writing {}", path.display()))?;
            // Flushed at each run's end: a write that fails (a full disk) stops the experiment
            // after the run under way, and the runs before it, whose traces are whole, are
            // still printed (with `stopped`).
            let mut sink = |event: arson_orchestrator::engine::TraceEvent| {
                let end = matches!(event, arson_orchestrator::engine::TraceEvent::End { .. });
                serde_json::to_string(&event)
                    .map_err(std::io::Error::other)
                    .and_then(|l| writeln!(w, "{l}"))
                    .and_then(|()| if end { w.flush() } else { Ok(()) })
                    .map_err(|e| format!("{}: {e}", path.display()))
            };
            arson_orchestrator::experiment::run_experiment_traced(
                &cfg, &options, &on_run, &mut sink,
            )
        }
    };
    bar.finish_and_clear();
    let result = match traced {
        Ok(r) => r,
        Err(ExperimentError::Ipc(IpcError::Interrupted)) => {
            eprintln!("interrupted: agent processes shut down");
            return Ok(ExitCode::from(EXIT_INTERRUPTED));
        }
        Err(e) => return Err(e).context("running the experiment"),
    };
    if let Some(strangers) = result.strangers.as_ref().filter(|s| s.refused > 0) {
        eprintln!(
            "warning: the orchestrator refused {} connection(s) that did not hold the \
             experiment's secret ({}); the experiment went on without them",
            strangers.refused,
            strangers.reasons.join("; ")
        );
    }
    // An experiment that stopped early still prints the runs it finished, then says why.
    let exit = match &result.stopped {
        None => ExitCode::SUCCESS,
        Some(stop) => {
            eprintln!(
                "{}: the experiment stopped at run {} of {}: {}; the {} finished run(s) are \
                 written",
                if stop.interrupted {
                    "interrupted"
                } else {
                    "error"
                },
                stop.run,
                cfg.runs,
                stop.reason,
                result.runs.len()
            );
            if stop.interrupted {
                ExitCode::from(EXIT_INTERRUPTED)
            } else {
                ExitCode::FAILURE
            }
        }
    };
    let text = if args.json {
        crate::build_info::stamped_json(&result).context("encoding the results as JSON")?
    } else {
        report::human_summary(&result)
    };
    print_out(&text, "the results")?;
    Ok(exit)
}
