//! Helpers shared by ARSOn's integration tests.
//!
//! - [`architecture`]: the crates' dependencies and the files' import graph, read from the
//!   sources.
//! - [`browser`]: headless Chromium for the pages ARSOn writes.
//! - [`exact`]: expected search times derived by hand (not by the engine) for the policies whose
//!   paths are fixed in advance, against which the Monte Carlo means are checked.
//! - [`arson_bin`], [`agent_bin`], [`rogue_bin`]: the binaries under test, built fresh from this
//!   checkout.
//! - [`ipc`]: helpers for tests that start real agent processes.
//! - [`maps`]: prior maps with a lake and a dry side, as files `arson run --prior-map` reads.
//! - [`netns`]: hosts on one machine (network namespaces joined by `veth` pairs).
//! - [`trace`]: reading the events of `arson run --trace`.

pub mod architecture;
pub mod browser;
pub mod exact;
pub mod ipc;
pub mod maps;
pub mod netns;
pub mod python;
pub mod trace;

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

/// `target/<profile>`, the folder of this test executable's profile.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_default();
    // target/<profile>/deps/<test> -> target/<profile>
    exe.parent()
        .and_then(|d| d.parent())
        .map(PathBuf::from)
        .unwrap_or_default()
}

/// Builds the workspace's binaries once per test process, so a test never runs a stale binary:
/// `cargo test` builds only the binaries of the packages whose integration tests it runs.
fn build_binaries() -> &'static Result<(), String> {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    BUILT.get_or_init(|| {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let dir = profile_dir();
        let mut cmd = Command::new(cargo);
        // `--workspace --bins`, as `.ci/run` builds them, so CI finds this build done.
        cmd.args(["build", "--quiet", "--workspace", "--bins"]);
        if dir.file_name().is_some_and(|n| n == "release") {
            cmd.arg("--release");
        }
        if let Some(target) = dir.parent() {
            cmd.env("CARGO_TARGET_DIR", target);
        }
        match cmd.output() {
            Ok(out) if out.status.success() => Ok(()),
            Ok(out) => Err(format!(
                "cargo build failed: {}",
                String::from_utf8_lossy(&out.stderr)
            )),
            Err(e) => Err(format!("cannot run cargo: {e}")),
        }
    })
}

fn binary(env: &str, name: &str) -> PathBuf {
    if let Some(p) = std::env::var_os(env) {
        return PathBuf::from(p);
    }
    if let Err(e) = build_binaries() {
        panic!("building the binaries under test: {e}");
    }
    let bin = profile_dir().join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} was not built; set {env} to test another binary",
        bin.display()
    );
    bin
}

/// The `arson` binary: `$ARSON_BIN` if set, else this checkout's, built for this test profile.
pub fn arson_bin() -> PathBuf {
    binary("ARSON_BIN", "arson")
}

/// The rogue publisher of the hostile-input tests (`tests/src/bin/arson-rogue.rs`).
pub fn rogue_bin() -> PathBuf {
    binary("ARSON_ROGUE_BIN", "arson-rogue")
}

/// The `arson-agent` binary: `$ARSON_AGENT_BIN` if set, else this checkout's.
pub fn agent_bin() -> PathBuf {
    binary("ARSON_AGENT_BIN", "arson-agent")
}
