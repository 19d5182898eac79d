//! A sweep's output folder.
//!
//! Every finished unit of work is one file in `jobs/`: a whole job `job-NNNNNN.json`, or a range
//! of its runs `job-NNNNNN.runs-F-E.json` (runs `F..E`, with `arson sweep --chunk-runs`). Each
//! is written to a temporary name of its writer's own and renamed, so an interrupted sweep
//! leaves only whole files, and processes sharing the folder (shards on several hosts over a
//! network file system) never write each other's: `--resume` runs exactly the units that have
//! none, and no row is lost or written twice. A job's ranges are put together when read
//! ([`gather`]): its runs in run order, its statistics over all of them, as one machine has
//! them. `runs.csv`, `summary.csv` and `baselines.csv` are always derived from the jobs, in job
//! order, and written only of a complete sweep into a shared folder ([`write_tables`], each
//! through a temporary file), so whoever writes them writes the bytes an unsharded sweep
//! writes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::baselines::Baselines;
use super::host::writer_tag;
use super::{Job, Sweep, Unit, value_text};
use arson_orchestrator::config::RawConfig;
use arson_orchestrator::scoring::{RunRecord, Summary, summarize};

/// The result of one job, as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobResult {
    /// The sweep file's fingerprint: job files of another sweep are never mixed in.
    pub fingerprint: u64,
    /// The sweep's name (its file's stem).
    pub sweep: String,
    /// The job's number.
    pub job: usize,
    /// The cell of the product.
    pub cell: usize,
    /// The policy.
    pub policy: String,
    /// `(axis key, value)` of the cell, in axis order.
    pub axes: Vec<(String, String)>,
    /// The runs.
    pub runs: Vec<RunRecord>,
    /// Their statistics.
    pub summary: Summary,
    /// The cell's psychic time and lower bound ([`super::baselines`]); absent in job files
    /// written before they existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baselines: Option<Baselines>,
    /// How many jobs the whole sweep has (so a merge can tell a missing shard); absent in job
    /// files written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jobs_in_sweep: Option<usize>,
    /// Every setting of the job, as options ([`arson_orchestrator::config::RunConfig::to_raw`]);
    /// absent in job files written before issue 35 (their tables leave those columns empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<RawConfig>,
    /// Of a file holding a range of the job's runs (`--chunk-runs`): its first run; absent for
    /// a whole job. `runs` and `summary` are then the range's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_run: Option<u64>,
    /// Of a range of runs: how many runs the whole job has.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runs_in_job: Option<u64>,
}

impl JobResult {
    /// The result of `job` of `sweep` from its runs and its cell's baselines.
    pub fn new(
        sweep: &Sweep,
        job: &Job,
        runs: Vec<RunRecord>,
        baselines: Option<Baselines>,
    ) -> Self {
        Self {
            fingerprint: sweep.fingerprint,
            sweep: sweep.name.clone(),
            job: job.id,
            cell: job.cell,
            policy: job.config.policy.name().to_string(),
            axes: sweep
                .axes
                .iter()
                .zip(&job.axis_values)
                .map(|(a, v)| (a.key.clone(), value_text(v)))
                .collect(),
            summary: summarize(&runs),
            runs,
            baselines,
            jobs_in_sweep: Some(sweep.jobs.len()),
            settings: Some(job.config.to_raw()),
            first_run: None,
            runs_in_job: None,
        }
    }

    /// The result of `unit` of `sweep` (a whole job, or a range of its runs) from its runs.
    pub fn of_unit(
        sweep: &Sweep,
        job: &Job,
        unit: &Unit,
        runs: Vec<RunRecord>,
        baselines: Option<Baselines>,
    ) -> Self {
        let mut result = Self::new(sweep, job, runs, baselines);
        if !unit.whole {
            result.first_run = Some(unit.first_run);
            result.runs_in_job = Some(job.config.runs);
        }
        result
    }

    /// Whether it holds a range of its job's runs, not the whole job.
    pub fn is_part(&self) -> bool {
        self.first_run.is_some()
    }

    /// The job's runs it holds.
    fn run_range(&self) -> std::ops::Range<u64> {
        let first = self.first_run.unwrap_or(0);
        first..first + self.runs.len() as u64
    }
}

