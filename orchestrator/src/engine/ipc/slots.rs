//! Experiment names: the lock that claims one, and the removal of what dead processes of it left.

use std::fs::File;
use std::path::PathBuf;

use arson_protocol::transport::Experiment;

use super::options::IpcError;

/// Folder of the experiment-name lock files.
pub const LOCK_DIR: &str = "/tmp/arson-ipc";

/// Removes what dead processes of `experiment` left: through iceoryx2 first, then (with `wipe`,
/// only while no process of the experiment runs) whatever files are still there.
pub(super) fn clean(experiment: &Experiment, what: &str, wipe: bool) {
    match experiment.remove_dead_nodes() {
        Ok(names) if names.is_empty() => {}
        Ok(names) => tracing::info!(
            experiment = experiment.name(),
            nodes = ?names,
            "removed what {what}"
        ),
        Err(e) => tracing::info!(
            experiment = experiment.name(),
            "iceoryx2 could not remove what {what}: {e}"
        ),
    }
    if !wipe {
        return;
    }
    let wiped = experiment.wipe();
    if wiped > 0 {
        tracing::info!(
            experiment = experiment.name(),
            files = wiped,
            "removed stale files {what}"
        );
    }
}

/// An exclusive claim on an experiment name, held for the fleet's life (released if it dies).
#[derive(Debug)]
pub(super) struct NameLock {
    _file: File,
}

pub(super) fn lock_name(name: &str) -> Result<Option<NameLock>, IpcError> {
    let path = PathBuf::from(format!("{LOCK_DIR}/{name}.lock"));
    let lock_err = |e: std::io::Error| IpcError::Lock {
        path: path.clone(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(LOCK_DIR).map_err(lock_err)?;
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(lock_err)?;
    match file.try_lock() {
        Ok(()) => Ok(Some(NameLock { _file: file })),
        Err(std::fs::TryLockError::WouldBlock) => Ok(None),
        Err(std::fs::TryLockError::Error(e)) => Err(lock_err(e)),
    }
}
