//! Sweeps: the cartesian product of axes over a base configuration, for several policies.
//!
//! A sweep file (TOML) holds `runs`, `seed`, `policies`, a `[base]` table with any `arson run` key
//! and an `[axes]` table whose keys are `arson run` keys and whose values are lists; optionally
//! `baselines = false` to skip each cell's psychic time and lower bound ([`baselines`]). Every cell of
//! the product, for every policy, is one *job*: an experiment of `runs` runs seeded with `seed`
//! (so every cell and policy sees the same fires, run by run). Jobs are numbered cell-major in
//! the order the axes are written (first axis slowest), policies fastest. Every job's
//! configuration is validated before any run, and a bad one is refused naming its key.

pub mod baselines;
pub mod claim;
pub mod host;
pub mod plots;
pub mod store;

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::{Table, Value};

use arson_orchestrator::config::{ConfigError, RawConfig, RunConfig, Transport, validate};

/// Most values one axis may list.
pub const MAX_AXIS_VALUES: usize = 10_000;

/// Most jobs a sweep may have (cells of the product times policies), counted before any is
/// built.
pub const MAX_SWEEP_JOBS: usize = 100_000;

/// A sweep file as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    runs: Option<i64>,
    seed: Option<u64>,
    policies: Option<Vec<String>>,
    base: Option<Table>,
    axes: Option<Table>,
    baselines: Option<bool>,
}

/// Why a sweep file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// The file could not be read.
    #[error("cannot read sweep file {}: {message}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// The file is not valid TOML, or has an unknown top-level key or a wrongly typed value.
    #[error("sweep file {}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A key of `[base]` or `[axes]`, or a value of an axis, is not allowed.
    #[error("sweep file {}: {what}: {message}", path.display())]
    Key {
        /// The file.
        path: PathBuf,
        /// Where (e.g. "axis `ptp`").
        what: String,
        /// What is wrong.
        message: String,
    },
    /// One cell of the product is an impossible configuration.
    #[error("sweep file {}: the cell {cell} is invalid: {source}", path.display())]
    Cell {
        /// The file.
        path: PathBuf,
        /// The cell, as `key = value` pairs.
        cell: String,
        /// Why.
        source: ConfigError,
    },
}

/// What the command line changes in a sweep file (`arson sweep --runs --seed --set`), e.g. for
/// a smoke test of a long sweep. A sweep with overrides is another sweep: its fingerprint
/// differs, so its jobs never mix with the file's own.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// Runs per job instead of the file's `runs`.
    pub runs: Option<i64>,
    /// The seed instead of the file's `seed`.
    pub seed: Option<u64>,
    /// `KEY=VALUE` over the file's `[base]` (any `arson run` key that is not an axis).
    pub set: Vec<String>,
}

impl Overrides {
    fn is_empty(&self) -> bool {
        *self == Overrides::default()
    }

    /// How they read in the fingerprint and the manifest.
    fn text(&self) -> String {
        format!(
            "runs={:?} seed={:?} set={:?}",
            self.runs, self.seed, self.set
        )
    }
}

/// One axis of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The `arson run` key.
    pub key: String,
    /// Its values, in the order written.
    pub values: Vec<Value>,
}

/// One experiment of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// The job's number, `cell * policies + policy`.
    pub id: usize,
    /// Index of the cell of the product.
    pub cell: usize,
    /// The value of every axis in this cell, as written (in axis order).
    pub axis_values: Vec<Value>,
    /// The validated configuration.
    pub config: RunConfig,
}

/// A validated sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The axes, in the order written.
    pub axes: Vec<Axis>,
    /// Every job, by id.
    pub jobs: Vec<Job>,
    /// The file's text (recorded in the manifest).
    pub source: String,
    /// A hash of the file's text: job files of another sweep are never mixed in.
    pub fingerprint: u64,
    /// The sweep's name: the file's stem (figure titles).
    pub name: String,
    /// Compute every cell's psychic time and lower bound ([`baselines`]); the file's
    /// `baselines = false` turns it off. Default true.
    pub baselines: bool,
}

