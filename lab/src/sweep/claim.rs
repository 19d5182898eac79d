//! Claims on a sweep's units of work in an output folder that several processes share (shards
//! on one host or on several, over a network file system).
//!
//! Before it runs a unit, a process creates the unit's claim `jobs/job-NNNNNN[.runs-F-E].claim`
//! exclusively (`O_EXCL`: of two processes one creates it, the other finds it), naming itself:
//! host, boot, process id and start. It removes the claim once the unit's file is written, or
//! when it stops early. A unit claimed by another live process is not run twice: the second
//! process leaves it and says who holds it. A claim whose process is known to be gone (on this
//! host, since the same boot: no such process any more, or another one of that id; or a boot
//! before this one) is stale, the trace of a process killed before it could remove it, and is
//! taken over. Of a claim from another host nothing can be known from here: it holds until its
//! file is removed by hand (the refusal names it).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::Unit;
use super::host::{host_name, writer_tag};
use super::store::{StoreError, unit_path};

/// Who holds a claim.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Holder {
    /// Its host's name.
    pub host: String,
    /// Its host's boot (Linux's `boot_id`; empty elsewhere).
    pub boot_id: String,
    /// Its process id.
    pub pid: u32,
    /// When its process started, in clock ticks since the boot (Linux; 0 elsewhere): tells a
    /// process from a later one given the same id.
    pub process_start: u64,
    /// When it claimed, Unix seconds.
    pub since_unix_s: f64,
}

impl Holder {
    /// This process.
    pub fn this_process() -> Self {
        let pid = std::process::id();
        Self {
            host: host_name(),
            boot_id: boot_id(),
            pid,
            process_start: process_start(pid).unwrap_or(0),
            since_unix_s: crate::manifest::unix_s(),
        }
    }

    /// Whether its process is known to be gone (see the module's documentation).
    pub fn is_gone(&self) -> bool {
        if self.host != host_name() || self.boot_id.is_empty() {
            return false;
        }
        if self.boot_id != boot_id() {
            return true;
        }
        match process_start(self.pid) {
            None => true,
            Some(start) => self.process_start != 0 && start != self.process_start,
        }
    }

    /// How it reads in a message.
    pub fn describe(&self) -> String {
        format!(
            "process {} on host {} (since Unix time {:.0})",
            self.pid, self.host, self.since_unix_s
        )
    }
}

fn boot_id() -> String {
    std::fs::read_to_string("/proc/sys/kernel/random/boot_id")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// Field 22 of `/proc/PID/stat` (the start in ticks since boot), `None` when there is no such
/// process.
fn process_start(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let after = stat.rsplit_once(')')?.1;
    after.split_whitespace().nth(19)?.parse().ok()
}

/// A claim this process holds; removed when dropped.
#[derive(Debug)]
pub struct Claim {
    path: PathBuf,
}

impl Drop for Claim {
    fn drop(&mut self) {
        if let Err(e) = std::fs::remove_file(&self.path)
            && e.kind() != std::io::ErrorKind::NotFound
        {
            tracing::warn!("cannot remove the claim {}: {e}", self.path.display());
        }
    }
}

/// What claiming a unit gave.
#[derive(Debug)]
pub enum Claimed {
    /// The unit is this process's to run.
    Mine(Claim),
    /// Another process holds it; the claim's file.
    Held(Holder, PathBuf),
}

/// The claim file of `unit` in `out`.
pub fn claim_path(out: &Path, unit: &Unit) -> PathBuf {
    unit_path(out, unit).with_extension("claim")
}

fn io(path: &Path, e: &std::io::Error) -> StoreError {
    StoreError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// How long a claim just created by another process may stay empty (its holder not yet
/// written) before it is read as held by an unknown process.
const EMPTY_CLAIM_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// Claims `unit` in `out` for this process (see the module's documentation).
pub fn claim(out: &Path, unit: &Unit) -> Result<Claimed, StoreError> {
    let path = claim_path(out, unit);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
    }
    let me = Holder::this_process();
    let text = serde_json::to_vec(&me).map_err(|e| StoreError::Mismatch(e.to_string()))?;
    // Each pass either creates the claim, finds it held, or removes a stale one (at most a
    // few passes: a stale claim is removed once).
    for _ in 0..4 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut file) => {
                file.write_all(&text).map_err(|e| io(&path, &e))?;
                return Ok(Claimed::Mine(Claim { path }));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(io(&path, &e)),
        }
        let Some(holder) = read_holder(&path)? else {
            // Removed in the meantime: try again.
            continue;
        };
        if !holder.is_gone() {
            return Ok(Claimed::Held(holder, path));
        }
        take_over(&path, &holder)?;
    }
    Err(StoreError::Mismatch(format!(
        "{}: the claim kept changing hands; run again",
        path.display()
    )))
}