/// A failure reading or writing the output folder.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// An I/O error on a file.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// Job files that do not belong together.
    #[error("{0}")]
    Mismatch(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |e| StoreError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The folder of job files.
pub fn jobs_dir(out: &Path) -> PathBuf {
    out.join("jobs")
}

/// The file of job `id`.
pub fn job_path(out: &Path, id: usize) -> PathBuf {
    jobs_dir(out).join(format!("job-{id:06}.json"))
}

/// The file of `unit`: its job's ([`job_path`]), or of a range of runs `job-NNNNNN.runs-F-E.json`.
pub fn unit_path(out: &Path, unit: &Unit) -> PathBuf {
    if unit.whole {
        return job_path(out, unit.job);
    }
    let range = unit.run_range();
    jobs_dir(out).join(format!(
        "job-{:06}.runs-{}-{}.json",
        unit.job, range.start, range.end
    ))
}

/// Writes `text` to `path` atomically: a temporary file of this process's beside it, then a
/// rename over `path`.
pub fn write_atomic(path: &Path, text: &[u8]) -> Result<(), StoreError> {
    let mut name = path.as_os_str().to_owned();
    name.push(format!(".tmp-{}", writer_tag()));
    let tmp = PathBuf::from(name);
    std::fs::write(&tmp, text).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))?;
    Ok(())
}

/// Writes a job's (or a range's) result atomically.
pub fn write_job(out: &Path, result: &JobResult) -> Result<(), StoreError> {
    let dir = jobs_dir(out);
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let path = match (result.first_run, result.runs_in_job) {
        (Some(first_run), Some(_)) => unit_path(
            out,
            &Unit {
                job: result.job,
                first_run,
                runs: result.runs.len() as u64,
                whole: false,
            },
        ),
        _ => job_path(out, result.job),
    };
    let text = serde_json::to_string(result).map_err(|e| StoreError::Mismatch(e.to_string()))?;
    write_atomic(&path, text.as_bytes())
}

/// The `.json` files of `dir`, in name order (none when there is no such folder).
pub fn json_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().and_then(|x| x.to_str()) == Some("json"))
        .collect();
    paths.sort();
    paths
}

/// Every whole file in `jobs/` of `out`, as written (whole jobs and ranges of runs; temporary
/// files of a write under way are ignored).
pub fn read_files(out: &Path) -> Result<Vec<JobResult>, StoreError> {
    let mut files = Vec::new();
    for path in json_files(&jobs_dir(out)) {
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let result: JobResult = serde_json::from_str(&text).map_err(|err| StoreError::Io {
            path: path.clone(),
            message: format!("not a job file: {err}"),
        })?;
        files.push(result);
    }
    Ok(files)
}

/// Every complete job in `out`, by job id: its whole file, or its ranges of runs put together.
pub fn read_jobs(out: &Path) -> Result<BTreeMap<usize, JobResult>, StoreError> {
    Ok(gather(&[out.to_path_buf()])?.jobs)
}

/// What folders hold of one sweep: its complete jobs, and the runs there are of the others.
#[derive(Debug, Default)]
pub struct Gathered {
    /// Every complete job, by id, whole ([`JobResult::is_part`] false).
    pub jobs: BTreeMap<usize, JobResult>,
    /// Of each job only partly there: its run count and the runs there are, as ranges.
    pub partial: BTreeMap<usize, (u64, Vec<std::ops::Range<u64>>)>,
    /// The sweep's fingerprint, as every file has it (none without files).
    pub fingerprint: Option<u64>,
}

impl Gathered {
    /// Whether `unit`'s runs are all there.
    pub fn has(&self, unit: &Unit) -> bool {
        if self.jobs.contains_key(&unit.job) {
            return true;
        }
        let range = unit.run_range();
        self.partial.get(&unit.job).is_some_and(|(_, present)| {
            present
                .iter()
                .any(|r| r.start <= range.start && range.end <= r.end)
        })
    }

    /// How many jobs the sweep has, as its files say.
    pub fn jobs_in_sweep(&self) -> Option<usize> {
        self.jobs.values().find_map(|j| j.jobs_in_sweep)
    }
}

/// Ids of the jobs of `sweep` complete in `out` and what there is of the others; a file of
/// another sweep is an error.
pub fn completed(out: &Path, sweep: &Sweep) -> Result<Gathered, StoreError> {
    let gathered = gather(&[out.to_path_buf()])?;
    if gathered.fingerprint.is_some_and(|f| f != sweep.fingerprint) {
        let job = gathered
            .jobs
            .keys()
            .chain(gathered.partial.keys())
            .next()
            .copied()
            .unwrap_or(0);
        return Err(StoreError::Mismatch(format!(
            "{} holds job {job} of another sweep file; use another --out folder",
            out.display()
        )));
    }
    Ok(gathered)
}

