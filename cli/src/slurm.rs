//! `arson sweep --slurm TASKS`: a sweep submitted to Slurm as an array job of TASKS tasks,
//! each running its share of the units (`--task $SLURM_ARRAY_TASK_ID/TASKS`) into the one
//! output folder, and a merge job that runs when every task has ended (`afterany`: a task that
//! failed is then named in the merge job's output, which `afterok` would never start).
//!
//! The scripts are written into `DIR/slurm/` (`sweep.sbatch`, `merge.sbatch`) with the plan of
//! the units (`plan.json`: what `arson merge` needs to name the task of each missing unit),
//! then submitted with `sbatch`; `--slurm-dry-run` stops before submitting.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use serde_json::json;

use arson_lab::sweep::store::{completed, write_atomic};
use arson_lab::sweep::{MAX_SHARDS, Sweep, Unit};

use crate::refuse::Stop;
use crate::sweep_args::SweepArgs;

/// Longest wait for one `sbatch` to answer.
const SBATCH_WAIT: Duration = Duration::from_secs(60);

/// `text` quoted for a POSIX shell.
fn quoted(text: &str) -> String {
    format!("'{}'", text.replace('\'', "'\\''"))
}

/// `path` made absolute against the working folder (the jobs may start elsewhere).
fn absolute(path: &Path) -> anyhow::Result<PathBuf> {
    if path.is_absolute() {
        return Ok(path.to_path_buf());
    }
    Ok(std::env::current_dir()
        .context("reading the working folder")?
        .join(path))
}

/// The options of `args` that every task passes on, as arguments.
fn passed_on(args: &SweepArgs) -> anyhow::Result<Vec<String>> {
    let mut out = Vec::new();
    if let Some(t) = &args.transport {
        out.extend(["--transport".to_string(), t.clone()]);
    }
    if let Some(r) = args.runs {
        out.extend(["--runs".to_string(), r.to_string()]);
    }
    if let Some(s) = args.seed {
        out.extend(["--seed".to_string(), s.to_string()]);
    }
    for s in &args.set {
        out.extend(["--set".to_string(), s.clone()]);
    }
    if let Some(c) = args.chunk_runs {
        out.extend(["--chunk-runs".to_string(), c.to_string()]);
    }
    for r in &args.reference {
        out.extend(["--reference".to_string(), r.clone()]);
    }
    if let Some(bin) = &args.agent_bin {
        out.extend([
            "--agent-bin".to_string(),
            absolute(bin)?.display().to_string(),
        ]);
    }
    Ok(out)
}

/// The two job scripts: the array job's and the merge job's.
fn scripts(
    arson: &Path,
    file: &Path,
    out: &Path,
    cwd: &Path,
    name: &str,
    tasks: usize,
    args: &SweepArgs,
) -> anyhow::Result<(String, String)> {
    let version = crate::build_info::VERSION;
    let slurm = out.join("slurm");
    let mut common = format!("#SBATCH --chdir={}\n", cwd.display());
    for a in &args.sbatch_arg {
        common.push_str(&format!("#SBATCH {a}\n"));
    }
    let mut task = vec![
        quoted(&arson.display().to_string()),
        "sweep".into(),
        quoted(&file.display().to_string()),
        "--out".into(),
        quoted(&out.display().to_string()),
        format!("--task \"${{SLURM_ARRAY_TASK_ID}}/{tasks}\""),
        "--resume".into(),
        "--quiet".into(),
        "--threads \"${SLURM_CPUS_PER_TASK:-1}\"".into(),
    ];
    task.extend(passed_on(args)?.iter().map(|a| quoted(a)));
    let sweep = format!(
        "#!/bin/sh\n\
         # The array job of a sweep, written by arson {version} (arson sweep --slurm {tasks}):\n\
         # task t of {tasks} runs its share of the sweep's units (--task t/{tasks}) into the\n\
         # folder every task shares. A task run again completes its share (--resume).\n\
         #SBATCH --job-name=arson-{name}\n\
         #SBATCH --array=1-{tasks}\n\
         #SBATCH --output={slurm}/task-%a.out\n\
         {common}\
         exec {}\n",
        task.join(" "),
        slurm = slurm.display(),
    );
    let merge = format!(
        "#!/bin/sh\n\
         # The merge job of a sweep, written by arson {version}: run once every task of the\n\
         # array job has ended, it writes the tables, figures and manifest of the complete\n\
         # folder, or names the tasks whose units are missing (and fails).\n\
         #SBATCH --job-name=arson-{name}-merge\n\
         #SBATCH --output={slurm}/merge.out\n\
         {common}\
         exec {} merge {}\n",
        quoted(&arson.display().to_string()),
        quoted(&out.display().to_string()),
        slurm = slurm.display(),
    );
    Ok((sweep, merge))
}

