//! The `arson` command line: parse, validate, then call into the libraries. `arson` is the
//! orchestrator process of the multi-process engine; each subcommand is a thin call into
//! `arson-orchestrator` (the simulation), `arson-lab` (tables, figures, reports) or
//! `arson-coverage` (chapter 3).
//!
//! - [`run`] (`arson run`), [`sweep`] (`arson sweep`, `arson merge`, `arson plot-run`),
//!   [`plot`] (`arson plot`), [`replay`] (`arson replay`),
//!   [`coverage`] (`arson coverage`, `arson coverage-figures`; [`coverage_area`] for areas from
//!   files, [`export`] for `--origin` and `--export`): one module per subcommand family, each with its clap options.
//! - [`shell`]: `arson completions` and `arson man`, made from the clap definitions.
//! - [`ui`]: `-q` and `-v`, progress bars and the logger.
//! - [`refuse`]: how bad input is refused (exit code 2); [`build_info`]: the version and commit
//!   the binary was built from, in `--version`, every JSON output and every manifest.

pub mod build_info;
pub mod compare;
pub mod coverage;
pub mod coverage_area;
pub mod export;
pub mod keygen;
pub mod merge;
pub mod plot;
pub mod plot_run;
pub mod policies;
pub mod prior_map;
pub mod refuse;
pub mod replay;
pub mod run;
pub mod shell;
pub mod slurm;
pub mod sweep;
pub mod sweep_args;
pub mod ui;

use std::process::ExitCode;

use arson_agents::policy::{PolicySpec, registry};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

/// ARSOn: multi-UAV search with stochastic sensors.
#[derive(Debug, Parser)]
#[command(name = "arson", version = build_info::LONG_VERSION, about)]
pub struct Cli {
    /// Progress and logs (`-q`, `-v`), for every subcommand.
    #[command(flatten)]
    pub ui: ui::Ui,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run Monte Carlo searches of one configuration and print their statistics (a run's search
    /// time is the time of the sample that confirms its last fire: docs/MODEL.md).
    Run(Box<run::RunArgs>),
    /// Estimate a lower bound on the mean search time of any policy that acts on the evidence
    /// (not psychic, which is told the fires) for a configuration (the
    /// `run` flags; policy, engine and faults do not enter it): `c_s E[S*] / M`, from max
    /// posterior sampling over the same seeds. See docs/POLICIES.md.
    Bound(Box<run::RunArgs>),
    /// Compare two policies over the same runs, paired run by run (the `run` flags): the mean
    /// difference with its standard error and 95% CI, the share of runs A wins, the error ratios,
    /// the lower bound and the psychic time beside them.
    Compare(Box<compare::CompareArgs>),
    /// Run a sweep file: every cell of its axes for every policy, into an output folder.
    Sweep(sweep::SweepArgs),
    /// Join the output folders of a sharded sweep into what an unsharded sweep writes, or
    /// complete in place the one folder its shards shared (naming what is missing).
    Merge(merge::MergeArgs),
    /// Redraw a sweep's figures from its output folder, with another x axis, facet, scale, unit,
    /// title or format (svg, png, pdf), without running anything.
    Plot(plot::PlotArgs),
    /// Draw one traced run: the grid, each UAV's path, the final belief, fires and false
    /// confirmations.
    PlotRun(plot_run::PlotRunArgs),
    /// Write a page that plays one traced run (one self-contained HTML file): a time slider,
    /// every UAV's path, the belief at that time (shared or one UAV's), fires, confirmations,
    /// messages delivered and dropped, lost and restarted UAVs.
    Replay(replay::ReplayArgs),
    /// Plan deterministic coverage (perfect sensors, thesis chapter 3): hexagonal observation
    /// points and closed paths from a common depot, certified.
    Coverage(coverage::CoverageArgs),
    /// Draw chapter 3's figures (3-3, 3-14, 3-15) from the formulas and from built paths.
    CoverageFigures(coverage::CoverageFiguresArgs),
    /// Make a per-cell prior for run --prior-map from zones drawn on a map (GeoJSON polygons
    /// with a prior property), written as the map file run reads.
    PriorMap(prior_map::PriorMapArgs),
    /// List the search policies this program runs: name, summary, what each needs.
    Policies(policies::PoliciesArgs),
    /// Make a new experiment secret (a TLS authority for one experiment over Zenoh): the file
    /// that `arson run --key-file` and hand-started agents' `--key-file` are given.
    Keygen(keygen::KeygenArgs),
    /// Write shell completions for arson to standard output (bash, zsh, fish, elvish,
    /// powershell).
    Completions(shell::CompletionsArgs),
    /// Write arson's man page (roff; its subcommands' pages after it) to standard output, e.g.
    /// `arson man > arson.1 && man ./arson.1`.
    Man(shell::ManArgs),
    /// Serve as one agent process (what `arson-agent` does); started by `arson run`.
    #[command(hide = true, args_override_self = true)]
    Agent(arson_agents::process::AgentArgs),
}

/// An `arson` program with ARSOn's policies and `policies` besides: installs them in the policy
/// registry, parses the command line (named after the running program), sets up the log and
/// runs it; errors are printed, and the exit code is 2 for refused input. `arson` is
/// `main_with(&[])`. The agent program it starts is `NAME-agent` beside it (see
/// `arson_orchestrator::engine::ipc::AgentCommand`), which must register the same policies
/// ([`arson_agents::process::entry::main_with`]).
pub fn main_with(policies: &[&'static PolicySpec]) -> ExitCode {
    if let Err(e) = registry::install(policies) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let program = arson_agents::process::entry::program_name("arson");
    let matches = Cli::command().bin_name(program).get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    cli.ui.init_logging();
    match run_cli(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs a parsed command line.
pub fn run_cli(cli: Cli) -> anyhow::Result<ExitCode> {
    let ui = cli.ui;
    match cli.command {
        Command::Run(args) => run::run_command(&args, &ui),
        Command::Bound(args) => run::bound_command(&args),
        Command::Compare(args) => compare::compare_command(&args, &ui),
        Command::Sweep(args) => sweep::sweep_command(&args, &ui),
        Command::Merge(args) => merge::merge_command(&args),
        Command::Plot(args) => plot::plot_command(&args),
        Command::PlotRun(args) => plot_run::plot_run_command(&args),
        Command::Replay(args) => replay::replay_command(&args),
        Command::Coverage(args) => match &args.area_file {
            Some(file) => coverage_area::area_command(&args, file),
            None => coverage::coverage_command(&args),
        },
        Command::CoverageFigures(args) => coverage::coverage_figures_command(&args, &ui),
        Command::PriorMap(args) => prior_map::prior_map_command(&args),
        Command::Policies(args) => policies::policies_command(&args),
        Command::Keygen(args) => keygen::keygen_command(&args),
        Command::Completions(args) => shell::completions_command(&args),
        Command::Man(args) => shell::man_command(&args),
        Command::Agent(args) => Ok(arson_agents::process::main(&args)),
    }
}
