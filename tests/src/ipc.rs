//! Helpers for tests that start real `arson` and `arson-agent` processes.

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Output};
use std::time::{Duration, Instant};

use crate::{agent_bin, arson_bin};

/// A unique experiment name for one test: its tag, this process's id and a counter.
pub fn unique_name(tag: &str) -> String {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::SeqCst);
    let mut name = format!("t{}-{n}-{tag}", std::process::id());
    name.truncate(arson_transport::services::MAX_EXPERIMENT_NAME_LEN);
    name
}

/// `arson` with the real agent binary of this checkout.
pub fn arson_command() -> Command {
    let mut cmd = Command::new(arson_bin());
    cmd.env("ARSON_AGENT_BIN", agent_bin());
    cmd
}

/// Runs `arson` to completion and returns its output.
pub fn arson_output(args: &[&str]) -> Output {
    arson_command()
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start arson: {e}"))
}

/// A new experiment secret at `path`, made by `arson keygen` (as a user makes one).
pub fn new_secret(path: &std::path::Path) -> PathBuf {
    let Some(text) = path.to_str() else {
        panic!("not UTF-8: {}", path.display())
    };
    let out = arson_output(&["keygen", "--out", text]);
    assert!(
        out.status.success(),
        "arson keygen: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    path.to_path_buf()
}

/// A child process that is killed and reaped when the guard drops.
#[derive(Debug)]
pub struct Guard(pub Child);

impl Guard {
    /// Starts `cmd`.
    pub fn spawn(mut cmd: Command) -> Self {
        Guard(
            cmd.spawn()
                .unwrap_or_else(|e| panic!("cannot start {cmd:?}: {e}")),
        )
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.0.id()
    }

    /// Waits at most `bound` for it to exit.
    pub fn wait_for(&mut self, bound: Duration) -> Option<ExitStatus> {
        wait_for_exit(&mut self.0, bound)
    }
}

impl Guard {
    /// Waits at most `bound` for a child started with piped output (`arson run --json`) to
    /// succeed and returns its standard output as JSON; panics with its standard error, naming
    /// `what`, when it fails or does not end. Both pipes are read while it runs, so a large
    /// output cannot block it.
    pub fn finished_json(self, bound: Duration, what: &str) -> serde_json::Value {
        self.finished_json_and_log(bound, what).0
    }

    /// [`Guard::finished_json`], with the child's standard error.
    pub fn finished_json_and_log(
        mut self,
        bound: Duration,
        what: &str,
    ) -> (serde_json::Value, String) {
        fn drain(
            pipe: Option<impl std::io::Read + Send + 'static>,
        ) -> std::thread::JoinHandle<String> {
            std::thread::spawn(move || {
                let mut text = String::new();
                if let Some(mut p) = pipe {
                    let _ = p.read_to_string(&mut text);
                }
                text
            })
        }
        let out = drain(self.0.stdout.take());
        let err = drain(self.0.stderr.take());
        let status = self.wait_for(bound);
        if status.is_none() {
            // Killed, so that the readers see the pipes close.
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
        let stdout = out.join().unwrap_or_default();
        let stderr = err.join().unwrap_or_default();
        assert!(
            status.is_some_and(|s| s.success()),
            "{what}: {status:?} (None: still running after {bound:?})\n{stderr}"
        );
        let json =
            serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{what}: {e}: {stdout}"));
        (json, stderr)
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Waits at most `bound` for `child` to exit.
pub fn wait_for_exit(child: &mut Child, bound: Duration) -> Option<ExitStatus> {
    let start = Instant::now();
    loop {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        if start.elapsed() > bound {
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Polls `condition` every 5 ms for at most `bound`; whether it became true.
pub fn eventually(bound: Duration, mut condition: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() <= bound {
        if condition() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    condition()
}

/// Process ids whose parent is `parent` (from `/proc`).
pub fn children_of(parent: u32) -> Vec<u32> {
    let mut pids = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return pids;
    };
    for e in entries.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...; comm may hold spaces, so split after the last ')'.
        let after = stat.rsplit_once(')').map(|(_, rest)| rest).unwrap_or("");
        let mut fields = after.split_whitespace();
        let state = fields.next();
        let ppid = fields.next().and_then(|p| p.parse::<u32>().ok());
        if ppid == Some(parent) && state != Some("Z") {
            pids.push(pid);
        }
    }
    pids.sort_unstable();
    pids
}

/// Whether process `pid` exists and is not a zombie.
pub fn is_running(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => {
            stat.rsplit_once(')')
                .and_then(|(_, r)| r.split_whitespace().next())
                != Some("Z")
        }
        Err(_) => false,
    }
}

/// Sends SIGKILL to `pid`.
pub fn kill_9(pid: u32) {
    let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
}

/// Files of experiment `name` left in shared memory or its iceoryx2 folder (iceoryx2's
/// persistent management file aside).
pub fn leftovers(name: &str) -> Vec<PathBuf> {
    match arson_transport::ipc::Experiment::new(name) {
        Ok(exp) => exp.leftovers(),
        Err(_) => Vec::new(),
    }
}

/// Whether iceoryx2's management file of experiment `name` (its counter of node ids,
/// `/dev/shm/<name>.<hash>_node.<...>global_mgmt`) is still there. Regression (issue 14): every
/// experiment name left one behind, so unique names piled up in `/dev/shm`.
pub fn management_file_left(name: &str) -> bool {
    std::fs::read_dir("/dev/shm").is_ok_and(|entries| {
        entries.flatten().any(|e| {
            let file = e.file_name().to_string_lossy().to_string();
            arson_transport::services::belongs_to(&file, name) && file.ends_with("global_mgmt")
        })
    })
}

/// Whether the lock file of experiment `name` is still there (regression, issue 14: lock files
/// were never removed; 223 had piled up).
pub fn lock_file_left(name: &str) -> bool {
    std::path::Path::new(&format!(
        "{}/{name}.lock",
        arson_orchestrator::engine::ipc::LOCK_DIR
    ))
    .exists()
}

/// The `runs` array of an `arson run --json` output.
pub fn runs_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "arson failed ({}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("not JSON: {e}"));
    v["runs"].clone()
}

/// A shell script in `dir` that starts the real agent after overwriting 8 bytes of its own
/// journal (when it has one: a restart) at byte `seek`, a shell arithmetic expression of the
/// journal's `size` (e.g. `size / 2`), saying `corrupted PATH` on stderr.
pub fn corrupting_agent(dir: &std::path::Path, seek: &str) -> PathBuf {
    let wrapper = dir.join(format!(
        "corrupting-agent-{}.sh",
        seek.replace(['/', ' ', '*', '-', '+'], "_")
    ));
    let script = format!(
        "#!/bin/sh\ndir=\"\"; uav=\"\"; prev=\"\"\nfor a in \"$@\"; do\n  \
         [ \"$prev\" = --journal-dir ] && dir=\"$a\"\n  [ \"$prev\" = --uav-id ] && uav=\"$a\"\n  \
         prev=\"$a\"\ndone\nf=\"$dir/uav-$uav.journal\"\nif [ -s \"$f\" ]; then\n  \
         size=$(stat -c %s \"$f\")\n  printf '\\377\\377\\377\\377\\377\\377\\377\\377' | \
         dd of=\"$f\" bs=1 seek=$(({seek})) conv=notrunc status=none\n  \
         echo \"corrupted $f\" >&2\nfi\nexec {} \"$@\"\n",
        agent_bin().display()
    );
    std::fs::write(&wrapper, script).unwrap_or_else(|e| panic!("{e}"));
    let status = Command::new("chmod")
        .arg("+x")
        .arg(&wrapper)
        .status()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(status.success(), "chmod +x {}", wrapper.display());
    wrapper
}

/// The `arson run` flags of the kills-and-restarts check (faults and Zenoh tests): `policy` on
/// 16x16 with four UAVs over two runs, UAV 1 killed at 60 s and 240 s and UAV 2 at 120 s, each
/// back 90 s later.
pub fn kills_and_restarts(policy: &str) -> Vec<&str> {
    vec![
        "--policy",
        policy,
        "--agents",
        "4",
        "--grid",
        "16x16",
        "--runs",
        "2",
        "--seed",
        "5",
        "--ptp",
        "0.6",
        "--pfp",
        "0.15",
        "--kill",
        "1@60s,2@120s,1@240s",
        "--restart-after",
        "90s",
    ]
}
