//! `arson sweep`: a sweep file's jobs run into an output folder, whole or one shard of them,
//! alone or beside other processes sharing the folder (see [`crate::merge`] for what completes
//! a folder and [`crate::slurm`] for a sweep submitted to Slurm).

use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use serde_json::json;

use arson_lab::manifest::{machine, unix_s};

use crate::build_info::provenance;
use arson_lab::references::read_references;
use arson_lab::sweep::baselines::{Baselines, baselines};
use arson_lab::sweep::claim::{Claimed, claim};
use arson_lab::sweep::store::{JobResult, completed, job_path, unit_path, write_job};
use arson_lab::sweep::{Overrides, Sweep, Unit, parse_shard, parse_task, shard_units};
use arson_orchestrator::config::Transport;
use arson_orchestrator::engine::ipc::{AgentCommand, IpcOptions};
use arson_orchestrator::experiment::{run_inproc_runs, run_ipc_runs};
use arson_orchestrator::scoring::RunRecord;

use crate::merge::{finish_folder, merge_provenance, write_shard_record};
use crate::refuse::{EXIT_INTERRUPTED, Stop, exit_of};
pub use crate::sweep_args::SweepArgs;

/// Runs `arson sweep`: Ctrl-C (or Slurm's SIGTERM) stops it after the runs under way, with
/// the finished units kept and its claims given back.
pub(crate) fn sweep_command(args: &SweepArgs, ui: &crate::ui::Ui) -> anyhow::Result<ExitCode> {
    if let Err(e) = ctrlc::set_handler(arson_orchestrator::experiment::interrupt) {
        tracing::warn!("cannot install the Ctrl-C handler: {e}");
    }
    match run_sweep(args, ui) {
        Err(Stop::Failed(e)) if interrupted(&e) => {
            eprintln!("error: {e:#}");
            Ok(ExitCode::from(EXIT_INTERRUPTED))
        }
        end => exit_of(end.map(|()| ExitCode::SUCCESS)),
    }
}

/// Why a sweep stopped when it was interrupted.
#[derive(Debug, thiserror::Error)]
#[error("interrupted: {0}")]
struct Interrupted(String);

fn interrupted(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<Interrupted>())
}

/// Most runs a unit may hold with `--chunk-runs`.
const MAX_CHUNK_RUNS: u64 = 1_000_000_000;

/// Most threads `--threads` may ask for.
const MAX_THREADS: usize = 1024;

/// The shard of `args` (`--shard` from 0 or `--task` from 1), `(0, 1)` without either.
fn shard_of(args: &SweepArgs) -> Result<(usize, usize), Stop> {
    match (&args.shard, &args.task) {
        (Some(_), Some(_)) => Err(Stop::refused(
            "--shard and --task name the same thing (from 0 and from 1): give one",
        )),
        (Some(s), None) => parse_shard(s).map_err(Stop::refused),
        (None, Some(t)) => parse_task(t).map_err(Stop::refused),
        (None, None) => Ok((0, 1)),
    }
}

