//! The options of `arson sweep` (defined once: the sweep command and its Slurm submission read
//! them).

use std::path::PathBuf;

use clap::Args;

use arson_orchestrator::engine::ipc::AgentCommand;

/// Options of `arson sweep`.
#[derive(Debug, Default, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML): `runs`, `seed`, `policies`, `[base]`, `[axes]`.
    #[arg(value_name = "FILE.toml")]
    pub file: PathBuf,
    /// Output folder (required unless --dry-run). Any number of processes may share it, on one
    /// host or several (a network file system): each runs only units no other one holds.
    #[arg(long, value_name = "DIR", required_unless_present = "dry_run")]
    pub out: Option<PathBuf>,
    /// Print every unit of work (job number, axis values, policy, runs) and the totals, then
    /// stop: nothing is run or written.
    #[arg(long)]
    pub dry_run: bool,
    /// Engine for every job: inproc or ipc [default: the file's, else inproc].
    #[arg(long, value_name = "NAME")]
    pub transport: Option<String>,
    /// Runs per job instead of the file's `runs` (e.g. 10 for a smoke test; another sweep:
    /// its jobs never mix with the file's own in one folder).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub runs: Option<i64>,
    /// The seed instead of the file's `seed`, 0 to 2^64 - 1.
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = arson_orchestrator::config::parse_seed)]
    pub seed: Option<u64>,
    /// Set an `arson run` option of every job over the file's `[base]`, e.g. --set grid=10x10
    /// (repeatable; not an axis of the sweep).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Run only the units not yet complete in DIR.
    #[arg(long)]
    pub resume: bool,
    /// Run only shard i of n, numbered from 0 (the units whose number is i modulo n), e.g. 0/4.
    #[arg(long, value_name = "i/n", conflicts_with = "task")]
    pub shard: Option<String>,
    /// Run only task t of n, numbered from 1 as Slurm's array ids (--array=1-n): shard t-1 of
    /// n, e.g. --task $SLURM_ARRAY_TASK_ID/4.
    #[arg(long, value_name = "t/n")]
    pub task: Option<String>,
    /// Split each job into units of at most R runs (run i keeps its seed; the units of a job
    /// together are the job), so that a few large jobs spread over many shards.
    #[arg(long, value_name = "R")]
    pub chunk_runs: Option<u64>,
    /// Worker threads of the in-process engine, 1 to 1024 [default: one per CPU] (a Slurm
    /// task's: $SLURM_CPUS_PER_TASK).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Submit the sweep to Slurm as an array job of TASKS tasks (each `--task t/TASKS` into
    /// --out, a folder every node reaches) and a merge job after them; print their ids.
    #[arg(long, value_name = "TASKS")]
    pub slurm: Option<usize>,
    /// With --slurm: an option for both jobs' #SBATCH lines, e.g. --sbatch-arg=--partition=big
    /// or --sbatch-arg=--cpus-per-task=8 (repeatable).
    #[arg(long, value_name = "ARG", allow_hyphen_values = true)]
    pub sbatch_arg: Vec<String>,
    /// With --slurm: write the job scripts into DIR/slurm and print how to submit them, without
    /// submitting.
    #[arg(long)]
    pub slurm_dry_run: bool,
    /// Agent program for ipc jobs (as for `arson run`).
    #[arg(long, value_name = "PATH")]
    pub agent_bin: Option<PathBuf>,
    /// The agent program with its leading arguments, over --agent-bin (a program embedding
    /// ARSOn whose agents are itself, the Python package's `python -m arson.agent`).
    #[arg(skip)]
    pub agent_command: Option<AgentCommand>,
    /// An extra line for the mean plot: LABEL=FILE.csv, x in the first column and the mean search
    /// time in seconds in a column `mean_search_time_s` (repeatable).
    #[arg(long, value_name = "LABEL=FILE.csv")]
    pub reference: Vec<String>,
}
