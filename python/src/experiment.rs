//! `arson.run`, `arson.bound`, `arson.compare`: the orchestrator's experiments, run with the
//! interpreter released, answering Ctrl-C, their results as `arson run --json` has them.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use arson_cli::build_info::stamped_json;
use arson_orchestrator::config::RunConfig;
use arson_orchestrator::engine::ipc::IpcOptions;
use arson_orchestrator::experiment::{
    ExperimentError, ExperimentResult, clear_interrupt, interrupt, run_experiment,
};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use serde_json::Value;

use crate::options::{configured, refused};

/// How often a long call looks for Ctrl-C and reports progress.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a thread of its own with the interpreter released; meanwhile calls
/// `progress(done, total)` (when given) and looks for Ctrl-C every [`POLL`]. On Ctrl-C (or an
/// exception of `progress`) the experiment is interrupted, waited for and the exception
/// raised.
pub(crate) fn blocking<T: Send>(
    py: Python<'_>,
    total: u64,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&(dyn Fn() + Sync)) -> T + Send,
) -> PyResult<T> {
    let done = AtomicU64::new(0);
    let (tx, rx) = mpsc::channel::<T>();
    // Waited on with the interpreter released, from this thread only.
    let rx = std::sync::Mutex::new(rx);
    std::thread::scope(|scope| {
        let done = &done;
        let worker = scope.spawn(move || {
            let out = work(&|| {
                done.fetch_add(1, Ordering::Relaxed);
            });
            let _ = tx.send(out);
        });
        let stop = |e: PyErr| {
            interrupt();
            let _ = worker.join();
            clear_interrupt();
            Err(e)
        };
        loop {
            let answer = py.detach(|| match rx.lock() {
                Ok(rx) => rx.recv_timeout(POLL),
                Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
            });
            if let Some(p) = progress
                && let Err(e) = p.call1((done.load(Ordering::Relaxed), total))
            {
                return stop(e);
            }
            match answer {
                Ok(out) => return Ok(out),
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err(
                        "the experiment's thread ended without a result (a panic: please report it)",
                    ));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
            }
            if let Err(e) = py.check_signals() {
                return stop(e);
            }
        }
    })
}

/// One experiment: its configuration's runs, on its engine.
fn experiment(
    py: Python<'_>,
    cfg: &RunConfig,
    options: &IpcOptions,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<ExperimentResult> {
    if cfg.transport.is_multi_process() {
        arson_transport::ipc::quiet_logs();
    }
    let _ = crate::policy::take_failure();
    let python_policy = cfg.policy.spec().name == crate::policy::PYTHON.name;
    let result = blocking(py, cfg.runs, progress, |on_run| {
        if python_policy && cfg.transport == arson_orchestrator::config::Transport::Inproc {
            // Every decision takes the interpreter: one thread, not several waiting for it
            // (the runs are the same on any number of threads).
            match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                Ok(pool) => pool.install(|| run_experiment(cfg, options, on_run)),
                Err(_) => run_experiment(cfg, options, on_run),
            }
        } else {
            run_experiment(cfg, options, on_run)
        }
    });
    if let Some(e) = crate::policy::take_failure() {
        clear_interrupt();
        return Err(e);
    }
    let result = result?;
    match result {
        Ok(r) => {
            if r.stopped.as_ref().is_some_and(|s| s.interrupted) {
                return Err(PyKeyboardInterrupt::new_err("interrupted"));
            }
            Ok(r)
        }
        Err(ExperimentError::Ipc(arson_orchestrator::engine::ipc::IpcError::Interrupted)) => {
            Err(PyKeyboardInterrupt::new_err("interrupted"))
        }
        Err(e) => Err(PyRuntimeError::new_err(format!(
            "running the experiment: {e}"
        ))),
    }
}

/// One column of the runs: its name, numpy dtype, shape and data (see [`Experiment::columns`]).
type Column = (String, String, Vec<usize>, Py<PyAny>);

/// The result of `arson.run`: what `arson run --json` prints, held in Rust until asked for.
#[pyclass(frozen, module = "arson._arson")]
pub(crate) struct Experiment {
    result: ExperimentResult,
}

/// A JSON text as Python objects (through Python's own parser: the numbers are those of the
/// text).
fn loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

fn encoded<T: serde::Serialize>(value: &T) -> PyResult<String> {
    stamped_json(value).map_err(|e| PyRuntimeError::new_err(format!("encoding as JSON: {e}")))
}

