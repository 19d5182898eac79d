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
        print!("{}", policy_table());
    }
    Ok(ExitCode::SUCCESS)
}

/// The table of `arson policies`: one line per registered policy, with what it needs.
fn policy_table() -> String {
    let width = registry::policies()
        .map(|p| p.name().len())
        .max()
        .unwrap_or(0);
    let mut out = String::from("The search policy of every UAV [default: greedy]:\n");
    for policy in registry::policies() {
        let spec = policy.spec();
        let mut notes = Vec::new();
        if spec.needs_fires {
            notes.push("told the fires".to_string());
        }
        if spec.uses_fee {
            notes.push("future evidence estimation".to_string());
        }
        if let Some(alone) = spec.alone_as {
            notes.push(format!("{alone} when alone"));
        }
        let notes = if notes.is_empty() {
            String::new()
        } else {
            format!(" [{}]", notes.join("; "))
        };
        out.push_str(&format!(
            "  {:width$}  {}{notes}\n",
            spec.name, spec.summary
        ));
    }
    out
}
