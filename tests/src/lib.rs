//! Helpers shared by ARSOn's integration tests.
//!
//! - [`exact`]: expected search times derived by hand (not by the engine) for the policies whose
//!   paths are fixed in advance, against which the Monte Carlo means are checked.
//! - [`arson_bin`]: where the `arson` binary under test is.

pub mod exact;

use std::path::PathBuf;

/// The `arson` binary: `$ARSON_BIN` if set, else the one cargo built beside this test executable.
pub fn arson_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("ARSON_BIN") {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().unwrap_or_default();
    // target/<profile>/deps/<test> -> target/<profile>/arson
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .map(PathBuf::from)
        .unwrap_or_default();
    let bin = dir.join(format!("arson{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "the arson binary is not at {}: run `cargo build --bins` first or set ARSON_BIN",
        bin.display()
    );
    bin
}
