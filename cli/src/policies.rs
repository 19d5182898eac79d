//! `arson policies`: the policy registry, so a program that registers more policies lists them
//! too (as the `--policy` help does, `arson_orchestrator::config::policy_help`).

use std::process::ExitCode;

use anyhow::Context as _;
use arson_agents::policy::{Policy, registry};

/// Arguments of `arson policies`.
#[derive(Debug, clap::Args)]
pub struct PoliciesArgs {
    /// Print JSON (one object per policy, in the registry's order) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One policy as `arson policies --json` prints it.
#[derive(Debug, serde::Serialize)]
struct PolicyRow {
    name: &'static str,
    summary: &'static str,
    uses_fee: bool,
    needs_fires: bool,
    alone_as: Option<&'static str>,
    costly: bool,
}

impl PolicyRow {
    fn new(policy: Policy) -> Self {
        let spec = policy.spec();
        Self {
            name: spec.name,
            summary: spec.summary,
            uses_fee: spec.uses_fee,
            needs_fires: spec.needs_fires,
            alone_as: spec.alone_as,
            costly: spec.costly,
        }
    }
}

/// Prints the registered policies.
pub fn policies_command(args: &PoliciesArgs) -> anyhow::Result<ExitCode> {
    if args.json {
        let rows: Vec<PolicyRow> = registry::policies().map(PolicyRow::new).collect();
        let out = crate::build_info::stamped_json(&serde_json::json!({ "policies": rows }))
            .context("encoding the policies as JSON")?;
        println!("{out}");
    } else {
        print!("{}", arson_orchestrator::config::policy_long_help());
    }
    Ok(ExitCode::SUCCESS)
}