/// The text of a TOML value as a CSV cell or label (strings without quotes).
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn fingerprint(text: &str) -> u64 {
    // FNV-1a over the bytes, then the project's mixer: stable across platforms and versions.
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in text.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    arson_protocol::keys::mix64(h)
}

/// The keys a sweep may set in `[base]`, `[axes]` or `--set`: those of `arson run` but the
/// three the file sets at its top level.
fn sweep_keys() -> impl Iterator<Item = String> {
    RawConfig::keys()
        .into_iter()
        .filter(|k| !["policy", "runs", "seed"].contains(&k.as_str()))
}

/// Refuses a key no `arson run` option has, listing the keys a sweep takes.
fn known_key(key: &str, what: impl FnOnce() -> String) -> Result<(), (String, String)> {
    if RawConfig::keys().iter().any(|k| k == key) {
        return Ok(());
    }
    Err((
        what(),
        format!(
            "no option is called `{key}`; a sweep's [base], [axes] and --set take {} \
             (policies, runs and seed are set at the top level)",
            sweep_keys().collect::<Vec<_>>().join(", ")
        ),
    ))
}

fn raw_from(table: Table) -> Result<RawConfig, String> {
    RawConfig::deserialize(Value::Table(table)).map_err(|e| e.message().to_string())
}

/// The keys whose values are paths of files.
const PATH_KEYS: [&str; 2] = ["prior-map", "fire-map"];

/// `value` of `key` as the jobs take it: a relative path of a map file is the sweep file's
/// `folder`'s (so a sweep runs from any folder); anything else as it is.
fn from_folder(key: &str, value: &Value, folder: &Path) -> Value {
    match value {
        Value::String(text) if PATH_KEYS.contains(&key) && Path::new(text).is_relative() => {
            Value::String(folder.join(text).to_string_lossy().into_owned())
        }
        other => other.clone(),
    }
}

