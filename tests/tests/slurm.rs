//! `arson sweep --slurm` on a real Slurm: a one-node cluster of Debian's slurmctld, slurmd and
//! munge, made by the test in its own folder (its own munge socket and key, its own
//! `slurm.conf` with `ProctrackType=proctrack/linuxproc` and `TaskPlugin=task/none`, free
//! ports, the node's CPUs) and stopped when the test ends. `scripts/test.sh` installs the
//! packages. Needs root (the daemons run as root, as in CI).
//!
//! A sweep submitted as 4 array tasks and a merge job gives the `summary.csv` of the same sweep
//! on one machine, in-process and as agent processes; a sweep whose task 3 is cancelled (`scancel`) is named by the merge job, and
//! `--slurm 4 --resume` completes it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use arson_tests::ipc::{Guard, eventually};

/// A sweep of 8 jobs (2 cells x 2 policies x 2 agent counts).
const SWEEP: &str = "runs = 30\nseed = 5\npolicies = [\"random\", \"greedy\"]\n[base]\ngrid = \"6x6\"\n[axes]\nptp = [0.6, 0.9]\nagents = [1, 2]\n";

fn path(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// A free TCP port on loopback (bound, then released for the daemon).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A one-node cluster of the test's own; its daemons are killed when it is dropped.
struct Cluster {
    conf: PathBuf,
    _daemons: Vec<Guard>,
}

impl Cluster {
    fn start(dir: &Path) -> Self {
        let uid = std::fs::read_to_string("/proc/self/status")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("Uid:"))
                    .and_then(|l| l.split_whitespace().nth(2).map(str::to_string))
            })
            .unwrap_or_default();
        assert_eq!(
            uid, "0",
            "the Slurm test needs root (its daemons run as root)"
        );
        for program in [
            "munged",
            "mungekey",
            "slurmctld",
            "slurmd",
            "sbatch",
            "squeue",
        ] {
            let found = Command::new("sh")
                .args(["-c", &format!("command -v {program}")])
                .stdout(Stdio::null())
                .status()
                .is_ok_and(|s| s.success());
            assert!(
                found,
                "{program} is not installed: scripts/test.sh installs Debian's slurmctld, \
                 slurmd, slurm-client and munge"
            );
        }
        let state = |name: &str| {
            let d = dir.join(name);
            std::fs::create_dir_all(&d).unwrap_or_else(|e| panic!("{e}"));
            d
        };
        let (munge, run, spool_ctld, spool_d, log) = (
            state("munge"),
            state("run"),
            state("spool-ctld"),
            state("spool-d"),
            state("log"),
        );
        let key = munge.join("munge.key");
        let made = Command::new("mungekey")
            .args(["-c", "-b", "1024", "-k", path(&key)])
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(made.status.success(), "mungekey: {}", text(&made));
        let socket = run.join("munge.socket");
        let mut munged = Command::new("munged");
        munged.args([
            "-F",
            "-f",
            &format!("--socket={}", path(&socket)),
            &format!("--key-file={}", path(&key)),
            &format!("--log-file={}", path(&log.join("munged.log"))),
            &format!("--pid-file={}", path(&run.join("munged.pid"))),
            &format!("--seed-file={}", path(&munge.join("seed"))),
        ]);
        munged.stdout(Stdio::null()).stderr(Stdio::null());
        let mut daemons = vec![Guard::spawn(munged)];
        assert!(
            eventually(Duration::from_secs(20), || socket.exists()),
            "munged made no socket"
        );
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map(|h| h.trim().to_string())
            .unwrap_or_else(|e| panic!("{e}"));
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=arsontest\n\
                 SlurmctldHost={host}(127.0.0.1)\n\
                 SlurmctldPort={ctld}\n\
                 SlurmdPort={slurmd}\n\
                 AuthType=auth/munge\n\
                 AuthInfo=socket={socket}\n\
                 CredType=cred/munge\n\
                 ProctrackType=proctrack/linuxproc\n\
                 TaskPlugin=task/none\n\
                 SelectType=select/cons_tres\n\
                 SelectTypeParameters=CR_Core\n\
                 SlurmUser=root\n\
                 SlurmdUser=root\n\
                 StateSaveLocation={spool_ctld}\n\
                 SlurmdSpoolDir={spool_d}\n\
                 SlurmctldPidFile={run}/slurmctld.pid\n\
                 SlurmdPidFile={run}/slurmd.pid\n\
                 SlurmctldLogFile={log}/slurmctld.log\n\
                 SlurmdLogFile={log}/slurmd.log\n\
                 AccountingStorageType=accounting_storage/none\n\
                 JobCompType=jobcomp/none\n\
                 JobAcctGatherType=jobacct_gather/none\n\
                 MpiDefault=none\n\
                 ReturnToService=2\n\
                 SchedulerParameters=sched_interval=2,bf_interval=1\n\
                 MinJobAge=3600\n\
                 NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN\n\
                 PartitionName=arson Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n",
                ctld = free_port(),
                slurmd = free_port(),
                socket = path(&socket),
                spool_ctld = path(&spool_ctld),
                spool_d = path(&spool_d),
                run = path(&run),
                log = path(&log),
            ),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        for daemon in ["slurmctld", "slurmd"] {
            let mut cmd = Command::new(daemon);
            cmd.args(["-D", "-f", path(&conf)])
                .env("SLURM_CONF", &conf)
                .stdout(Stdio::null())
                .stderr(Stdio::null());
            daemons.push(Guard::spawn(cmd));
        }
        let cluster = Self {
            conf,
            _daemons: daemons,
        };
        let idle = eventually(Duration::from_secs(60), || {
            cluster
                .command("sinfo", &["-h", "-o", "%T"])
                .output()
                .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        assert!(
            idle,
            "the node did not come up: {}",
            std::fs::read_to_string(log.join("slurmctld.log")).unwrap_or_default()
        );
        cluster
    }

    /// A Slurm client command of this cluster.
    fn command(&self, program: &str, args: &[&str]) -> Command {
        let mut cmd = Command::new(program);
        cmd.args(args).env("SLURM_CONF", &self.conf);
        cmd
    }

    /// `arson` with this cluster's configuration.
    fn arson(&self, args: &[&str]) -> Output {
        arson_tests::ipc::arson_command()
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .output()
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Whether jobs `ids` have all left the queue (at most `bound`).
    fn wait_gone(&self, ids: &[u64], bound: Duration) -> bool {
        let list = ids.iter().map(u64::to_string).collect::<Vec<_>>().join(",");
        eventually(bound, || {
            self.command("squeue", &["-h", "-j", &list, "-o", "%i"])
                .output()
                .is_ok_and(|o| o.status.success() && o.stdout.iter().all(u8::is_ascii_whitespace))
        })
    }
}

/// Submits the sweep `file` into `out` with `--slurm 4` and `extra`: the array and merge
/// job ids.
fn submit(cluster: &Cluster, file: &Path, out: &Path, extra: &[&str]) -> (u64, u64) {
    let mut args = vec!["sweep", path(file), "--out", path(out), "--slurm", "4"];
    args.extend_from_slice(extra);
    job_ids(&cluster.arson(&args))
}

/// Waits (bounded) for both jobs to leave the queue.
fn finish(cluster: &Cluster, (array, merge): (u64, u64)) {
    assert!(
        cluster.wait_gone(&[array, merge], Duration::from_secs(300)),
        "jobs {array} and {merge} did not end"
    );
}

/// The array and merge job ids `arson sweep --slurm` printed.
fn job_ids(out: &Output) -> (u64, u64) {
    let printed = text(out);
    assert!(out.status.success(), "{printed}");
    let number_after = |word: &str| -> u64 {
        printed
            .split(word)
            .nth(1)
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no {word:?} id in {printed}"))
    };
    (number_after("array job "), number_after("merge job "))
}

#[test]
fn a_sweep_on_slurm_equals_one_machines_and_a_cancelled_task_is_named_and_resumed() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let dir = tmp.path();
    let cluster = Cluster::start(&dir.join("cluster"));
    let file = dir.join("s.toml");
    std::fs::write(&file, SWEEP).unwrap_or_else(|e| panic!("{e}"));
    let whole = dir.join("whole");
    let one = cluster.arson(&["sweep", path(&file), "--out", path(&whole), "--quiet"]);
    assert!(one.status.success(), "{}", text(&one));
    let summary = |d: &Path| std::fs::read_to_string(d.join("summary.csv")).unwrap_or_default();

    // The whole sweep as 4 tasks, in units of 10 runs (24 units).
    let shared = dir.join("shared");
    finish(
        &cluster,
        submit(&cluster, &file, &shared, &["--chunk-runs", "10"]),
    );
    let merged = std::fs::read_to_string(shared.join("slurm/merge.out")).unwrap_or_default();
    assert_eq!(summary(&shared), summary(&whole), "merge job: {merged}");
    for t in 1..=4 {
        assert!(
            shared.join(format!("slurm/task-{t}.out")).exists(),
            "task {t}'s log"
        );
    }

    // The process swarm: every task's jobs run as agent processes, the tasks side by side on
    // the node (each experiment in a slot of its own).
    let ipc_whole = dir.join("ipc-whole");
    let one = cluster.arson(&[
        "sweep",
        path(&file),
        "--out",
        path(&ipc_whole),
        "--transport",
        "ipc",
        "--quiet",
    ]);
    assert!(one.status.success(), "{}", text(&one));
    let ipc = dir.join("ipc");
    finish(
        &cluster,
        submit(&cluster, &file, &ipc, &["--transport", "ipc"]),
    );
    let merged = std::fs::read_to_string(ipc.join("slurm/merge.out")).unwrap_or_default();
    assert_eq!(summary(&ipc), summary(&ipc_whole), "merge job: {merged}");

    // Held, task 3 cancelled, released: the merge job names task 3 and fails.
    let failing = dir.join("failing");
    let (array, merge) = submit(&cluster, &file, &failing, &["--sbatch-arg=--hold"]);
    let cancelled = cluster
        .command("scancel", &[&format!("{array}_3")])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(cancelled.status.success(), "scancel: {}", text(&cancelled));
    let released = cluster
        .command("scontrol", &["release", &format!("{array},{merge}")])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(released.status.success(), "scontrol: {}", text(&released));
    finish(&cluster, (array, merge));
    let report = std::fs::read_to_string(failing.join("slurm/merge.out")).unwrap_or_default();
    assert!(report.contains("Slurm task 3 of 4"), "{report}");
    assert!(!report.contains("Slurm task 1 of 4"), "{report}");
    assert!(!failing.join("summary.csv").exists());

    // Without --resume a second submission is refused; with it, it runs only task 3's share.
    let refused = cluster.arson(&[
        "sweep",
        path(&file),
        "--out",
        path(&failing),
        "--slurm",
        "4",
    ]);
    assert_eq!(refused.status.code(), Some(2), "{}", text(&refused));
    finish(&cluster, submit(&cluster, &file, &failing, &["--resume"]));
    assert_eq!(summary(&failing), summary(&whole));
    let ran: u64 = arson_lab_records(&failing)
        .iter()
        .filter(|r| r["shard"] == "2/4")
        .filter_map(|r| r["units_run"].as_u64())
        .sum();
    assert_eq!(
        ran, 2,
        "task 3's two jobs, run once (in the resumed submission)"
    );
    let others: u64 = arson_lab_records(&failing)
        .iter()
        .filter(|r| r["shard"] != "2/4")
        .filter_map(|r| r["units_run"].as_u64())
        .sum();
    assert_eq!(others, 6, "the other tasks' jobs, each run once");
    drop(cluster);
}

/// The records of the processes that ran parts of the sweep in `out`.
fn arson_lab_records(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_dir(out.join("shards"))
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
        .map(|e| {
            serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap_or_default())
                .unwrap_or_else(|e| panic!("{e}"))
        })
        .collect()
}