/// `arson sweep` (for a program embedding ARSOn, the Python package): runs the sweep of
/// `args` into its output folder, or says why not.
pub fn run_sweep(args: &SweepArgs, ui: &crate::ui::Ui) -> Result<(), Stop> {
    let transport = match args.transport.as_deref() {
        None => None,
        Some("inproc") => Some(Transport::Inproc),
        Some("ipc") => Some(Transport::Ipc),
        Some("zenoh") => Some(Transport::Zenoh),
        Some(other) => {
            return Err(Stop::refused(format!(
                "invalid transport = {other:?}: ipc, zenoh or inproc"
            )));
        }
    };
    let overrides = Overrides {
        runs: args.runs,
        seed: args.seed,
        set: args.set.clone(),
    };
    let sweep = match Sweep::from_file(&args.file, transport, &overrides) {
        Ok(s) => s,
        Err(e) => return Err(Stop::refused(e)),
    };
    let (shard, shards) = shard_of(args)?;
    if let Some(c) = args.chunk_runs
        && !(1..=MAX_CHUNK_RUNS).contains(&c)
    {
        return Err(Stop::refused(format!(
            "invalid chunk-runs = {c}: runs per unit of work, 1 to {MAX_CHUNK_RUNS}"
        )));
    }
    if let Some(t) = args.threads
        && !(1..=MAX_THREADS).contains(&t)
    {
        return Err(Stop::refused(format!(
            "invalid threads = {t}: 1 to {MAX_THREADS} worker threads for the in-process engine"
        )));
    }
    let references = match read_references(&args.reference) {
        Ok(r) => r,
        Err(e) => return Err(Stop::refused(e)),
    };
    let units = sweep.units(args.chunk_runs);
    if let Some(tasks) = args.slurm {
        return crate::slurm::submit(args, &sweep, &units, tasks);
    }
    if args.slurm_dry_run || !args.sbatch_arg.is_empty() {
        return Err(Stop::refused(
            "--slurm-dry-run and --sbatch-arg go with --slurm TASKS",
        ));
    }
    let mine = shard_units(&units, shard, shards);
    if args.dry_run {
        print_units(&sweep, &mine);
        return Ok(());
    }
    let Some(out) = &args.out else {
        return Err(Stop::refused("--out DIR is required to run a sweep"));
    };
    if let Some(t) = args.threads {
        // The engine's pool, made once for the process (a program embedding ARSOn may have
        // made it already: then its size stands).
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
        {
            tracing::warn!("--threads {t}: the thread pool was made already ({e})");
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let done = match completed(out, &sweep) {
        Ok(d) => d,
        Err(e) => return Err(Stop::refused(e)),
    };
    let mine_done = mine.iter().filter(|u| done.has(u)).count();
    if mine_done > 0 && !args.resume {
        let whose = if shards > 1 {
            format!(" of shard {shard}/{shards}")
        } else {
            String::new()
        };
        return Err(Stop::refused(format!(
            "{} already holds {mine_done} finished unit(s){whose} of this sweep: add --resume to \
             complete it, or use another --out",
            out.display(),
        )));
    }
    let todo: Vec<Unit> = mine.iter().filter(|u| !done.has(u)).copied().collect();
    let total_runs: u64 = todo.iter().map(|u| u.runs).sum();
    let started = unix_s();
    let clock = Instant::now();
    let bar = ui.bar(
        total_runs,
        "{elapsed_precise} [{bar:40}] {pos}/{len} runs, job {msg}, ETA {eta}",
    );
    let on_run = || bar.inc(1);
    tracing::info!(units = todo.len(), runs = total_runs, "sweep starts");
    // Every job of a cell has the same baselines: computed once per cell, by the unit that
    // holds a job's first run.
    let mut cell_baselines: BTreeMap<usize, Baselines> = BTreeMap::new();
    let mut held = Vec::new();
    let mut ran = 0usize;
    let mut runs_now = 0u64;
    let mut jobs_ran: Vec<usize> = Vec::new();
    for unit in &todo {
        let job = &sweep.jobs[unit.job];
        let claimed = match claim(out, unit) {
            Ok(Claimed::Mine(c)) => c,
            Ok(Claimed::Held(holder, path)) => {
                held.push(format!(
                    "{} ({}, {})",
                    unit,
                    holder.describe(),
                    path.display()
                ));
                continue;
            }
            Err(e) => {
                return Err(Stop::Failed(anyhow::anyhow!("claiming {}: {e}", unit)));
            }
        };
        // Done meanwhile by another process (it wrote the unit and gave its claim back): its
        // file, or its whole job's, is there.
        if unit_path(out, unit).exists() || job_path(out, unit.job).exists() {
            drop(claimed);
            continue;
        }
        let baselines = if sweep.baselines && unit.first_run == 0 {
            if let Entry::Vacant(e) = cell_baselines.entry(job.cell) {
                bar.set_message(format!("{} (psychic and lower bound)", job.id));
                e.insert(
                    baselines(&job.config)
                        .with_context(|| format!("the baselines of job {}", job.id))?,
                );
            }
            cell_baselines.get(&job.cell).cloned()
        } else {
            None
        };
        bar.set_message(job.id.to_string());
        let runs = run_unit(job, unit, args, &on_run, &bar)?;
        write_job(out, &JobResult::of_unit(&sweep, job, unit, runs, baselines))
            .context("writing a job file")?;
        drop(claimed);
        ran += 1;
        runs_now += unit.runs;
        if jobs_ran.last() != Some(&job.id) {
            jobs_ran.push(job.id);
        }
        tracing::debug!(job = job.id, first_run = unit.first_run, "unit done");
    }
    bar.finish_and_clear();
    let record = json!({
        "host": arson_lab::sweep::host::host_name(),
        "pid": std::process::id(),
        "chunk_runs": args.chunk_runs,
        "units_run": ran,
        "runs_run": runs_now,
        "units_held_elsewhere": held,
        "configs": jobs_ran.iter().map(|&j| json!({"job": j, "config": sweep.jobs[j].config})).collect::<Vec<_>>(),
        "start_unix_s": started,
        "end_unix_s": unix_s(),
        "wall_s": clock.elapsed().as_secs_f64(),
        "machine": machine(),
    });
    let record = merged(record, provenance_of(args, &sweep, shard, shards));
    write_shard_record(out, shard, shards, &record)?;
    // The reference lines given stay with the folder (a merge of shards' folders draws them).
    let references = arson_lab::references::combined(out, &references)
        .context("reading the reference lines kept")?;
    arson_lab::references::write_lines(out, &references).context("keeping the reference lines")?;
    for h in &held {
        eprintln!("note: not run here, another process holds it: {h}");
    }
    let gathered = completed(out, &sweep).map_err(|e| Stop::Failed(e.into()))?;
    let complete = gathered.jobs.len() == sweep.jobs.len();
    eprintln!(
        "sweep: ran {ran} unit(s), {runs_now} runs in {:.2} s; {} of {} jobs complete in {}",
        clock.elapsed().as_secs_f64(),
        gathered.jobs.len(),
        sweep.jobs.len(),
        out.display()
    );
    if !complete {
        eprintln!(
            "sweep: the tables are written when every job is there: by the last process to \
             finish in {dir}, or by `arson merge {dir}` (and `arson merge DIR... --out DIR` for \
             shards in folders of their own)",
            dir = out.display()
        );
        return Ok(());
    }
    let records = crate::merge::records_of(out)?;
    let manifest = json!({
        "jobs_in_folder": gathered.jobs.len(),
        "jobs_run_now": jobs_ran.len(),
        "configs": sweep.jobs.iter().map(|j| json!({"job": j.id, "config": j.config})).collect::<Vec<_>>(),
        "end_unix_s": unix_s(),
        "machine": machine(),
    });
    let mut manifest = merged(manifest, provenance_of(args, &sweep, shard, shards));
    merge_provenance(&mut manifest, &records);
    finish_folder(out, &gathered.jobs, &references, manifest)?;
    Ok(())
}

/// What a shard's record and a complete folder's manifest both say of the sweep and of the
/// process that wrote them.
fn provenance_of(
    args: &SweepArgs,
    sweep: &Sweep,
    shard: usize,
    shards: usize,
) -> serde_json::Map<String, serde_json::Value> {
    let value = json!({
        "shard": format!("{shard}/{shards}"),
        "arson": provenance(),
        "command": std::env::args().collect::<Vec<_>>(),
        "sweep_file": args.file.display().to_string(),
        "sweep_source": sweep.source,
        "overrides": {"runs": args.runs, "seed": args.seed, "set": args.set},
        "fingerprint": sweep.fingerprint,
        "jobs_in_sweep": sweep.jobs.len(),
    });
    match value {
        serde_json::Value::Object(map) => map,
        _ => serde_json::Map::new(),
    }
}

/// `value` (an object) with the fields of `more` added.
fn merged(
    mut value: serde_json::Value,
    more: serde_json::Map<String, serde_json::Value>,
) -> serde_json::Value {
    if let serde_json::Value::Object(map) = &mut value {
        map.extend(more);
    }
    value
}

/// The runs of one unit on the engine its job's configuration names (its agents from
/// `--agent-bin` under ipc); an experiment that stops early ends the sweep, the units finished
/// before it kept.
fn run_unit(
    job: &arson_lab::sweep::Job,
    unit: &Unit,
    args: &SweepArgs,
    on_run: &(dyn Fn() + Sync),
    bar: &indicatif::ProgressBar,
) -> anyhow::Result<Vec<RunRecord>> {
    let (runs, stopped) = match job.config.transport {
        Transport::Inproc => {
            run_inproc_runs(&job.config, unit.run_range(), on_run).context("in-process engine")?
        }
        Transport::Ipc | Transport::Zenoh => {
            let agent = args
                .agent_command
                .clone()
                .unwrap_or_else(|| AgentCommand::resolve(args.agent_bin.clone()));
            let options = IpcOptions::new(agent, job.config.agents);
            let (runs, incidents, stopped) =
                run_ipc_runs(&job.config, &options, unit.run_range(), on_run)
                    .with_context(|| format!("job {}", job.id))?;
            for i in &incidents {
                tracing::warn!(
                    job = job.id,
                    run = i.run,
                    uav = i.incident.uav,
                    "agent {:?}: {}",
                    i.incident.kind,
                    i.incident.detail
                );
            }
            (runs, stopped)
        }
    };
    if let Some(stop) = stopped {
        bar.finish_and_clear();
        let what = format!(
            "{} stopped at its run {}: {} (the units finished before it are kept: `--resume` \
             completes the sweep)",
            unit, stop.run, stop.reason
        );
        if stop.interrupted {
            return Err(Interrupted(what).into());
        }
        anyhow::bail!(what);
    }
    Ok(runs)
}

/// `sweep --dry-run`: one line per unit of the shard, then the totals.
fn print_units(sweep: &Sweep, units: &[Unit]) {
    let mut runs = 0u64;
    for unit in units {
        let job = &sweep.jobs[unit.job];
        let mut parts: Vec<String> = sweep
            .axes
            .iter()
            .zip(&job.axis_values)
            .map(|(a, v)| format!("{} = {}", a.key, arson_lab::sweep::value_text(v)))
            .collect();
        parts.push(format!("policy = {}", job.config.policy.name()));
        let range = if unit.whole {
            format!("{} runs", unit.runs)
        } else {
            format!(
                "runs {}-{} of {}",
                unit.first_run,
                unit.first_run + unit.runs - 1,
                job.config.runs
            )
        };
        println!("job {}: {} ({range})", job.id, parts.join(", "));
        runs += unit.runs;
    }
    let what = if units.iter().all(|u| u.whole) {
        "job(s)"
    } else {
        "unit(s)"
    };
    println!("{} {what}, {runs} run(s) in all", units.len());
}