impl Sweep {
    /// Reads and validates a sweep file; `transport` and `overrides` override the file's
    /// (sweeps default to `inproc`).
    pub fn from_file(
        path: &Path,
        transport: Option<Transport>,
        overrides: &Overrides,
    ) -> Result<Sweep, SweepError> {
        let text = arson_orchestrator::input::read_text(
            path,
            arson_orchestrator::input::MAX_SWEEP_BYTES,
            "sweep file",
        )
        .map_err(|e| SweepError::Read {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::parse_with(path, &text, transport, overrides)
    }

    /// Validates the text of a sweep file (`path` only names it in errors).
    pub fn parse(
        path: &Path,
        text: &str,
        transport: Option<Transport>,
    ) -> Result<Sweep, SweepError> {
        Self::parse_with(path, text, transport, &Overrides::default())
    }

    /// Validates the text of a sweep file with the command line's `overrides`: the file read,
    /// its `[base]` with the overrides, its axes, the count of jobs (bounded before any is
    /// built), then every job validated as `arson run` would.
    pub fn parse_with(
        path: &Path,
        text: &str,
        transport: Option<Transport>,
        overrides: &Overrides,
    ) -> Result<Sweep, SweepError> {
        let file: SweepFile = toml::from_str(text).map_err(|e| SweepError::Parse {
            path: path.to_path_buf(),
            message: arson_orchestrator::config::describe_toml_error(text, &e),
        })?;
        let folder = path.parent().unwrap_or(Path::new(""));
        let axis_keys: Vec<String> = file.axes.iter().flat_map(|a| a.keys().cloned()).collect();
        let base = base_table(path, file.base, folder, overrides, &axis_keys)?;
        let axes = read_axes(path, file.axes.unwrap_or_default())?;
        let policies = file.policies.unwrap_or_else(|| vec!["greedy".to_string()]);
        if policies.is_empty() {
            return Err(key_err(
                path,
                "`policies`",
                "name at least one policy".into(),
            ));
        }
        let jobs_wanted = count_jobs(path, &axes, policies.len())?;
        let plan = JobPlan {
            path,
            folder,
            base: &base,
            axes: &axes,
            policies: &policies,
            runs: overrides.runs.or(file.runs).unwrap_or(100),
            seed: overrides.seed.or(file.seed).unwrap_or(0),
            transport,
        };
        let jobs = plan.jobs(jobs_wanted)?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        Ok(Sweep {
            axes,
            jobs,
            source: text.to_string(),
            fingerprint: if overrides.is_empty() {
                fingerprint(text)
            } else {
                fingerprint(&format!("{text}\n# overrides: {}", overrides.text()))
            },
            name,
            baselines: file.baselines.unwrap_or(true),
        })
    }

    /// The jobs of shard `index` of `count` (job ids congruent to `index` modulo `count`).
    pub fn shard(&self, index: usize, count: usize) -> impl Iterator<Item = &Job> {
        self.jobs.iter().filter(move |j| j.id % count == index)
    }

    /// The sweep's units of work: each job whole, or with `chunk_runs`, each job's runs in
    /// ranges of at most that many (job after job, the ranges in run order). Run `i` of a job
    /// has the seed it has in the whole job, so the ranges' runs together are the job's.
    pub fn units(&self, chunk_runs: Option<u64>) -> Vec<Unit> {
        let mut units = Vec::with_capacity(self.jobs.len());
        for job in &self.jobs {
            let runs = job.config.runs;
            match chunk_runs.filter(|&c| c > 0 && c < runs) {
                None => units.push(Unit {
                    job: job.id,
                    first_run: 0,
                    runs,
                    whole: true,
                }),
                Some(chunk) => {
                    let mut first = 0;
                    while first < runs {
                        let n = chunk.min(runs - first);
                        units.push(Unit {
                            job: job.id,
                            first_run: first,
                            runs: n,
                            whole: false,
                        });
                        first += n;
                    }
                }
            }
        }
        units
    }
}

/// A unit of a sweep's work: runs `first_run..first_run + runs` of one job ([`Sweep::units`]).
/// Shard `i` of `n` runs the units whose index in [`Sweep::units`] is `i` modulo `n`; without
/// chunks a unit is a job and its index is the job's number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    /// The job.
    pub job: usize,
    /// Its first run.
    pub first_run: u64,
    /// How many runs.
    pub runs: u64,
    /// Whether it is the whole job.
    pub whole: bool,
}

impl std::fmt::Display for Unit {
    /// `job 3`, or `job 3 runs 500-999` for a range of its runs.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.whole {
            write!(f, "job {}", self.job)
        } else {
            write!(
                f,
                "job {} runs {}-{}",
                self.job,
                self.first_run,
                (self.first_run + self.runs).saturating_sub(1)
            )
        }
    }
}

impl Unit {
    /// Its runs, as run numbers of the job.
    pub fn run_range(&self) -> std::ops::Range<u64> {
        self.first_run..self.first_run + self.runs
    }
}

/// The units of shard `index` of `count` (`index` 0-based).
pub fn shard_units(units: &[Unit], index: usize, count: usize) -> Vec<Unit> {
    units
        .iter()
        .enumerate()
        .filter(|(k, _)| k % count == index)
        .map(|(_, u)| *u)
        .collect()
}

/// A refusal of the sweep file at `path`, naming `what` is wrong.
fn key_err(path: &Path, what: impl Into<String>, message: String) -> SweepError {
    SweepError::Key {
        path: path.to_path_buf(),
        what: what.into(),
        message,
    }
}

