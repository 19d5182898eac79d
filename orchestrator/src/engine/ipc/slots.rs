//! Experiment names: the lock that claims one, and the removal of what dead processes of it left.

use std::fs::File;
use std::path::PathBuf;

use arson_transport::ipc::Experiment;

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
/// Its file is removed when the claim ends normally (a killed orchestrator leaves it; the next
/// claim of the name takes it over).
#[derive(Debug)]
pub(super) struct NameLock {
    path: PathBuf,
    file: File,
}

impl Drop for NameLock {
    fn drop(&mut self) {
        // Removed while still locked (the file closes after this): a process that opened the
        // old file before the removal and locks it after sees, by its inode, that it no longer
        // holds the name's file, and tries again.
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

/// Whether `file` is the file now at `path` (same device and inode).
fn is_file_at(file: &File, path: &std::path::Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(held), Ok(now)) => held.dev() == now.dev() && held.ino() == now.ino(),
        _ => false,
    }
}

/// Claims `name`: `None` if another live process holds it.
pub(super) fn lock_name(name: &str) -> Result<Option<NameLock>, IpcError> {
    let path = PathBuf::from(format!("{LOCK_DIR}/{name}.lock"));
    let lock_err = |e: std::io::Error| IpcError::Lock {
        path: path.clone(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(LOCK_DIR).map_err(lock_err)?;
    // A claim ending between this open and the lock removes the file: then open again. Each
    // retry follows the end of another process's claim, so a few always suffice.
    for _ in 0..64 {
        let file = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(lock_err)?;
        match file.try_lock() {
            Ok(()) if is_file_at(&file, &path) => {
                return Ok(Some(NameLock { path, file }));
            }
            Ok(()) => continue,
            Err(std::fs::TryLockError::WouldBlock) => return Ok(None),
            Err(std::fs::TryLockError::Error(e)) => return Err(lock_err(e)),
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_is_exclusive_and_its_file_goes_with_it() {
        let name = format!("unit-lock{}", std::process::id());
        let path = PathBuf::from(format!("{LOCK_DIR}/{name}.lock"));
        let first = lock_name(&name).unwrap_or_else(|e| panic!("{e}"));
        assert!(first.is_some());
        assert!(path.exists());
        assert!(lock_name(&name).unwrap_or_else(|e| panic!("{e}")).is_none());
        drop(first);
        assert!(!path.exists(), "{} is left", path.display());
        let again = lock_name(&name).unwrap_or_else(|e| panic!("{e}"));
        assert!(again.is_some());
        drop(again);
        assert!(!path.exists());
    }

    /// A file opened before the claim ended is not a claim once it is removed.
    #[test]
    fn a_lock_on_a_removed_file_is_not_a_claim() {
        let name = format!("unit-lock-gone{}", std::process::id());
        let path = PathBuf::from(format!("{LOCK_DIR}/{name}.lock"));
        std::fs::create_dir_all(LOCK_DIR).unwrap_or_else(|e| panic!("{e}"));
        let stale = File::create(&path).unwrap_or_else(|e| panic!("{e}"));
        std::fs::remove_file(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!is_file_at(&stale, &path));
        let claim = lock_name(&name).unwrap_or_else(|e| panic!("{e}"));
        assert!(claim.is_some());
        drop(claim);
    }
}
