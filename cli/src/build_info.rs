//! What this binary is: its version and the commit it was built from (`build.rs`), for
//! `--version`, every JSON output and every manifest.

use serde_json::{Value, json};

/// The crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The commit the binary was built from (`unknown` outside a git checkout).
pub const COMMIT: &str = env!("ARSON_GIT_COMMIT");

/// Whether tracked files differed from [`COMMIT`] when it was built.
pub const DIRTY: bool = const_str_eq(env!("ARSON_GIT_DIRTY"), "true");

/// `--version`'s text: `0.1.0 (commit 0123abcd..., modified)`.
pub const LONG_VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (commit ",
    env!("ARSON_GIT_COMMIT"),
    ", tracked files modified: ",
    env!("ARSON_GIT_DIRTY"),
    ")"
);

const fn const_str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The provenance every JSON document and manifest carries.
pub fn provenance() -> Value {
    json!({"version": VERSION, "git_commit": COMMIT, "git_dirty": DIRTY})
}

/// `value` as pretty JSON with the binary's provenance under `arson` (objects only; anything
/// else is wrapped as `{"arson": ..., "result": value}`), ending in a newline.
pub fn stamped_json<T: serde::Serialize>(value: &T) -> Result<String, serde_json::Error> {
    let mut v = serde_json::to_value(value)?;
    match &mut v {
        Value::Object(map) => {
            map.insert("arson".into(), provenance());
        }
        _ => v = json!({"arson": provenance(), "result": v}),
    }
    let mut text = serde_json::to_string_pretty(&v)?;
    text.push('\n');
    Ok(text)
}
