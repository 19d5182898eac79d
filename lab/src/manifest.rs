//! The provenance of an output folder: `manifest.json`, written last by `arson sweep` and
//! `arson merge`. These are the only wall-clock reads of ARSOn; nothing else in a folder depends
//! on the time or the machine.

use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use serde_json::json;

/// Seconds since the Unix epoch, now (0 if the clock is before it).
pub fn unix_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// What the machine is: host name, logical CPUs, OS and architecture.
pub fn machine() -> serde_json::Value {
    let hostname = std::fs::read_to_string("/etc/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    json!({
        "hostname": hostname,
        "cpus": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    })
}

/// Why a manifest was not written.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The manifest could not be encoded.
    #[error("encoding the manifest: {0}")]
    Encode(#[from] serde_json::Error),
    /// The file could not be written.
    #[error("writing {path}: {source}")]
    Write {
        /// The manifest's path.
        path: String,
        /// What the file system said.
        source: std::io::Error,
    },
}

/// Writes `manifest` as pretty JSON to `out/manifest.json`.
pub fn write_manifest(out: &Path, manifest: &serde_json::Value) -> Result<(), ManifestError> {
    let path = out.join("manifest.json");
    let text = serde_json::to_string_pretty(manifest)?;
    std::fs::write(&path, text + "\n").map_err(|source| ManifestError::Write {
        path: path.display().to_string(),
        source,
    })
}
