//! Reading `arson run --trace` events in tests.

use serde_json::Value;

/// The belief-digest term of the sample a `decision` event took (none at `t = 0` or on a resume),
/// on a grid `grid_a` cells wide: what that sample adds to the digest of every belief holding it.
pub fn sample_term(decision: &Value, grid_a: u64) -> Option<u64> {
    let positive = decision["sample"].as_bool()?;
    let a = decision["cell"]["a"].as_u64()?;
    let b = decision["cell"]["b"].as_u64()?;
    let cell = (b.checked_sub(1)? * grid_a + a.checked_sub(1)?) as u32;
    Some(arson_agents::agent::digest_term(cell, positive))
}

/// The events of the JSON-lines trace at `path`, in order (panics naming the file or the line
/// that cannot be read).
pub fn events(path: &std::path::Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// `arson run ARGS --transport TRANSPORT --json --trace TRACE` (a fresh experiment name for a
/// multi-process engine, checked to leave nothing in shared memory): its JSON and its events.
pub fn traced(args: &[&str], transport: &str, trace: &std::path::Path) -> (Value, Vec<Value>) {
    let json = crate::programs::Programs::checkout().run(args, transport, Some(trace));
    (json, events(trace))
}
