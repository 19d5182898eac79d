//! `arson sweep`, `arson merge` and `arson plot-run`: the parts of the command line that write an
//! output folder or a figure.

use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use serde_json::json;

use arson_lab::manifest::{machine, unix_s, write_manifest};

use crate::build_info::provenance;
use arson_lab::references::read_references;
use arson_lab::sweep::baselines::{Baselines, baselines};
use arson_lab::sweep::plots::{PlotOptions, write_figures};
use arson_lab::sweep::store::{
    JobResult, completed, gather, id_ranges, missing_jobs, read_jobs, write_job, write_merged,
    write_tables,
};
use arson_lab::sweep::{Overrides, Sweep, parse_shard};
use arson_orchestrator::config::Transport;
use arson_orchestrator::engine::ipc::{AgentCommand, IpcOptions};
use arson_orchestrator::experiment::{run_inproc_interruptible, run_ipc};

use crate::refuse::{Stop, exit_of, refuse};

/// Runs `arson sweep`.
pub(crate) fn sweep_command(args: &SweepArgs, ui: &crate::ui::Ui) -> anyhow::Result<ExitCode> {
    exit_of(run_sweep(args, ui).map(|()| ExitCode::SUCCESS))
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
    let (shard, shards) = match args.shard.as_deref().map(parse_shard).transpose() {
        Ok(s) => s.unwrap_or((0, 1)),
        Err(e) => return Err(Stop::refused(e)),
    };
    let references = match read_references(&args.reference) {
        Ok(r) => r,
        Err(e) => return Err(Stop::refused(e)),
    };
    if args.dry_run {
        print_jobs(&sweep, shard, shards);
        return Ok(());
    }
    let Some(out) = &args.out else {
        return Err(Stop::refused("--out DIR is required to run a sweep"));
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let done = match completed(out, &sweep) {
        Ok(d) => d,
        Err(e) => return Err(Stop::refused(e)),
    };
    if !done.is_empty() && !args.resume {
        return Err(Stop::refused(format!(
            "{} already holds {} finished job(s) of this sweep: add --resume to complete it, or use another --out",
            out.display(),
            done.len()
        )));
    }
    let todo: Vec<_> = sweep
        .shard(shard, shards)
        .filter(|j| !done.contains(&j.id))
        .collect();
    let total_runs: u64 = todo.iter().map(|j| j.config.runs).sum();
    let started = unix_s();
    let clock = Instant::now();
    let bar = ui.bar(
        total_runs,
        "{elapsed_precise} [{bar:40}] {pos}/{len} runs, job {msg}, ETA {eta}",
    );
    let on_run = || bar.inc(1);
    tracing::info!(jobs = todo.len(), runs = total_runs, "sweep starts");
    // Every job of a cell has the same baselines: computed once per cell.
    let mut cell_baselines: BTreeMap<usize, Baselines> = BTreeMap::new();
    for job in &todo {
        let baselines = if sweep.baselines {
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
        let runs = run_job(job, args, &on_run, &bar)?;
        write_job(out, &JobResult::new(&sweep, job, runs, baselines))
            .context("writing a job file")?;
        tracing::debug!(job = job.id, "job done");
    }
    bar.finish_and_clear();
    let jobs = read_jobs(out).context("reading the job files")?;
    write_tables(out, &jobs).context("writing the tables")?;
    let references = store_references(out, &references)?;
    let (figures, _) = draw_figures(out, &jobs, &references, &PlotOptions::default())?;
    let manifest = json!({
        "figures": figures,
        "arson": provenance(),
        "command": std::env::args().collect::<Vec<_>>(),
        "sweep_file": args.file.display().to_string(),
        "sweep_source": sweep.source,
        "overrides": {"runs": args.runs, "seed": args.seed, "set": args.set},
        "fingerprint": sweep.fingerprint,
        "shard": format!("{shard}/{shards}"),
        "jobs_in_sweep": sweep.jobs.len(),
        "jobs_in_folder": jobs.len(),
        "jobs_run_now": todo.len(),
        "configs": sweep.jobs.iter().map(|j| json!({"job": j.id, "config": j.config})).collect::<Vec<_>>(),
        "start_unix_s": started,
        "end_unix_s": unix_s(),
        "wall_s": clock.elapsed().as_secs_f64(),
        "machine": machine(),
    });
    write_manifest(out, &manifest).context("writing the manifest")?;
    eprintln!(
        "sweep: ran {} job(s), {} runs in {:.2} s; {} of {} jobs complete in {}",
        todo.len(),
        total_runs,
        clock.elapsed().as_secs_f64(),
        jobs.len(),
        sweep.jobs.len(),
        out.display()
    );
    Ok(())
}

/// The runs of one job on the engine its configuration names (its agents from `--agent-bin`
/// under ipc); an experiment of processes that stops early ends the sweep, the jobs finished
/// before it kept.
fn run_job(
    job: &arson_lab::sweep::Job,
    args: &SweepArgs,
    on_run: &(dyn Fn() + Sync),
    bar: &indicatif::ProgressBar,
) -> anyhow::Result<Vec<arson_orchestrator::scoring::RunRecord>> {
    let (runs, stopped) = match job.config.transport {
        Transport::Inproc => {
            run_inproc_interruptible(&job.config, on_run).context("in-process engine")?
        }
        Transport::Ipc | Transport::Zenoh => {
            let agent = args
                .agent_command
                .clone()
                .unwrap_or_else(|| AgentCommand::resolve(args.agent_bin.clone()));
            let options = IpcOptions::new(agent, job.config.agents);
            let (runs, incidents, stopped) = run_ipc(&job.config, &options, on_run)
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
        anyhow::bail!(
            "job {} stopped at its run {}: {} (the jobs finished before it are kept: \
             `--resume` completes the sweep)",
            job.id,
            stop.run,
            stop.reason
        );
    }
    Ok(runs)
}

/// The manifests of the shards' folders, each with its folder (`None` for a folder without
/// one: written by an older arson, or a shard not finished).
fn shard_manifests(
    inputs: &[PathBuf],
) -> Result<Vec<(PathBuf, Option<serde_json::Value>)>, String> {
    inputs
        .iter()
        .map(|dir| {
            let path = dir.join("manifest.json");
            if !path.is_file() {
                return Ok((dir.clone(), None));
            }
            let text = arson_orchestrator::input::read_text(
                &path,
                arson_orchestrator::input::MAX_SWEEP_BYTES * 64,
                "manifest",
            )
            .map_err(|e| e.to_string())?;
            let value: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a manifest: {e}", path.display()))?;
            Ok((dir.clone(), Some(value)))
        })
        .collect()
}

/// What a merged folder keeps of its shards' provenance, as an unsharded sweep's manifest has
/// it: the sweep's source, file, fingerprint, overrides and job count (one sweep's, taken from
/// the first shard: the job files were checked to be of one sweep), every job's configuration
/// (the union, by job), the start (the earliest) and `wall_s` (the shards' walls added: the
/// work it took), and per shard its folder, shard, wall and times.
fn merge_provenance(
    manifest: &mut serde_json::Value,
    shards: &[(PathBuf, Option<serde_json::Value>)],
) {
    let found: Vec<&serde_json::Value> = shards.iter().filter_map(|(_, m)| m.as_ref()).collect();
    if let Some(first) = found.first() {
        for key in [
            "sweep_file",
            "sweep_source",
            "overrides",
            "fingerprint",
            "jobs_in_sweep",
        ] {
            if let Some(v) = first.get(key) {
                manifest[key] = v.clone();
            }
        }
    }
    let mut configs: BTreeMap<u64, serde_json::Value> = BTreeMap::new();
    for m in &found {
        for c in m
            .get("configs")
            .and_then(|c| c.as_array())
            .into_iter()
            .flatten()
        {
            if let Some(job) = c.get("job").and_then(serde_json::Value::as_u64) {
                configs.entry(job).or_insert_with(|| c.clone());
            }
        }
    }
    manifest["configs"] = serde_json::Value::Array(configs.into_values().collect());
    let start = found
        .iter()
        .filter_map(|m| m.get("start_unix_s").and_then(serde_json::Value::as_f64))
        .fold(f64::INFINITY, f64::min);
    if start.is_finite() {
        manifest["start_unix_s"] = start.into();
    }
    let wall_s: f64 = found
        .iter()
        .filter_map(|m| m.get("wall_s").and_then(serde_json::Value::as_f64))
        .sum();
    manifest["wall_s"] = wall_s.into();
    manifest["shards"] = shards
        .iter()
        .map(|(dir, m)| {
            let field = |k: &str| m.as_ref().and_then(|m| m.get(k)).cloned();
            json!({
                "folder": dir.display().to_string(),
                "manifest": m.is_some(),
                "shard": field("shard"),
                "wall_s": field("wall_s"),
                "start_unix_s": field("start_unix_s"),
                "end_unix_s": field("end_unix_s"),
                "machine": field("machine"),
            })
        })
        .collect();
}

/// Runs `arson merge`.
pub(crate) fn merge_command(args: &MergeArgs) -> anyhow::Result<ExitCode> {
    let references = match read_references(&args.reference) {
        Ok(r) => r,
        Err(e) => return Ok(refuse(&e)),
    };
    for dir in &args.inputs {
        if !dir.is_dir() {
            return Ok(refuse(&format!("{} is not a folder", dir.display())));
        }
    }
    let jobs = match gather(&args.inputs) {
        Ok(j) => j,
        Err(e) => return Ok(refuse(&e)),
    };
    if jobs.is_empty() {
        return Ok(refuse(&"the folders hold no job files (jobs/job-*.json)"));
    }
    let missing = missing_jobs(&jobs);
    match &missing {
        Some(ids) if !ids.is_empty() => {
            let which = format!(
                "{} of the sweep's {} jobs are missing: {}",
                ids.len(),
                ids.len() + jobs.len(),
                id_ranges(ids, 12)
            );
            if !args.allow_partial {
                return Ok(refuse(&format!(
                    "{which} (a shard not given or not finished); give every shard's folder, \
                     or --allow-partial to merge what there is"
                )));
            }
            eprintln!("warning: merging a partial sweep: {which}");
        }
        Some(_) => {}
        None => eprintln!(
            "warning: these job files do not record how many jobs the sweep has (written by an \
             older arson): whether the merge is complete is not checked"
        ),
    }
    let shards = match shard_manifests(&args.inputs) {
        Ok(m) => m,
        Err(e) => return Ok(refuse(&e)),
    };
    // Without --reference, the shards' own reference lines (each shard keeps what its sweep
    // was given), so the merged figures draw what the unsharded sweep's draw.
    let references = if references.is_empty() {
        let mut kept = Vec::new();
        for dir in &args.inputs {
            match arson_lab::references::read_stored(dir) {
                Ok(lines) if !lines.is_empty() => {
                    kept = lines;
                    break;
                }
                Ok(_) => {}
                Err(e) => return Ok(refuse(&e)),
            }
        }
        kept
    } else {
        references
    };
    write_merged(&args.out, &jobs).context("writing the merged folder")?;
    let references = store_references(&args.out, &references)?;
    let (figures, _) = draw_figures(&args.out, &jobs, &references, &PlotOptions::default())?;
    let mut manifest = json!({
        "figures": figures,
        "arson": provenance(),
        "command": std::env::args().collect::<Vec<_>>(),
        "merged_from": args.inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "jobs_in_folder": jobs.len(),
        "missing_jobs": missing,
        "end_unix_s": unix_s(),
        "machine": machine(),
    });
    merge_provenance(&mut manifest, &shards);
    write_manifest(&args.out, &manifest)?;
    eprintln!("merge: {} job(s) into {}", jobs.len(), args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// `sweep --dry-run`: one line per job of the shard, then the totals.
fn print_jobs(sweep: &Sweep, shard: usize, shards: usize) {
    let mut jobs = 0usize;
    let mut runs = 0u64;
    for job in sweep.shard(shard, shards) {
        let mut parts: Vec<String> = sweep
            .axes
            .iter()
            .zip(&job.axis_values)
            .map(|(a, v)| format!("{} = {}", a.key, arson_lab::sweep::value_text(v)))
            .collect();
        parts.push(format!("policy = {}", job.config.policy.name()));
        println!(
            "job {}: {} ({} runs)",
            job.id,
            parts.join(", "),
            job.config.runs
        );
        jobs += 1;
        runs += job.config.runs;
    }
    println!("{jobs} job(s), {runs} run(s) in all");
}

/// Keeps the references given in the folder `out` beside those it keeps; returns them all.
fn store_references(
    out: &std::path::Path,
    given: &[arson_lab::figures::Line],
) -> anyhow::Result<Vec<arson_lab::figures::Line>> {
    arson_lab::references::store(out, given).context("keeping the reference lines")
}

/// Draws the figures of the sweep in `out` (its jobs `jobs`), saying on standard error why any
/// figure was not drawn; returns the files written and how many figures were not drawn.
pub(crate) fn draw_figures(
    out: &std::path::Path,
    jobs: &std::collections::BTreeMap<usize, JobResult>,
    references: &[arson_lab::figures::Line],
    opts: &PlotOptions,
) -> anyhow::Result<(Vec<String>, usize)> {
    let figures = write_figures(out, jobs, references, opts).context("drawing the figures")?;
    for note in figures.notes.iter().chain(&figures.remarks) {
        eprintln!("note: {note}");
    }
    let written = figures
        .written
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    Ok((written, figures.notes.len()))
}

/// Runs `arson plot-run`: rebuilds one traced run and draws it.
pub(crate) fn plot_run_command(args: &PlotRunArgs) -> anyhow::Result<ExitCode> {
    let extension = args
        .out
        .extension()
        .and_then(|x| x.to_str())
        .map(str::to_ascii_lowercase);
    let Some(extension) = extension.filter(|x| ["svg", "png", "pdf"].contains(&x.as_str())) else {
        return Ok(refuse(&format!(
            "--out {}: name the figure FILE.svg (a PNG is written beside it), FILE.png or \
             FILE.pdf",
            args.out.display()
        )));
    };
    let trace = match crate::replay::open_trace(&args.trace) {
        Ok(t) => t,
        Err(refused) => return Ok(refused),
    };
    let traced = match arson_lab::replay::read_run_from(
        trace,
        Some(args.run),
        arson_lab::replay::Parts::NoMessages,
    ) {
        Ok(t) => t,
        Err(e) => return Ok(refuse(&format!("{} {e}", args.trace.display()))),
    };
    if traced.end.is_none() {
        eprintln!(
            "warning: trace {} stops before run {} ends{}: the picture shows it up to its last \
             event",
            args.trace.display(),
            args.run,
            if traced.cut_line {
                " (its last line is cut)"
            } else {
                ""
            }
        );
    }
    let mut picture = arson_lab::replay::picture::run_picture(&traced);
    if let Some(title) = &args.title {
        picture.title.clone_from(title);
    }
    if extension == "svg" {
        arson_lab::figures::run_picture(&args.out, &picture).context("drawing the run")?;
        let png = args.out.with_extension("png");
        arson_lab::figures::svg_to_png(&args.out, &png).context("rendering the PNG")?;
        eprintln!("plot-run: {} and {}", args.out.display(), png.display());
        return Ok(ExitCode::SUCCESS);
    }
    // PNG or PDF alone: drawn through an SVG of a name of its own, removed after.
    let mut name = args.out.as_os_str().to_owned();
    name.push(".drawing.svg");
    let svg = PathBuf::from(name);
    arson_lab::figures::run_picture(&svg, &picture).context("drawing the run")?;
    let rendered = if extension == "png" {
        arson_lab::figures::svg_to_png(&svg, &args.out).context("rendering the PNG")
    } else {
        arson_lab::figures::svg_to_pdf(&svg, &args.out).context("rendering the PDF")
    };
    let removed = std::fs::remove_file(&svg).with_context(|| format!("removing {}", svg.display()));
    rendered?;
    removed?;
    eprintln!("plot-run: {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// Options of `arson sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML): `runs`, `seed`, `policies`, `[base]`, `[axes]`.
    #[arg(value_name = "FILE.toml")]
    pub file: PathBuf,
    /// Output folder (required unless --dry-run).
    #[arg(long, value_name = "DIR", required_unless_present = "dry_run")]
    pub out: Option<PathBuf>,
    /// Print every job (its number, axis values and policy) and the number of jobs and runs,
    /// then stop: nothing is run or written.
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
    /// Run only the jobs not yet complete in DIR.
    #[arg(long)]
    pub resume: bool,
    /// Run only shard i of n (jobs whose number is i modulo n), e.g. 0/4.
    #[arg(long, value_name = "i/n")]
    pub shard: Option<String>,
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

/// Options of `arson plot-run`.
#[derive(Debug, Args)]
pub struct PlotRunArgs {
    /// A trace written by `arson run --trace`.
    #[arg(value_name = "FILE.jsonl")]
    pub trace: PathBuf,
    /// The figure: FILE.svg (a PNG is written beside it), FILE.png or FILE.pdf.
    #[arg(long, value_name = "FILE.svg|png|pdf")]
    pub out: PathBuf,
    /// Which run of the trace.
    #[arg(long, default_value_t = 0)]
    pub run: u64,
    /// The figure's title ("" for none) [default: the trace's run, seed and outcome].
    #[arg(long, value_name = "TEXT")]
    pub title: Option<String>,
}

/// Options of `arson merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' output folders.
    #[arg(value_name = "DIR", required = true)]
    pub inputs: Vec<PathBuf>,
    /// The merged output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// As for `arson sweep` [default: the lines the shards were given, kept in their
    /// references.csv].
    #[arg(long, value_name = "LABEL=FILE.csv")]
    pub reference: Vec<String>,
    /// Merge even when jobs of the sweep are missing (a shard not run yet); they are named
    /// [default: refuse, naming them].
    #[arg(long)]
    pub allow_partial: bool,
}
