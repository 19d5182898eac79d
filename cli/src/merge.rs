//! `arson merge`, and what a complete sweep's folder holds besides its job files (tables,
//! references, figures, manifest), written by the sweep process that completes it or by
//! `arson merge`.
//!
//! Shards may run into folders of their own (merged into another with `--out`) or into one
//! folder they share (`arson merge DIR` completes it in place, naming what is missing). Every
//! process that runs part of a sweep leaves a record of itself in `shards/` (host, shard, wall
//! time, the jobs' configurations it ran); the manifest is made from those records.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;
use serde_json::json;

use arson_lab::figures::Line;
use arson_lab::manifest::{machine, unix_s, write_manifest};
use arson_lab::references::{combined, read_references, write_lines};
use arson_lab::sweep::host::writer_tag;
use arson_lab::sweep::plots::{PlotOptions, write_figures};
use arson_lab::sweep::store::{
    Gathered, JobResult, gather, id_ranges, json_files, write_atomic, write_job,
};

use crate::build_info::provenance;
use crate::refuse::refuse;

/// The folder of the records of the processes that ran parts of a sweep.
pub(crate) fn shards_dir(out: &Path) -> PathBuf {
    out.join("shards")
}

/// Writes `record`, this process's record of its part of the sweep in `out`.
pub(crate) fn write_shard_record(
    out: &Path,
    shard: usize,
    shards: usize,
    record: &serde_json::Value,
) -> anyhow::Result<()> {
    let dir = shards_dir(out);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let started_ms = record
        .get("start_unix_s")
        .and_then(serde_json::Value::as_f64)
        .map_or(0, |s| (s * 1000.0) as u64);
    let path = dir.join(format!(
        "shard-{shard}-of-{shards}.{}.{started_ms}.json",
        writer_tag()
    ));
    let text = serde_json::to_string_pretty(record)? + "\n";
    write_atomic(&path, text.as_bytes()).context("writing this process's shard record")
}

/// The records of `shards/` in `out`, in file name order.
fn shard_records(out: &Path) -> anyhow::Result<Vec<serde_json::Value>> {
    json_files(&shards_dir(out))
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            serde_json::from_str(&text).with_context(|| format!("{}: not a record", path.display()))
        })
        .collect()
}

/// The records of the processes that ran parts of the sweep in `out`, with the folder.
pub(crate) fn records_of(out: &Path) -> anyhow::Result<Vec<(PathBuf, serde_json::Value)>> {
    provenance_of(&[out.to_path_buf()])
}

