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
pub mod equality;
pub mod exact;
pub mod ipc;
pub mod maps;
pub mod netns;
pub mod programs;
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

/// Builds the workspace's binaries once per test run, so a test never runs a stale binary:
/// `cargo test` builds only the binaries of the packages whose integration tests it runs.
///
/// Under cargo-nextest every test is a process of its own; they share one build through a stamp
/// named by `NEXTEST_RUN_ID` under `target/<profile>/arson-test-builds/`, written under a file
/// lock by the first test of the run (the others wait for the lock and find the stamp). Under
/// `cargo test` the key is this process, so each test binary builds once (a no-op after the
/// first).
fn build_binaries() -> &'static Result<(), String> {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    BUILT.get_or_init(|| {
        let dir = profile_dir();
        let stamps = dir.join("arson-test-builds");
        std::fs::create_dir_all(&stamps)
            .map_err(|e| format!("cannot make {}: {e}", stamps.display()))?;
        let lock_path = stamps.join("lock");
        let lock = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(|e| format!("cannot open {}: {e}", lock_path.display()))?;
        lock.lock()
            .map_err(|e| format!("cannot lock {}: {e}", lock_path.display()))?;
        let key = std::env::var("NEXTEST_RUN_ID")
            .unwrap_or_else(|_| format!("process-{}", std::process::id()));
        let stamp = stamps.join(key);
        if stamp.exists() {
            return Ok(());
        }
        cargo_build(&dir)?;
        if std::env::var_os("NEXTEST_RUN_ID").is_some() {
            // Only a run's stamp is worth keeping; old runs' are removed with it.
            for old in std::fs::read_dir(&stamps).into_iter().flatten().flatten() {
                if old.file_name() != "lock" {
                    let _ = std::fs::remove_file(old.path());
                }
            }
            std::fs::write(&stamp, b"")
                .map_err(|e| format!("cannot write {}: {e}", stamp.display()))?;
        }
        Ok(())
    })
}

/// `cargo build --workspace --bins` into `dir`'s target folder and profile.
fn cargo_build(dir: &std::path::Path) -> Result<(), String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = Command::new(cargo);
    // `--workspace --bins`, as `scripts/test.sh` builds them, so the build is found done.
    cmd.args(["build", "--quiet", "--workspace", "--bins"]);
    if dir.file_name().is_some_and(|n| n == "release") {
        cmd.arg("--release");
    }
    if let Some(target) = dir.parent() {
        cmd.env("CARGO_TARGET_DIR", target);
    }
    // What cargo and nextest set for a test process is not the build's environment: build
    // scripts that track a variable (ring's tracks CARGO_MANIFEST_DIR) would see it changed, and
    // everything above them (ring, rustls, Zenoh, arson-protocol, ...) would be built again.
    for (key, _) in std::env::vars_os() {
        if key.to_str().is_some_and(set_for_tests) {
            cmd.env_remove(&key);
        }
    }
    match cmd.output() {
        Ok(out) if out.status.success() => Ok(()),
        Ok(out) => Err(format!(
            "cargo build failed: {}",
            String::from_utf8_lossy(&out.stderr)
        )),
        Err(e) => Err(format!("cannot run cargo: {e}")),
    }
}

/// Whether cargo or nextest sets the environment variable `key` for a test process (and not the
/// user for a build): the package's own variables, the paths of its binaries, nextest's.
fn set_for_tests(key: &str) -> bool {
    const SET: [&str; 7] = [
        "CARGO_MANIFEST_DIR",
        "CARGO_MANIFEST_PATH",
        "CARGO_CRATE_NAME",
        "CARGO_BIN_NAME",
        "CARGO_PRIMARY_PACKAGE",
        "CARGO_TARGET_TMPDIR",
        "CARGO_RUSTC_CURRENT_DIR",
    ];
    SET.contains(&key)
        || key.starts_with("CARGO_PKG_")
        || key.starts_with("CARGO_BIN_EXE_")
        || key.starts_with("NEXTEST")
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

/// The `y` of the SVG `<text>` element whose text is `text` (plotters' SVG: one element per
/// text, its content on a line of its own); panics when there is none.
pub fn svg_text_y(svg: &str, text: &str) -> f64 {
    let mut rest = svg;
    while let Some(start) = rest.find("<text") {
        let tail = &rest[start..];
        let Some(open_end) = tail.find('>') else {
            break;
        };
        let Some(close) = tail.find("</text>") else {
            break;
        };
        let attributes = &tail[..open_end];
        if tail[open_end + 1..close].trim() == text {
            let y = attributes
                .split(" y=\"")
                .nth(1)
                .and_then(|v| v.split('"').next())
                .and_then(|v| v.parse().ok());
            return y.unwrap_or_else(|| panic!("<text> of {text:?} without a y"));
        }
        rest = &tail[close..];
    }
    panic!("no <text> {text:?} in the SVG")
}