/// The `[base]` table with its paths taken from the file's folder and the command line's
/// `--set` over it, each key checked (`policy`, `runs`, `seed` and the axes are not base keys).
fn base_table(
    path: &Path,
    base: Option<Table>,
    folder: &Path,
    overrides: &Overrides,
    axis_keys: &[String],
) -> Result<Table, SweepError> {
    let mut base = base.unwrap_or_default();
    for (key, value) in base.iter_mut() {
        *value = from_folder(key, value, folder);
    }
    let unknown = |(what, message)| key_err(path, what, message);
    // The keys first, so that one a sweep does not take is named with those it does.
    for assignment in &overrides.set {
        let key = assignment.split_once('=').map_or("", |(k, _)| k.trim());
        if ["policy", "runs", "seed"].contains(&key) {
            return Err(key_err(
                path,
                format!("--set {key}"),
                "give --runs N or --seed S; the policies are the file's `policies`".into(),
            ));
        }
        if !key.is_empty() {
            known_key(key, || format!("--set {key}")).map_err(unknown)?;
        }
    }
    let set = arson_orchestrator::config::assignments(&overrides.set)
        .map_err(|e| key_err(path, "--set", e.to_string()))?;
    for (key, value) in set {
        if axis_keys.contains(&key) {
            return Err(key_err(
                path,
                format!("--set {key}"),
                format!("`{key}` is an axis of the sweep; edit its list in the file"),
            ));
        }
        base.insert(key, value);
    }
    for reserved in ["policy", "runs", "seed"] {
        if base.contains_key(reserved) {
            let instead = if reserved == "policy" {
                "policies"
            } else {
                reserved
            };
            return Err(key_err(
                path,
                format!("[base] key `{reserved}`"),
                format!("set `{instead}` at the top level of the sweep file"),
            ));
        }
    }
    for key in base.keys() {
        known_key(key, || format!("[base] key `{key}`")).map_err(unknown)?;
    }
    raw_from(base.clone()).map_err(|m| key_err(path, "[base]", m))?;
    Ok(base)
}

/// The axes of the file, each a non-empty list of at most [`MAX_AXIS_VALUES`] values of a key
/// `arson run` takes, each value checked alone.
fn read_axes(path: &Path, table: Table) -> Result<Vec<Axis>, SweepError> {
    let mut axes = Vec::new();
    for (key, value) in table {
        let what = || format!("axis `{key}`");
        let Value::Array(values) = value else {
            return Err(key_err(
                path,
                what(),
                "an axis is a list of values, e.g. [0.9, 0.75]".into(),
            ));
        };
        if values.is_empty() {
            return Err(key_err(
                path,
                what(),
                "an axis needs at least one value".into(),
            ));
        }
        if values.len() > MAX_AXIS_VALUES {
            return Err(key_err(
                path,
                what(),
                format!(
                    "it lists {} values; an axis may list at most {MAX_AXIS_VALUES}",
                    values.len()
                ),
            ));
        }
        if ["policy", "runs", "seed"].contains(&key.as_str()) {
            return Err(key_err(
                path,
                what(),
                "policies, runs and seed are set at the top level".into(),
            ));
        }
        known_key(&key, what).map_err(|(what, message)| key_err(path, what, message))?;
        for v in &values {
            let mut t = Table::new();
            t.insert(key.clone(), v.clone());
            raw_from(t).map_err(|m| key_err(path, format!("axis `{key}` value {v}"), m))?;
        }
        axes.push(Axis { key, values });
    }
    Ok(axes)
}

/// The number of jobs (cells times policies), counted with checked products and refused above
/// [`MAX_SWEEP_JOBS`] naming every axis and its length, before any job is built.
fn count_jobs(path: &Path, axes: &[Axis], policies: usize) -> Result<usize, SweepError> {
    axes.iter()
        .try_fold(policies, |n, a| n.checked_mul(a.values.len()))
        .filter(|&n| n <= MAX_SWEEP_JOBS)
        .ok_or_else(|| {
            let mut sizes: Vec<String> = axes
                .iter()
                .map(|a| format!("{} ({})", a.key, a.values.len()))
                .collect();
            sizes.push(format!("policies ({policies})"));
            key_err(
                path,
                "the product of the axes",
                format!(
                    "{} make more than {MAX_SWEEP_JOBS} jobs, the most a sweep may have: split \
                     it into several sweep files",
                    sizes.join(" x ")
                ),
            )
        })
}

/// What every job of a sweep is made from.
struct JobPlan<'a> {
    path: &'a Path,
    folder: &'a Path,
    base: &'a Table,
    axes: &'a [Axis],
    policies: &'a [String],
    runs: i64,
    seed: u64,
    transport: Option<Transport>,
}