/// The records of the processes that ran parts of the sweep in `folders`: each folder's
/// `shards/` records, else (a folder written before they existed) its manifest, with the folder.
fn provenance_of(folders: &[PathBuf]) -> anyhow::Result<Vec<(PathBuf, serde_json::Value)>> {
    let mut all = Vec::new();
    for dir in folders {
        let records = shard_records(dir)?;
        if !records.is_empty() {
            all.extend(records.into_iter().map(|r| (dir.clone(), r)));
            continue;
        }
        let path = dir.join("manifest.json");
        if path.is_file() {
            let text = arson_orchestrator::input::read_text(
                &path,
                arson_orchestrator::input::MAX_SWEEP_BYTES * 64,
                "manifest",
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            let value: serde_json::Value = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a manifest", path.display()))?;
            all.push((dir.clone(), value));
        }
    }
    Ok(all)
}

/// What a complete sweep's manifest keeps of the processes that ran it (their records): the
/// sweep's source, file, fingerprint, overrides and job count (one sweep's, taken from the
/// first record: the job files were checked to be of one sweep), every job's configuration
/// (the union, by job), the start (the earliest) and `wall_s` (the processes' walls added: the
/// work it took), and per process its folder, shard, host, wall and times.
pub(crate) fn merge_provenance(
    manifest: &mut serde_json::Value,
    records: &[(PathBuf, serde_json::Value)],
) {
    if let Some((_, first)) = records.first() {
        for key in [
            "sweep_file",
            "sweep_source",
            "overrides",
            "fingerprint",
            "jobs_in_sweep",
        ] {
            if let Some(v) = first.get(key)
                && manifest.get(key).is_none()
            {
                manifest[key] = v.clone();
            }
        }
    }
    let mut configs: BTreeMap<u64, serde_json::Value> = BTreeMap::new();
    for c in manifest
        .get("configs")
        .and_then(|c| c.as_array())
        .into_iter()
        .flatten()
        .chain(
            records
                .iter()
                .filter_map(|(_, r)| r.get("configs").and_then(|c| c.as_array()))
                .flatten(),
        )
    {
        if let Some(job) = c.get("job").and_then(serde_json::Value::as_u64) {
            configs.entry(job).or_insert_with(|| c.clone());
        }
    }
    manifest["configs"] = serde_json::Value::Array(configs.into_values().collect());
    let start = records
        .iter()
        .filter_map(|(_, r)| r.get("start_unix_s").and_then(serde_json::Value::as_f64))
        .fold(f64::INFINITY, f64::min);
    if start.is_finite() {
        manifest["start_unix_s"] = start.into();
    }
    let wall_s: f64 = records
        .iter()
        .filter_map(|(_, r)| r.get("wall_s").and_then(serde_json::Value::as_f64))
        .sum();
    manifest["wall_s"] = wall_s.into();
    manifest["shards"] = records
        .iter()
        .map(|(dir, r)| {
            let field = |k: &str| r.get(k).cloned().unwrap_or(serde_json::Value::Null);
            json!({
                "folder": dir.display().to_string(),
                "shard": field("shard"),
                "host": field("host"),
                "pid": field("pid"),
                "units_run": field("units_run"),
                "wall_s": field("wall_s"),
                "start_unix_s": field("start_unix_s"),
                "end_unix_s": field("end_unix_s"),
                "machine": field("machine"),
            })
        })
        .collect();
}

/// Writes, into `out`, what a complete sweep's folder holds besides its job files: the tables,
/// the references kept with `references` over them, the figures and, last, `manifest` with the
/// figures' names. Each file is made in a staging folder of this process's inside `out` and
/// renamed into place, so two processes completing one shared folder at once each write whole
/// files, of the same bytes but for the manifest's times.
pub(crate) fn finish_folder(
    out: &Path,
    jobs: &BTreeMap<usize, JobResult>,
    references: &[Line],
    mut manifest: serde_json::Value,
) -> anyhow::Result<()> {
    let staging = out.join(format!(".staging-{}", writer_tag()));
    if staging.exists() {
        std::fs::remove_dir_all(&staging)
            .with_context(|| format!("removing {}", staging.display()))?;
    }
    std::fs::create_dir_all(&staging).with_context(|| format!("creating {}", staging.display()))?;
    let made = (|| -> anyhow::Result<()> {
        arson_lab::sweep::store::write_tables(&staging, jobs).context("writing the tables")?;
        let references = combined(out, references).context("reading the reference lines")?;
        write_lines(&staging, &references).context("keeping the reference lines")?;
        let (figures, _) = draw_figures(&staging, jobs, &references, &PlotOptions::default())?;
        manifest["figures"] = figures
            .iter()
            .map(|f| {
                let inside = Path::new(f).strip_prefix(&staging).unwrap_or(Path::new(f));
                serde_json::Value::from(out.join(inside).display().to_string())
            })
            .collect();
        write_manifest(&staging, &manifest).context("writing the manifest")?;
        move_into(&staging, out)
    })();
    let removed = std::fs::remove_dir_all(&staging);
    made?;
    removed.with_context(|| format!("removing {}", staging.display()))
}

/// Renames every file of `from` (and of its sub-folders) into `to`, the manifest last.
fn move_into(from: &Path, to: &Path) -> anyhow::Result<()> {
    let mut files: Vec<PathBuf> = Vec::new();
    let mut folders = vec![from.to_path_buf()];
    while let Some(dir) = folders.pop() {
        for entry in
            std::fs::read_dir(&dir).with_context(|| format!("reading {}", dir.display()))?
        {
            let path = entry?.path();
            if path.is_dir() {
                folders.push(path);
            } else {
                files.push(path);
            }
        }
    }
    files.sort_by_key(|p| {
        (
            p.file_name().is_some_and(|n| n == "manifest.json"),
            p.clone(),
        )
    });
    for file in files {
        let inside = file.strip_prefix(from).unwrap_or(&file);
        let target = to.join(inside);
        if let Some(dir) = target.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        std::fs::rename(&file, &target)
            .with_context(|| format!("moving {} to {}", file.display(), target.display()))?;
    }
    Ok(())
}

/// The Slurm plan of a folder (`slurm/plan.json`, written by `arson sweep --slurm`): its task
/// count and every unit `(job, first run, runs)` in unit order.
pub(crate) struct SlurmPlan {
    pub(crate) tasks: usize,
    pub(crate) units: Vec<(usize, u64, u64)>,
}

pub(crate) fn read_plan(out: &Path) -> Option<SlurmPlan> {
    let text = std::fs::read_to_string(out.join("slurm").join("plan.json")).ok()?;
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    let tasks = value.get("tasks")?.as_u64()? as usize;
    let units = value
        .get("units")?
        .as_array()?
        .iter()
        .filter_map(|u| {
            let u = u.as_array()?;
            Some((
                u.first()?.as_u64()? as usize,
                u.get(1)?.as_u64()?,
                u.get(2)?.as_u64()?,
            ))
        })
        .collect();
    Some(SlurmPlan { tasks, units })
}

/// What is missing of a sweep whose files say it has `total` jobs: the jobs, the runs there
/// are of those partly there, and with a Slurm plan, the tasks whose share it is.
fn missing_report(gathered: &Gathered, total: usize, plan: Option<&SlurmPlan>) -> String {
    let missing: Vec<usize> = (0..total)
        .filter(|id| !gathered.jobs.contains_key(id))
        .collect();
    let mut text = format!(
        "{} of the sweep's {total} jobs are missing: {}",
        missing.len(),
        id_ranges(&missing, 12)
    );
    for (id, (runs, present)) in &gathered.partial {
        let have: Vec<String> = present
            .iter()
            .map(|r| format!("{}-{}", r.start, r.end - 1))
            .collect();
        text.push_str(&format!(
            "; job {id} has runs {} of its {runs}",
            have.join(", ")
        ));
    }
    if let Some(plan) = plan {
        // A job of one unit is whole; counted in one pass.
        let mut units_of: BTreeMap<usize, usize> = BTreeMap::new();
        for &(job, _, _) in &plan.units {
            *units_of.entry(job).or_default() += 1;
        }
        let mut tasks: BTreeMap<usize, Vec<String>> = BTreeMap::new();
        for (k, &(job, first, runs)) in plan.units.iter().enumerate() {
            let unit = arson_lab::sweep::Unit {
                job,
                first_run: first,
                runs,
                whole: units_of.get(&job) == Some(&1),
            };
            if !gathered.has(&unit) {
                tasks
                    .entry(k % plan.tasks + 1)
                    .or_default()
                    .push(unit.to_string());
            }
        }
        for (task, units) in &tasks {
            let shown: Vec<&String> = units.iter().take(6).collect();
            text.push_str(&format!(
                "\nSlurm task {task} of {} (array id {task}) did not finish: {}{}",
                plan.tasks,
                shown
                    .iter()
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                if units.len() > shown.len() {
                    format!(" and {} more", units.len() - shown.len())
                } else {
                    String::new()
                }
            ));
        }
    }
    text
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
    let out = match (&args.out, args.inputs.as_slice()) {
        (Some(out), _) => out.clone(),
        (None, [one]) => one.clone(),
        (None, _) => {
            return Ok(refuse(
                &"--out DIR is required to merge several folders (one folder the shards \
                  shared is completed in place: arson merge DIR)",
            ));
        }
    };
    let in_place = args.out.is_none();
    let gathered = match gather(&args.inputs) {
        Ok(j) => j,
        Err(e) => return Ok(refuse(&e)),
    };
    if gathered.jobs.is_empty() && gathered.partial.is_empty() {
        return Ok(refuse(&"the folders hold no job files (jobs/job-*.json)"));
    }
    let total = gathered
        .jobs_in_sweep()
        .or_else(|| gathered.jobs.keys().last().map(|k| k + 1));
    let plan = args.inputs.first().and_then(|d| read_plan(d));
    let missing: Option<Vec<usize>> = gathered.jobs_in_sweep().map(|t| {
        (0..t)
            .filter(|id| !gathered.jobs.contains_key(id))
            .collect()
    });
    match (&missing, total) {
        (Some(ids), Some(total)) if !ids.is_empty() => {
            let which = missing_report(&gathered, total, plan.as_ref());
            if !args.allow_partial {
                let how = if in_place {
                    "`arson sweep FILE --out DIR --resume` runs what is missing; or \
                     --allow-partial to merge what there is"
                        .to_string()
                } else {
                    "give every shard's folder, or --allow-partial to merge what there is"
                        .to_string()
                };
                return Ok(refuse(&format!("{which}\n({how})")));
            }
            eprintln!("warning: merging a partial sweep: {which}");
        }
        (Some(_), _) => {}
        (None, _) => eprintln!(
            "warning: these job files do not record how many jobs the sweep has (written by an \
             older arson): whether the merge is complete is not checked"
        ),
    }
    let records = provenance_of(&args.inputs)?;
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
    if !in_place {
        for job in gathered.jobs.values() {
            write_job(&out, job).context("writing the merged folder")?;
        }
    }
    let mut manifest = json!({
        "arson": provenance(),
        "command": std::env::args().collect::<Vec<_>>(),
        "merged_from": args.inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "jobs_in_folder": gathered.jobs.len(),
        "missing_jobs": missing,
        "end_unix_s": unix_s(),
        "machine": machine(),
    });
    merge_provenance(&mut manifest, &records);
    finish_folder(&out, &gathered.jobs, &references, manifest)?;
    eprintln!(
        "merge: {} job(s) into {}",
        gathered.jobs.len(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Options of `arson merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' output folders, or the one folder they shared.
    #[arg(value_name = "DIR", required = true)]
    pub inputs: Vec<PathBuf>,
    /// The merged output folder [default, for one folder: that folder, completed in place].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// As for `arson sweep` [default: the lines the shards were given, kept in their
    /// references.csv].
    #[arg(long, value_name = "LABEL=FILE.csv")]
    pub reference: Vec<String>,
    /// Merge even when jobs of the sweep are missing (a shard not run yet); they are named
    /// [default: refuse, naming them].
    #[arg(long)]
    pub allow_partial: bool,
}