/// Writes a table made in memory to `path` atomically.
fn finish_csv(path: &Path, w: csv::Writer<Vec<u8>>) -> Result<(), StoreError> {
    let bytes = w.into_inner().map_err(|e| StoreError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, &bytes)
}

fn csv_err(path: &Path) -> impl Fn(csv::Error) -> StoreError + '_ {
    move |e| StoreError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes `runs.csv` and `summary.csv` from `jobs` (in job order).
pub fn write_tables(out: &Path, jobs: &BTreeMap<usize, JobResult>) -> Result<(), StoreError> {
    let axis_keys: Vec<String> = jobs
        .values()
        .next()
        .map(|j| j.axes.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    if let Some(j) = jobs
        .values()
        .find(|j| j.axes.iter().map(|(k, _)| k).ne(axis_keys.iter()))
    {
        return Err(StoreError::Mismatch(format!(
            "job {} has other axes than the others",
            j.job
        )));
    }
    std::fs::create_dir_all(out).map_err(io(out))?;

    // Every setting of a job beside its results, named as the option (the axes' and the
    // policy's columns are already there; summary.csv's `runs` is the count of runs).
    let setting_keys: Vec<String> = setting_values(&RawConfig::default())?
        .into_iter()
        .map(|(k, _)| k)
        .filter(|k| k != "policy" && !axis_keys.contains(k))
        .collect();
    let settings_of = |j: &JobResult, skip: &[&str]| -> Result<Vec<String>, StoreError> {
        let values: BTreeMap<String, String> = match &j.settings {
            Some(raw) => setting_values(raw)?.into_iter().collect(),
            None => BTreeMap::new(),
        };
        Ok(setting_keys
            .iter()
            .filter(|k| !skip.contains(&k.as_str()))
            .map(|k| values.get(k).cloned().unwrap_or_default())
            .collect())
    };

    let path = out.join("runs.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["job".to_string(), "cell".into(), "policy".into()];
    header.extend(axis_keys.iter().cloned());
    header.extend(setting_keys.iter().cloned());
    header.extend(RUN_COLUMNS.map(String::from));
    w.write_record(&header).map_err(csv_err(&path))?;
    for j in jobs.values() {
        let settings = settings_of(j, &[])?;
        for r in &j.runs {
            let mut row = vec![j.job.to_string(), j.cell.to_string(), j.policy.clone()];
            row.extend(j.axes.iter().map(|(_, v)| v.clone()));
            row.extend(settings.iter().cloned());
            row.extend([
                r.run.to_string(),
                r.run_seed.to_string(),
                r.found.to_string(),
                r.censored.to_string(),
                r.search_time_s.to_string(),
                r.errors.to_string(),
                r.samples.to_string(),
                r.fires_found.to_string(),
                r.distance_m.iter().sum::<f64>().to_string(),
                r.messages.sent.to_string(),
                r.messages.delivered.to_string(),
                r.messages.dropped.to_string(),
                r.messages.delayed.to_string(),
                r.messages.queued.to_string(),
                r.messages.queue_dropped.to_string(),
                r.duplicate_looks.to_string(),
                r.belief_spread.max_log_odds_gap.to_string(),
                r.belief_spread.confirmation_disagreements.to_string(),
            ]);
            w.write_record(&row).map_err(csv_err(&path))?;
        }
    }
    finish_csv(&path, w)?;

    let path = out.join("summary.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["job".to_string(), "cell".into(), "policy".into()];
    header.extend(axis_keys.iter().cloned());
    header.extend(setting_keys.iter().filter(|k| *k != "runs").cloned());
    header.extend(SUMMARY_COLUMNS.map(String::from));
    w.write_record(&header).map_err(csv_err(&path))?;
    for j in jobs.values() {
        let s = &j.summary;
        let text = |v: Option<f64>| v.map_or_else(String::new, |v| v.to_string());
        let mut row = vec![j.job.to_string(), j.cell.to_string(), j.policy.clone()];
        row.extend(j.axes.iter().map(|(_, v)| v.clone()));
        row.extend(settings_of(j, &["runs"])?);
        row.extend([
            s.runs.to_string(),
            s.found.to_string(),
            s.censored.to_string(),
            s.mean_search_time_s.to_string(),
            s.median_search_time_s.to_string(),
            s.q1_s.to_string(),
            s.q3_s.to_string(),
            text(s.ci95_lo_s),
            text(s.ci95_hi_s),
            s.error_ratio.to_string(),
        ]);
        // Cooperation: what share of the messages sent was delivered, and the means per run.
        let runs = j.runs.len().max(1) as f64;
        let mean = |f: fn(&RunRecord) -> f64| j.runs.iter().map(f).sum::<f64>() / runs;
        let (sent, delivered) = j.runs.iter().fold((0, 0), |(s, d), r| {
            (s + r.messages.sent, d + r.messages.delivered)
        });
        row.extend([
            if sent > 0 {
                (delivered as f64 / sent as f64).to_string()
            } else {
                String::new()
            },
            mean(|r| r.duplicate_looks as f64).to_string(),
            mean(|r| r.belief_spread.max_log_odds_gap).to_string(),
            mean(|r| r.belief_spread.confirmation_disagreements as f64).to_string(),
        ]);
        w.write_record(&row).map_err(csv_err(&path))?;
    }
    finish_csv(&path, w)?;
    write_baselines(out, jobs, &axis_keys)
}

/// `runs.csv`'s columns after the job's and its settings': a run's record (docs/OUTPUTS.md).
/// A nested field of the record is its path joined by `_` (`messages.sent` is
/// `messages_sent`); `total_distance_m` is the sum of its UAVs' `distance_m`.
pub const RUN_COLUMNS: [&str; 18] = [
    "run",
    "run_seed",
    "found",
    "censored",
    "search_time_s",
    "errors",
    "samples",
    "fires_found",
    "total_distance_m",
    "messages_sent",
    "messages_delivered",
    "messages_dropped",
    "messages_delayed",
    "messages_queued",
    "messages_queue_dropped",
    "duplicate_looks",
    "belief_spread_max_log_odds_gap",
    "belief_spread_confirmation_disagreements",
];

/// `summary.csv`'s columns after the job's and its settings': the job's [`Summary`] (the
/// names of `arson run --json`'s `summary`), then the cooperation's means.
pub const SUMMARY_COLUMNS: [&str; 14] = [
    "runs",
    "found",
    "censored",
    "mean_search_time_s",
    "median_search_time_s",
    "q1_s",
    "q3_s",
    "ci95_lo_s",
    "ci95_hi_s",
    "error_ratio",
    "delivered_share",
    "mean_duplicate_looks",
    "mean_belief_spread_max_log_odds_gap",
    "mean_belief_spread_confirmation_disagreements",
];

/// The options of `raw` as `(name, text)` in name order: a string as it is, a number or a
/// flag as JSON writes it, an unset option empty.
fn setting_values(raw: &RawConfig) -> Result<Vec<(String, String)>, StoreError> {
    let value = serde_json::to_value(raw)
        .map_err(|e| StoreError::Mismatch(format!("a job's settings: {e}")))?;
    let serde_json::Value::Object(map) = value else {
        return Err(StoreError::Mismatch(
            "a job's settings are not a table".into(),
        ));
    };
    Ok(map
        .into_iter()
        .map(|(k, v)| {
            let text = match v {
                serde_json::Value::Null => String::new(),
                serde_json::Value::String(s) => s,
                other => other.to_string(),
            };
            (k, text)
        })
        .collect())
}

/// Writes `baselines.csv`: a row per cell whose job files hold its baselines (the first job of
/// the cell that has them; every job of a cell computes the same).
fn write_baselines(
    out: &Path,
    jobs: &BTreeMap<usize, JobResult>,
    axis_keys: &[String],
) -> Result<(), StoreError> {
    let mut cells: BTreeMap<usize, (&JobResult, &Baselines)> = BTreeMap::new();
    for j in jobs.values() {
        if let Some(b) = &j.baselines {
            cells.entry(j.cell).or_insert((j, b));
        }
    }
    let path = out.join("baselines.csv");
    if cells.is_empty() {
        return match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(&path)(e)),
            _ => Ok(()),
        };
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["cell".to_string()];
    header.extend(axis_keys.iter().cloned());
    header.extend(
        [
            "psychic_mean_search_time_s",
            "psychic_ci95_lo_s",
            "psychic_ci95_hi_s",
            "bound_s",
            "bound_se_s",
        ]
        .map(String::from),
    );
    w.write_record(&header).map_err(csv_err(&path))?;
    for (cell, (j, b)) in cells {
        let text = |v: Option<f64>| v.map_or_else(String::new, |v| v.to_string());
        let mut row = vec![cell.to_string()];
        row.extend(j.axes.iter().map(|(_, v)| v.clone()));
        row.extend([
            b.psychic_mean_search_time_s.to_string(),
            text(b.psychic_ci95_lo_s),
            text(b.psychic_ci95_hi_s),
            b.bound_s.to_string(),
            b.bound_se_s.map_or_else(String::new, |se| se.to_string()),
        ]);
        w.write_record(&row).map_err(csv_err(&path))?;
    }
    finish_csv(&path, w)?;
    Ok(())
}

/// The jobs of the sweep that `jobs` lack, when their files say how many it has.
pub fn missing_jobs(jobs: &BTreeMap<usize, JobResult>) -> Option<Vec<usize>> {
    let total = jobs.values().find_map(|j| j.jobs_in_sweep)?;
    Some((0..total).filter(|id| !jobs.contains_key(id)).collect())
}

/// Job ids as short text: `3, 5-9, 12` (the first `most` runs of them, then how many more).
pub fn id_ranges(ids: &[usize], most: usize) -> String {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &id in ids {
        match runs.last_mut() {
            Some((_, hi)) if *hi + 1 == id => *hi = id,
            _ => runs.push((id, id)),
        }
    }
    let mut parts: Vec<String> = runs
        .iter()
        .take(most)
        .map(|&(lo, hi)| {
            if lo == hi {
                lo.to_string()
            } else {
                format!("{lo}-{hi}")
            }
        })
        .collect();
    if runs.len() > most {
        parts.push(format!("and {} more ranges", runs.len() - most));
    }
    parts.join(", ")
}

/// The job files of shard folders (or of one folder the shards shared), checked to belong
/// together: every file from the same sweep file, a job found twice the same, a run found twice
/// the same. A job in ranges of runs is complete when its ranges hold every run: it is then put
/// together as one machine has it (its runs in run order, their statistics, the baselines its
/// first range computed).
pub fn gather(inputs: &[PathBuf]) -> Result<Gathered, StoreError> {
    let mut whole: BTreeMap<usize, JobResult> = BTreeMap::new();
    let mut parts: BTreeMap<usize, Vec<JobResult>> = BTreeMap::new();
    let mut fingerprint: Option<u64> = None;
    for dir in inputs {
        for file in read_files(dir)? {
            let id = file.job;
            match fingerprint {
                Some(f) if f != file.fingerprint => {
                    return Err(StoreError::Mismatch(format!(
                        "{} holds job {id} of another sweep file than the other files",
                        dir.display()
                    )));
                }
                _ => fingerprint = Some(file.fingerprint),
            }
            if file.is_part() {
                parts.entry(id).or_default().push(file);
                continue;
            }
            match whole.get(&id) {
                Some(existing) if *existing != file => {
                    return Err(StoreError::Mismatch(format!(
                        "job {id} differs between two folders"
                    )));
                }
                _ => {
                    whole.insert(id, file);
                }
            }
        }
    }
    let mut gathered = Gathered {
        jobs: whole,
        partial: BTreeMap::new(),
        fingerprint,
    };
    for (id, files) in parts {
        if gathered.jobs.contains_key(&id) {
            continue;
        }
        let total = files.iter().find_map(|f| f.runs_in_job).unwrap_or(0);
        let mut by_run: BTreeMap<u64, &RunRecord> = BTreeMap::new();
        for f in &files {
            for (run, record) in f.run_range().zip(&f.runs) {
                if record.run != run {
                    return Err(StoreError::Mismatch(format!(
                        "job {id}: a file of its runs from {} holds run {} where run {run} \
                         belongs",
                        f.first_run.unwrap_or(0),
                        record.run
                    )));
                }
                match by_run.get(&run) {
                    Some(seen) if *seen != record => {
                        return Err(StoreError::Mismatch(format!(
                            "job {id}: run {run} differs between two files"
                        )));
                    }
                    _ => {
                        by_run.insert(run, record);
                    }
                }
            }
        }
        let complete = total > 0 && (0..total).all(|run| by_run.contains_key(&run));
        if !complete {
            gathered
                .partial
                .insert(id, (total, ranges_of(by_run.keys().copied())));
            continue;
        }
        let runs: Vec<RunRecord> = by_run.into_values().cloned().collect();
        // The first range computes the cell's baselines; a later range has none.
        let baselines = files
            .iter()
            .filter(|f| f.first_run == Some(0))
            .find_map(|f| f.baselines.clone());
        let Some(first) = files.first() else {
            continue;
        };
        gathered.jobs.insert(
            id,
            JobResult {
                summary: summarize(&runs),
                runs,
                baselines,
                first_run: None,
                runs_in_job: None,
                ..first.clone()
            },
        );
    }
    Ok(gathered)
}

/// Sorted run numbers as ranges of consecutive ones.
fn ranges_of(runs: impl Iterator<Item = u64>) -> Vec<std::ops::Range<u64>> {
    let mut out: Vec<std::ops::Range<u64>> = Vec::new();
    for run in runs {
        match out.last_mut() {
            Some(r) if r.end == run => r.end += 1,
            _ => out.push(run..run + 1),
        }
    }
    out
}

/// Writes gathered jobs into `out` with their tables.
pub fn write_merged(out: &Path, all: &BTreeMap<usize, JobResult>) -> Result<(), StoreError> {
    for job in all.values() {
        write_job(out, job)?;
    }
    write_tables(out, all)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 36: a job written in ranges of runs reads back as the job one machine writes
    /// (runs in run order, the summary over all of them); a range missing leaves it partial,
    /// and a folder of another sweep is refused even when it holds only ranges.
    #[test]
    fn ranges_of_runs_read_back_as_the_whole_job() {
        let text = "runs = 7\nseed = 2\npolicies = [\"greedy\"]\n[base]\ngrid = \"5x5\"\n";
        let sweep = Sweep::parse(Path::new("t.toml"), text, None).unwrap_or_else(|e| panic!("{e}"));
        let job = &sweep.jobs[0];
        let run = |range: std::ops::Range<u64>| {
            arson_orchestrator::experiment::run_inproc_runs(
                &job.config,
                range,
                arson_orchestrator::experiment::NO_PROGRESS,
            )
            .unwrap_or_else(|e| panic!("{e}"))
            .0
        };
        let whole_dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let whole = JobResult::new(&sweep, job, run(0..7), None);
        write_job(whole_dir.path(), &whole).unwrap_or_else(|e| panic!("{e}"));
        let parts_dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let units = sweep.units(Some(3));
        // Written out of order: the last range first.
        for unit in units.iter().skip(1).rev() {
            let part = JobResult::of_unit(&sweep, job, unit, run(unit.run_range()), None);
            write_job(parts_dir.path(), &part).unwrap_or_else(|e| panic!("{e}"));
        }
        let partial = completed(parts_dir.path(), &sweep).unwrap_or_else(|e| panic!("{e}"));
        assert!(partial.jobs.is_empty());
        let present: Vec<std::ops::Range<u64>> = std::iter::once(3..7).collect();
        assert_eq!(partial.partial.get(&0), Some(&(7, present)));
        assert!(partial.has(&units[1]) && !partial.has(&units[0]));
        let first = &units[0];
        let part = JobResult::of_unit(&sweep, job, first, run(first.run_range()), None);
        write_job(parts_dir.path(), &part).unwrap_or_else(|e| panic!("{e}"));
        let read = read_jobs(parts_dir.path()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(read.get(&0), Some(&whole));
        assert_eq!(
            read_jobs(whole_dir.path())
                .unwrap_or_else(|e| panic!("{e}"))
                .get(&0),
            Some(&whole)
        );
        let other = Sweep::parse(
            Path::new("t.toml"),
            &text.replace("seed = 2", "seed = 3"),
            None,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let only_ranges = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        write_job(only_ranges.path(), &part).unwrap_or_else(|e| panic!("{e}"));
        assert!(completed(only_ranges.path(), &other).is_err());
    }

    /// Regression: serde_json's default float parser read about one f64 in eight back an ulp
    /// off (100.47215172171107 came back as 100.47215172171109), so a resumed or merged
    /// sweep's job files could differ from the runs that wrote them. These values are some it
    /// misread.
    #[test]
    fn job_files_read_every_float_back_exactly() {
        for v in [
            100.47215172171107_f64,
            231.40097516489666,
            98.78108702314461,
            51.62947941987389,
        ] {
            let text = serde_json::to_string(&v).unwrap_or_default();
            let back: f64 = serde_json::from_str(&text).unwrap_or(f64::NAN);
            assert_eq!(back.to_bits(), v.to_bits(), "{text}");
        }
    }
}