impl JobPlan<'_> {
    /// Every job, cell after cell (mixed radix over the axes, first axis slowest), each cell's
    /// policies in the file's order, each validated as `arson run` would.
    fn jobs(&self, wanted: usize) -> Result<Vec<Job>, SweepError> {
        let cells = wanted / self.policies.len();
        let mut jobs = Vec::with_capacity(wanted);
        for cell in 0..cells {
            let mut rest = cell;
            let mut axis_values = vec![Value::Boolean(false); self.axes.len()];
            for (i, axis) in self.axes.iter().enumerate().rev() {
                axis_values[i] = axis.values[rest % axis.values.len()].clone();
                rest /= axis.values.len();
            }
            for policy in self.policies {
                let config = self.config(&axis_values, policy)?;
                jobs.push(Job {
                    id: jobs.len(),
                    cell,
                    axis_values: axis_values.clone(),
                    config,
                });
            }
        }
        Ok(jobs)
    }

    /// The validated configuration of one cell's policy.
    fn config(&self, axis_values: &[Value], policy: &str) -> Result<RunConfig, SweepError> {
        let mut table = self.base.clone();
        for (axis, v) in self.axes.iter().zip(axis_values) {
            table.insert(axis.key.clone(), from_folder(&axis.key, v, self.folder));
        }
        table.insert("policy".into(), Value::String(policy.to_string()));
        let mut raw = raw_from(table).map_err(|m| key_err(self.path, "a cell", m))?;
        raw.runs = Some(self.runs);
        raw.seed = Some(self.seed);
        if let Some(t) = self.transport {
            raw.transport = Some(t.name().to_string());
        } else if raw.transport.is_none() {
            raw.transport = Some("inproc".into());
        }
        validate(&raw).map_err(|source| {
            let mut parts: Vec<String> = self
                .axes
                .iter()
                .zip(axis_values)
                .map(|(a, v)| format!("{} = {v}", a.key))
                .collect();
            parts.push(format!("policy = {policy:?}"));
            SweepError::Cell {
                path: self.path.to_path_buf(),
                cell: parts.join(", "),
                source,
            }
        })
    }
}

/// Most shards (or tasks) a sweep may be split into.
pub const MAX_SHARDS: usize = 100_000;

/// Parses `--shard i/n`: shard `i` of `n`, numbered from 0 (0 <= i < n). `n/n` is refused
/// with a pointer to `--task`, whose numbers start at 1 as Slurm's array ids do.
pub fn parse_shard(text: &str) -> Result<(usize, usize), ConfigError> {
    let (i, n) = parse_fraction(
        text,
        "shard",
        "i/n with whole numbers 0 <= i < n, e.g. 0/4 (numbered from 0)",
    )?;
    if i == n {
        return Err(ConfigError::Invalid {
            key: "shard",
            value: format!("{text:?}"),
            allowed: format!(
                "i/n numbered from 0, 0 <= i < n (shard {n}/{n} does not exist); for numbers from 1, as Slurm's $SLURM_ARRAY_TASK_ID of --array=1-{n}, give --task {n}/{n}"
            ),
        });
    }
    if i > n {
        return Err(ConfigError::Invalid {
            key: "shard",
            value: format!("{text:?}"),
            allowed: "i/n with whole numbers 0 <= i < n, e.g. 0/4 (numbered from 0)".into(),
        });
    }
    Ok((i, n))
}

/// Parses `--task t/n`: task `t` of `n`, numbered from 1 as Slurm's array ids of
/// `--array=1-n` (1 <= t <= n); shard `t - 1`. `0/n` is refused with a pointer to `--shard`.
pub fn parse_task(text: &str) -> Result<(usize, usize), ConfigError> {
    let (t, n) = parse_fraction(
        text,
        "task",
        "t/n with whole numbers 1 <= t <= n, e.g. 1/4 (numbered from 1)",
    )?;
    if t == 0 {
        return Err(ConfigError::Invalid {
            key: "task",
            value: format!("{text:?}"),
            allowed: format!(
                "t/n numbered from 1, 1 <= t <= n (as Slurm's --array=1-{n}; task 0 does not exist); for numbers from 0 give --shard 0/{n}"
            ),
        });
    }
    if t > n {
        return Err(ConfigError::Invalid {
            key: "task",
            value: format!("{text:?}"),
            allowed: "t/n with whole numbers 1 <= t <= n, e.g. 1/4 (numbered from 1)".into(),
        });
    }
    Ok((t - 1, n))
}