#[pymethods]
impl Experiment {
    /// The whole result as the JSON text `arson run --json` prints for the same options.
    fn json(&self) -> PyResult<String> {
        encoded(&self.result)
    }

    /// The effective configuration (`arson run --json`'s `config`), as a dict.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.result.config)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        loads(py, &text)
    }

    /// The statistics over the runs (`arson run --json`'s `summary`), as a dict.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.result.summary)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        loads(py, &text)
    }

    /// Why the experiment ended early, if it did, and the incidents of agent processes, as
    /// the JSON's `stopped` and `incidents` (dicts, `None` / empty when there are none).
    fn incidents<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&serde_json::json!({
            "stopped": self.result.stopped,
            "incidents": self.result.incidents,
        }))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        loads(py, &text)
    }

    /// Number of runs.
    fn __len__(&self) -> usize {
        self.result.runs.len()
    }

    /// The runs as columns, one per field of a run's record (nested fields joined with `_`:
    /// `messages_delivered`): `(name, dtype, shape, data)` with `data` the little-endian
    /// bytes of a numpy array of that dtype and shape, or, for a field of varying length
    /// (`lost`), a list of its values run by run. A number JSON writes as `null` (an
    /// infinite time) is NaN.
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Vec<Column>> {
        let rows: Vec<Value> = self
            .result
            .runs
            .iter()
            .map(serde_json::to_value)
            .collect::<Result<_, _>>()
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let mut out = Vec::new();
        let Some(first) = rows.first() else {
            return Ok(out);
        };
        let mut paths = Vec::new();
        leaf_paths(first, &mut Vec::new(), &mut paths);
        for path in paths {
            let values: Vec<&Value> = rows
                .iter()
                .map(|r| path.iter().fold(r, |v, k| &v[k.as_str()]))
                .collect();
            let name = path.join("_");
            out.push(column(py, name, &values)?);
        }
        Ok(out)
    }
}

/// The paths of `v`'s fields that are not objects (objects are walked into).
fn leaf_paths(v: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                prefix.push(k.clone());
                leaf_paths(child, prefix, out);
                prefix.pop();
            }
        }
        _ => out.push(prefix.clone()),
    }
}

/// What numpy type holds every value of a column, if one does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Bool,
    UInt,
    Float,
}

fn kind_of(v: &Value) -> Option<Kind> {
    match v {
        Value::Bool(_) => Some(Kind::Bool),
        Value::Number(n) if n.is_u64() => Some(Kind::UInt),
        Value::Number(_) | Value::Null => Some(Kind::Float),
        _ => None,
    }
}

fn widen(a: Kind, b: Kind) -> Option<Kind> {
    match (a, b) {
        (x, y) if x == y => Some(x),
        (Kind::UInt, Kind::Float) | (Kind::Float, Kind::UInt) => Some(Kind::Float),
        _ => None,
    }
}

/// The common kind of `values` (flattened one level when each is an array of one length).
fn common_kind<'a>(values: impl Iterator<Item = &'a Value>) -> Option<Kind> {
    let mut kind: Option<Kind> = None;
    for v in values {
        let k = kind_of(v)?;
        kind = Some(match kind {
            None => k,
            Some(prev) => widen(prev, k)?,
        });
    }
    kind
}

fn push(bytes: &mut Vec<u8>, kind: Kind, v: &Value) {
    match kind {
        Kind::Bool => bytes.push(u8::from(v.as_bool().unwrap_or(false))),
        Kind::UInt => bytes.extend_from_slice(&v.as_u64().unwrap_or(0).to_le_bytes()),
        Kind::Float => bytes.extend_from_slice(&v.as_f64().unwrap_or(f64::NAN).to_le_bytes()),
    }
}

fn dtype(kind: Kind) -> &'static str {
    match kind {
        Kind::Bool => "|b1",
        Kind::UInt => "<u8",
        Kind::Float => "<f8",
    }
}

