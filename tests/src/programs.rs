//! The programs under test, `arson` and its agent program, run as a user runs them.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// The programs under test: an `arson` and the agent program it starts.
#[derive(Debug, Clone)]
pub struct Programs {
    /// The orchestrator command line (`arson`, `arson-example`).
    pub arson: PathBuf,
    /// Its agent program (`arson-agent`, `arson-example-agent`).
    pub agent: PathBuf,
}

impl Programs {
    /// This checkout's `arson` and `arson-agent` (see [`crate::arson_bin`]).
    pub fn checkout() -> Self {
        Self {
            arson: crate::arson_bin(),
            agent: crate::agent_bin(),
        }
    }

    /// `arson` with `ARSON_AGENT_BIN` set to the agent program.
    pub fn command(&self) -> Command {
        let mut cmd = Command::new(&self.arson);
        cmd.env("ARSON_AGENT_BIN", &self.agent);
        cmd
    }

    /// `arson run ARGS --transport TRANSPORT --json` (a fresh experiment name for a
    /// multi-process engine, checked to leave nothing in shared memory), with a trace at
    /// `trace` when given: its JSON.
    pub fn run(&self, args: &[&str], transport: &str, trace: Option<&Path>) -> Value {
        let name = crate::ipc::unique_name(transport);
        let mut cmd = self.command();
        cmd.arg("run")
            .args(args)
            .args(["--transport", transport, "--json"]);
        if let Some(trace) = trace {
            cmd.arg("--trace").arg(trace);
        }
        if transport != "inproc" {
            cmd.args(["--ipc-name", &name]);
        }
        let out = cmd
            .output()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", self.arson.display()));
        assert!(
            out.status.success(),
            "{args:?} over {transport}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            crate::ipc::leftovers(&name),
            Vec::<PathBuf>::new(),
            "{args:?} over {transport}: left in shared memory"
        );
        serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{args:?} over {transport}: not JSON: {e}"))
    }
}