/// `a/b` as two whole numbers, `b` from 1 to [`MAX_SHARDS`].
fn parse_fraction(
    text: &str,
    key: &'static str,
    allowed: &str,
) -> Result<(usize, usize), ConfigError> {
    let bad = || ConfigError::Invalid {
        key,
        value: format!("{text:?}"),
        allowed: allowed.into(),
    };
    let (a, b) = text.split_once('/').ok_or_else(bad)?;
    let a: usize = a.trim().parse().map_err(|_| bad())?;
    let b: usize = b.trim().parse().map_err(|_| bad())?;
    if b == 0 || b > MAX_SHARDS {
        return Err(ConfigError::Invalid {
            key,
            value: format!("{text:?}"),
            allowed: format!("{allowed}, with n from 1 to {MAX_SHARDS}"),
        });
    }
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Sweep, SweepError> {
        Sweep::parse(Path::new("t.toml"), text, None)
    }

    #[test]
    fn shards_count_from_0_and_tasks_from_1_and_each_refuses_the_other() {
        assert_eq!(parse_shard("0/4").ok(), Some((0, 4)));
        assert_eq!(parse_shard("3/4").ok(), Some((3, 4)));
        assert_eq!(parse_task("1/4").ok(), Some((0, 4)));
        assert_eq!(parse_task("4/4").ok(), Some((3, 4)));
        let e = parse_shard("4/4")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("--task 4/4"), "{e}");
        let e = parse_task("0/4")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("--shard 0/4"), "{e}");
        for bad in ["5/4", "1/0", "x/4", "1", "-1/4"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        for bad in ["5/4", "1/0", "x/4", "1"] {
            assert!(parse_task(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn chunks_tile_every_job_in_run_order() {
        let sweep =
            parse("runs = 10\npolicies = [\"random\", \"greedy\"]\n[axes]\nptp = [0.6, 0.9]\n")
                .unwrap_or_else(|e| panic!("{e}"));
        let whole = sweep.units(None);
        assert_eq!(whole.len(), 4);
        assert!(
            whole
                .iter()
                .enumerate()
                .all(|(k, u)| u.job == k && u.whole && u.runs == 10)
        );
        assert_eq!(sweep.units(Some(10)), whole);
        let chunks = sweep.units(Some(4));
        assert_eq!(chunks.len(), 12);
        for job in 0..4 {
            let ranges: Vec<_> = chunks
                .iter()
                .filter(|u| u.job == job)
                .map(Unit::run_range)
                .collect();
            assert_eq!(ranges, vec![0..4, 4..8, 8..10], "job {job}");
        }
        // Shards split the units and together hold each once.
        let mut seen: Vec<Unit> = (0..5).flat_map(|i| shard_units(&chunks, i, 5)).collect();
        seen.sort_by_key(|u| (u.job, u.first_run));
        assert_eq!(seen, chunks);
    }

    /// Regression: a sweep whose axes multiply to 10^9 jobs aborted in `Sweep::parse` with
    /// "memory allocation of 296000000000 bytes failed". The count is refused before anything
    /// is built, naming each axis's length.
    #[test]
    fn a_product_of_a_billion_jobs_is_refused_before_it_is_built() {
        // Three axes of 1000 values: 10^9 cells, counted, never built.
        let values = (1..=1000)
            .map(|i| format!("{}", 100.0 + f64::from(i)))
            .collect::<Vec<_>>()
            .join(",");
        let text =
            format!("[axes]\ncell-m = [{values}]\nspeed = [{values}]\ncircle-m = [{values}]\n");
        let e = parse(&text)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("the product of the axes"), "{e}");
        assert!(
            e.contains("cell-m (1000) x speed (1000) x circle-m (1000) x policies (1)"),
            "{e}"
        );
        assert!(
            e.contains(&format!("more than {MAX_SWEEP_JOBS} jobs")),
            "{e}"
        );
    }

    #[test]
    fn an_axis_of_too_many_values_is_refused() {
        let values: Vec<String> = (0..=MAX_AXIS_VALUES)
            .map(|i| format!("{}", i % 9 + 1))
            .collect();
        let e = parse(&format!("[axes]\nfires = [{}]\n", values.join(",")))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains(&format!("it lists {} values", MAX_AXIS_VALUES + 1)),
            "{e}"
        );
    }

    #[test]
    fn product_in_written_order_first_axis_slowest_policies_fastest() {
        let s = parse("runs = 3\nseed = 9\npolicies = [\"greedy\", \"coverage\"]\n[base]\ngrid = \"6x6\"\n[axes]\nptp = [0.9, 0.75]\npfp = [0.0, 0.05, 0.1]\n")
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            s.axes.iter().map(|a| a.key.as_str()).collect::<Vec<_>>(),
            ["ptp", "pfp"]
        );
        assert_eq!(s.jobs.len(), 12);
        let j = &s.jobs[3];
        assert_eq!((j.id, j.cell), (3, 1));
        assert_eq!(j.axis_values, vec![Value::Float(0.9), Value::Float(0.05)]);
        assert_eq!(j.config.policy.name(), "coverage");
        assert_eq!(
            (
                j.config.sensor.p_tp,
                j.config.sensor.p_fp,
                j.config.runs,
                j.config.seed
            ),
            (0.9, 0.05, 3, 9)
        );
        assert_eq!(j.config.grid_a, 6);
        assert_eq!(j.config.transport, Transport::Inproc);
        assert_eq!(s.shard(1, 5).map(|j| j.id).collect::<Vec<_>>(), [1, 6, 11]);
    }

    #[test]
    fn map_paths_are_the_sweep_files_folders_and_other_values_stay() {
        let folder = Path::new("/data/sweeps");
        let rel = Value::String("maps/right.csv".into());
        assert_eq!(
            from_folder("prior-map", &rel, folder),
            Value::String("/data/sweeps/maps/right.csv".into())
        );
        assert_eq!(
            from_folder("fire-map", &Value::String("/abs.csv".into()), folder),
            Value::String("/abs.csv".into())
        );
        assert_eq!(
            from_folder("grid", &Value::String("9x6".into()), folder),
            Value::String("9x6".into())
        );
    }

    #[test]
    fn bad_sweeps_are_refused_naming_the_key() {
        let cases = [
            ("[axes]\nptpp = [0.9]\n", "ptpp"),
            ("[axes]\nptp = []\n", "ptp"),
            ("[axes]\nptp = 0.9\n", "ptp"),
            ("[axes]\nptp = [\"high\"]\n", "ptp"),
            ("[base]\nspeed = \"fast\"\n", "[base]"),
            ("[base]\npolicy = \"greedy\"\n", "policy"),
            ("policies = []\n", "policies"),
            ("policies = [\"clever\"]\n", "policy"),
            ("runz = 3\n", "runz"),
            ("[axes]\nptp = [0.9, 0.05]\npfp = [0.1]\n", "ptp = 0.05"),
            (
                "[axes]\nagents = [1, 20]\n[base]\ngrid = \"10x10\"\n",
                "agents",
            ),
        ];
        for (text, needle) in cases {
            let full = format!("policies = [\"coverage\"]\n{text}");
            let text = if text.starts_with("policies") {
                text.to_string()
            } else {
                full
            };
            match parse(&text) {
                Ok(_) => panic!("accepted: {text}"),
                Err(e) => assert!(e.to_string().contains(needle), "{text}: {e}"),
            }
        }
    }

    #[test]
    fn shards() {
        assert_eq!(parse_shard("0/4").ok(), Some((0, 4)));
        assert_eq!(parse_shard("3/4").ok(), Some((3, 4)));
        for bad in ["4/4", "1/0", "a/b", "1", "-1/3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }
}
