//! `arson run`: one configuration's Monte Carlo runs, printed as a summary or JSON.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

use arson_lab::report;
use arson_orchestrator::config::engine_options::EngineArgs;
use arson_orchestrator::config::{ConfigError, RawConfig, RunConfig, validate};
use arson_orchestrator::engine::ipc::{IpcError, IpcOptions, Launch};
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
    /// The experiment's options: each also a config-file and `--set` key.
    #[command(flatten)]
    pub options: RawConfig,
    /// Write every event of every run to FILE.jsonl (one JSON object a line); runs one after the
    /// other.
    #[arg(long, value_name = "FILE.jsonl")]
    pub trace: Option<PathBuf>,
    /// How the agent processes are started and reached (ipc, zenoh).
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub(crate) fn ipc_options(args: &RunArgs, cfg: &RunConfig) -> Result<IpcOptions, ConfigError> {
    arson_orchestrator::config::engine_options::ipc_options(&args.engine, cfg)
}

/// The validated configuration of `args` (its file overlaid with its flags), or the refusal.
pub(crate) fn config_of(args: &RunArgs) -> Result<RunConfig, ExitCode> {
    let file = match &args.config {
        Some(path) => RawConfig::from_file(path).map_err(|e| refuse(&e))?,
        None => RawConfig::default(),
    };
    let set = RawConfig::from_assignments(&args.set).map_err(|e| refuse(&e))?;
    file.overlaid_with(&set)
        .and_then(|c| c.overlaid_with(&args.options))
        .and_then(|c| validate(&c))
        .map_err(|e| refuse(&e))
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
            b.bound_se_s
                .map_or_else(|| "n/a: one run".to_string(), |se| format!("{se:.1} s")),
            b.mean_samples,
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