fn column(py: Python<'_>, name: String, values: &[&Value]) -> PyResult<Column> {
    let n = values.len();
    // Scalars.
    if let Some(kind) = common_kind(values.iter().copied()) {
        let mut bytes = Vec::with_capacity(n * 8);
        values.iter().for_each(|v| push(&mut bytes, kind, v));
        let data = PyBytes::new(py, &bytes).into_any().unbind();
        return Ok((name, dtype(kind).into(), vec![n], data));
    }
    // Arrays of one shape (a number per UAV, a pair per fire).
    let shape_of = |v: &Value| -> Option<Vec<usize>> {
        let a = v.as_array()?;
        match a.first() {
            Some(Value::Array(inner)) => {
                let w = inner.len();
                a.iter()
                    .all(|x| x.as_array().is_some_and(|i| i.len() == w))
                    .then(|| vec![a.len(), w])
            }
            _ => Some(vec![a.len()]),
        }
    };
    let shape = values.first().and_then(|v| shape_of(v));
    let leaves = |v: &'_ Value| -> Vec<Value> {
        let mut flat = Vec::new();
        for x in v.as_array().into_iter().flatten() {
            match x {
                Value::Array(inner) => flat.extend(inner.iter().cloned()),
                other => flat.push(other.clone()),
            }
        }
        flat
    };
    if let Some(shape) = shape.filter(|s| s.iter().product::<usize>() > 0)
        && values.iter().all(|v| shape_of(v).as_ref() == Some(&shape))
    {
        let flat: Vec<Vec<Value>> = values.iter().map(|v| leaves(v)).collect();
        if let Some(kind) = common_kind(flat.iter().flatten()) {
            let mut bytes = Vec::with_capacity(n * shape.iter().product::<usize>() * 8);
            flat.iter()
                .flatten()
                .for_each(|v| push(&mut bytes, kind, v));
            let mut full = vec![n];
            full.extend(shape);
            let data = PyBytes::new(py, &bytes).into_any().unbind();
            return Ok((name, dtype(kind).into(), full, data));
        }
    }
    // Anything else: the values as Python objects, run by run.
    let text = serde_json::to_string(values).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let list = loads(py, &text)?.cast_into::<PyList>()?;
    Ok((name, "O".into(), vec![n], list.into_any().unbind()))
}

/// Runs one experiment (`arson run`): `options` are `arson run`'s, in snake case.
#[pyfunction]
#[pyo3(signature = (progress=None, **kwargs))]
pub(crate) fn run(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Experiment> {
    let (cfg, options) = configured(py, kwargs)?;
    let result = experiment(py, &cfg, &options, progress)?;
    Ok(Experiment { result })
}

/// The lower bound of `arson bound` for the options, as its JSON (a dict).
#[pyfunction]
#[pyo3(signature = (**kwargs))]
pub(crate) fn bound<'py>(
    py: Python<'py>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (cfg, _) = configured(py, kwargs)?;
    let b = blocking(py, cfg.runs, None, |_| {
        arson_orchestrator::bound::bound(&cfg)
    })?;
    loads(py, &encoded(&b)?)
}

/// `arson compare A B` for the options: A and B over the same runs, paired, with the bound and
/// the psychic time beside them, as its JSON (a dict).
#[pyfunction]
#[pyo3(signature = (a, b, progress=None, **kwargs))]
pub(crate) fn compare<'py>(
    py: Python<'py>,
    a: &str,
    b: &str,
    progress: Option<&Bound<'py, PyAny>>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    if kwargs.is_some_and(|k| k.contains("policy").unwrap_or(false)) {
        return Err(refused(
            "compare takes its two policies as arguments (compare(a, b, ...)), not policy=",
        ));
    }
    let mut results = Vec::with_capacity(3);
    let mut first: Option<RunConfig> = None;
    for policy in [a, b, "psychic"] {
        let with = PyDict::new(py);
        if let Some(k) = kwargs {
            with.update(k.as_mapping())?;
        }
        with.set_item("policy", policy)?;
        let (cfg, options) = configured(py, Some(&with))?;
        results.push(experiment(py, &cfg, &options, progress)?);
        first.get_or_insert(cfg);
    }
    let Some(cfg) = first else {
        return Err(PyRuntimeError::new_err("no configuration"));
    };
    let bound = blocking(py, cfg.runs, None, |_| {
        arson_orchestrator::bound::bound(&cfg)
    })?;
    let c = arson_lab::compare::compare(
        (a, &results[0].runs),
        (b, &results[1].runs),
        bound.bound_s,
        results[2].summary.mean_search_time_s,
    )
    .map_err(|e| PyRuntimeError::new_err(format!("pairing the runs: {e}")))?;
    loads(py, &encoded(&c)?)
}