/// Runs `cmd` to its end, at most [`SBATCH_WAIT`] (then it is killed).
fn run_bounded(mut cmd: Command) -> anyhow::Result<Output> {
    let program = format!("{:?}", cmd.get_program());
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {program}"))?;
    let deadline = Instant::now() + SBATCH_WAIT;
    loop {
        if child.try_wait()?.is_some() {
            return child
                .wait_with_output()
                .with_context(|| format!("reading {program}"));
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            anyhow::bail!("{program} did not answer within {SBATCH_WAIT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Submits `script` with `sbatch --parsable` and `extra` arguments; the job's id.
fn sbatch(script: &Path, extra: &[String]) -> anyhow::Result<u64> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable").args(extra).arg(script);
    let output = run_bounded(cmd)?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    if !output.status.success() {
        anyhow::bail!(
            "sbatch {} failed ({}): {}",
            script.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    // `--parsable` prints `id` or `id;cluster`.
    stdout
        .trim()
        .split(';')
        .next()
        .and_then(|id| id.trim().parse().ok())
        .with_context(|| format!("sbatch printed no job id: {stdout:?}"))
}

/// `arson sweep --slurm TASKS` (and `--slurm-dry-run`): see the module's documentation.
pub(crate) fn submit(
    args: &SweepArgs,
    sweep: &Sweep,
    units: &[Unit],
    tasks: usize,
) -> Result<(), Stop> {
    if !(1..=MAX_SHARDS).contains(&tasks) {
        return Err(Stop::refused(format!(
            "invalid slurm = {tasks}: the number of array tasks, 1 to {MAX_SHARDS}"
        )));
    }
    if tasks > units.len() {
        return Err(Stop::refused(format!(
            "invalid slurm = {tasks}: the sweep has {} unit(s) of work, so tasks beyond that \
             would have nothing to do; give at most {} tasks, or split the jobs' runs with \
             --chunk-runs R",
            units.len(),
            units.len()
        )));
    }
    if args.shard.is_some() || args.task.is_some() || args.dry_run {
        return Err(Stop::refused(
            "--slurm splits the sweep itself: give it without --shard, --task or --dry-run",
        ));
    }
    if let Some(bad) = args.sbatch_arg.iter().find(|a| a.contains('\n')) {
        return Err(Stop::refused(format!(
            "invalid sbatch-arg = {bad:?}: one option on one line, e.g. --partition=big"
        )));
    }
    let Some(out) = &args.out else {
        return Err(Stop::refused("--out DIR is required with --slurm"));
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let done = match completed(out, sweep) {
        Ok(d) => d,
        Err(e) => return Err(Stop::refused(e)),
    };
    let done_units = units.iter().filter(|u| done.has(u)).count();
    if done_units > 0 && !args.resume {
        return Err(Stop::refused(format!(
            "{} already holds {done_units} finished unit(s) of this sweep: add --resume to \
             submit what is missing, or use another --out",
            out.display()
        )));
    }
    let out = out
        .canonicalize()
        .with_context(|| format!("resolving {}", out.display()))?;
    let file = args
        .file
        .canonicalize()
        .with_context(|| format!("resolving {}", args.file.display()))?;
    let arson = std::env::current_exe()
        .and_then(|p| p.canonicalize())
        .context("finding this arson executable")?;
    let cwd = std::env::current_dir().context("reading the working folder")?;
    let name: String = sweep
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let (sweep_script, merge_script) = scripts(&arson, &file, &out, &cwd, &name, tasks, args)?;
    let dir = out.join("slurm");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let sweep_path = dir.join("sweep.sbatch");
    let merge_path = dir.join("merge.sbatch");
    write_atomic(&sweep_path, sweep_script.as_bytes()).context("writing the array job's script")?;
    write_atomic(&merge_path, merge_script.as_bytes()).context("writing the merge job's script")?;
    let mut plan = json!({
        "tasks": tasks,
        "chunk_runs": args.chunk_runs,
        "sweep_file": file.display().to_string(),
        "fingerprint": sweep.fingerprint,
        "units": units.iter().map(|u| json!([u.job, u.first_run, u.runs])).collect::<Vec<_>>(),
    });
    let write_plan = |plan: &serde_json::Value| -> anyhow::Result<()> {
        let text = serde_json::to_string(plan)? + "\n";
        write_atomic(&dir.join("plan.json"), text.as_bytes()).context("writing the Slurm plan")
    };
    if args.slurm_dry_run {
        write_plan(&plan)?;
        println!(
            "slurm: wrote {} ({tasks} tasks) and {}; submit them with\n  \
             ID=$(sbatch --parsable {})\n  \
             sbatch --dependency=afterany:$ID {}",
            sweep_path.display(),
            merge_path.display(),
            sweep_path.display(),
            merge_path.display()
        );
        return Ok(());
    }
    let array = sbatch(&sweep_path, &[])?;
    let merge = sbatch(&merge_path, &[format!("--dependency=afterany:{array}")])?;
    plan["array_job"] = array.into();
    plan["merge_job"] = merge.into();
    plan["submitted_unix_s"] = arson_lab::manifest::unix_s().into();
    write_plan(&plan)?;
    println!(
        "submitted: array job {array} ({tasks} tasks, {} units) and merge job {merge} (after \
         every task ends)\n  \
         follow:   squeue -j {array},{merge}\n  \
         logs:     {}/task-N.out (N = 1 to {tasks}), {}/merge.out\n  \
         results:  {}/summary.csv once job {merge} has ended\n  \
         a task that fails is named in merge.out; `arson sweep {} --out {} --resume` (with \
         --slurm again, or on one machine) runs what is missing",
        units.len(),
        dir.display(),
        dir.display(),
        out.display(),
        args.file.display(),
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_quoting_keeps_every_character() {
        assert_eq!(quoted("a b"), "'a b'");
        assert_eq!(quoted("it's"), "'it'\\''s'");
        assert_eq!(quoted("$HOME"), "'$HOME'");
    }
}