/// The holder of the claim at `path`; `None` when there is no claim any more. A claim its
/// creator has not written yet is waited for (at most [`EMPTY_CLAIM_WAIT`]).
fn read_holder(path: &Path) -> Result<Option<Holder>, StoreError> {
    let deadline = std::time::Instant::now() + EMPTY_CLAIM_WAIT;
    loop {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(path, &e)),
        };
        if let Ok(holder) = serde_json::from_slice::<Holder>(&bytes) {
            return Ok(Some(holder));
        }
        if std::time::Instant::now() >= deadline {
            return Err(StoreError::Mismatch(format!(
                "{} is not a claim this arson can read (remove it if no process runs that unit)",
                path.display()
            )));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Removes the stale claim of `holder` at `path`: moved aside under this process's name first,
/// so that of two processes taking it over one does; if what was moved is not that claim (a
/// live one made in between), it is put back.
fn take_over(path: &Path, holder: &Holder) -> Result<(), StoreError> {
    let mut aside = path.as_os_str().to_owned();
    aside.push(format!(".stale-{}", writer_tag()));
    let aside = PathBuf::from(aside);
    match std::fs::rename(path, &aside) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(path, &e)),
    }
    let moved = std::fs::read(&aside)
        .ok()
        .and_then(|b| serde_json::from_slice::<Holder>(&b).ok());
    if moved.as_ref() == Some(holder) {
        tracing::warn!(
            "{}: taking over the claim of {}, which is gone",
            path.display(),
            holder.describe()
        );
        std::fs::remove_file(&aside).map_err(|e| io(&aside, &e))?;
        return Ok(());
    }
    // Put back what was moved (a link fails where a claim exists again: then both stay).
    let restored = std::fs::hard_link(&aside, path);
    std::fs::remove_file(&aside).map_err(|e| io(&aside, &e))?;
    if let Err(e) = restored
        && e.kind() != std::io::ErrorKind::AlreadyExists
    {
        return Err(io(path, &e));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(job: usize) -> Unit {
        Unit {
            job,
            first_run: 0,
            runs: 10,
            whole: true,
        }
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("arson-claim-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_claim_is_held_until_dropped_and_then_free() {
        let dir = temp_dir("held");
        let first = claim(&dir, &unit(3)).unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(first, Claimed::Mine(_)));
        // This process itself is alive: its claim holds against a second claimant.
        match claim(&dir, &unit(3)).unwrap_or_else(|e| panic!("{e}")) {
            Claimed::Held(holder, path) => {
                assert_eq!(holder.pid, std::process::id());
                assert_eq!(path, claim_path(&dir, &unit(3)));
            }
            Claimed::Mine(_) => panic!("claimed twice"),
        }
        drop(first);
        assert!(!claim_path(&dir, &unit(3)).exists());
        assert!(matches!(
            claim(&dir, &unit(3)).unwrap_or_else(|e| panic!("{e}")),
            Claimed::Mine(_)
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_claim_of_a_process_that_is_gone_is_taken_over() {
        let dir = temp_dir("stale");
        let path = claim_path(&dir, &unit(1));
        std::fs::create_dir_all(path.parent().unwrap_or(&dir)).unwrap_or_else(|e| panic!("{e}"));
        // A child that has exited: its id names no process (or a later one, of another start).
        let mut child = std::process::Command::new("true")
            .spawn()
            .unwrap_or_else(|e| panic!("{e}"));
        let pid = child.id();
        let start = process_start(pid).unwrap_or(1);
        child.wait().unwrap_or_else(|e| panic!("{e}"));
        let gone = Holder {
            pid,
            process_start: start,
            ..Holder::this_process()
        };
        assert!(gone.is_gone());
        std::fs::write(&path, serde_json::to_vec(&gone).unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(matches!(
            claim(&dir, &unit(1)).unwrap_or_else(|e| panic!("{e}")),
            Claimed::Mine(_)
        ));
        // Another host's claim is never taken.
        let elsewhere = Holder {
            host: "another-host".into(),
            ..gone
        };
        assert!(!elsewhere.is_gone());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
