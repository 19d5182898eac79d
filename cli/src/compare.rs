//! `arson compare A B`: two policies over the same runs, paired run by run.

use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

use arson_lab::compare::{compare, summary};
use arson_orchestrator::config::RunConfig;
use arson_orchestrator::experiment::{ExperimentResult, run_experiment};

use crate::refuse::refuse;
use crate::run::{RUN_BAR, RunArgs, config_of, ipc_options, print_out};
use crate::ui::Ui;

/// Options of `arson compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Policy A (any `--policy` name).
    #[arg(value_name = "POLICY_A")]
    pub a: String,
    /// Policy B, the reference of the differences (A - B).
    #[arg(value_name = "POLICY_B")]
    pub b: String,
    /// The configuration, as for `arson run` (without `--policy`).
    #[command(flatten)]
    pub run: RunArgs,
}

/// The configuration of `args` with `policy`, or the refusal.
fn config_with(args: &CompareArgs, policy: &str) -> Result<RunConfig, ExitCode> {
    let mut run = args.run.clone();
    run.options.policy = Some(policy.to_string());
    config_of(&run)
}

fn experiment(
    args: &CompareArgs,
    cfg: &RunConfig,
    ui: &Ui,
) -> anyhow::Result<Result<ExperimentResult, ExitCode>> {
    let options = match ipc_options(&args.run, cfg) {
        Ok(o) => o,
        Err(e) => return Ok(Err(refuse(&e))),
    };
    let bar = ui.bar(cfg.runs, RUN_BAR);
    bar.set_message(cfg.policy.name());
    let result = run_experiment(cfg, &options, &|| bar.inc(1))
        .with_context(|| format!("running {}", cfg.policy.name()))?;
    bar.finish_and_clear();
    if let Some(stop) = &result.stopped {
        anyhow::bail!(
            "{} stopped at run {}: {}",
            cfg.policy.name(),
            stop.run,
            stop.reason
        );
    }
    Ok(Ok(result))
}

/// Runs `arson compare`.
pub(crate) fn compare_command(args: &CompareArgs, ui: &Ui) -> anyhow::Result<ExitCode> {
    if args.run.options.policy.is_some() {
        return Ok(refuse(
            &"arson compare takes its two policies as arguments (arson compare POLICY_A POLICY_B ...), not --policy",
        ));
    }
    // Options of `arson run` that compare cannot honour are refused, never ignored.
    if args.run.print_config || args.run.trace.is_some() {
        return Ok(refuse(&format!(
            "arson compare does not take {}: it runs three configurations (A, B, psychic); use \
             arson run --policy POLICY with the same options",
            if args.run.print_config {
                "--print-config"
            } else {
                "--trace"
            }
        )));
    }
    let configs = [
        config_with(args, &args.a),
        config_with(args, &args.b),
        config_with(args, "psychic"),
    ];
    let mut valid = Vec::with_capacity(3);
    for c in configs {
        match c {
            Ok(cfg) => valid.push(cfg),
            Err(code) => return Ok(code),
        }
    }
    let mut results = Vec::with_capacity(3);
    for cfg in &valid {
        match experiment(args, cfg, ui)? {
            Ok(r) => results.push(r),
            Err(code) => return Ok(code),
        }
    }
    let bound = arson_orchestrator::bound::bound(&valid[0]);
    let c = compare(
        (args.a.as_str(), &results[0].runs),
        (args.b.as_str(), &results[1].runs),
        bound.bound_s,
        results[2].summary.mean_search_time_s,
    )
    .context("pairing the runs")?;
    let text = if args.run.json {
        crate::build_info::stamped_json(&c).context("encoding the comparison")?
    } else {
        summary(&c)
    };
    print_out(&text, "the comparison")?;
    Ok(ExitCode::SUCCESS)
}
