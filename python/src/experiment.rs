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
use numpy::{PyArray1, PyArrayMethods as _};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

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
            // On that thread the interpreter's thread state is made once and kept (attached,
            // then detached for the run): each decision then takes the interpreter back
            // cheaply, instead of making and dropping a thread state every time.
            let run = || run_experiment(cfg, options, on_run);
            match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                Ok(pool) => pool.install(|| Python::attach(|py| py.detach(run))),
                Err(_) => run(),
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
    /// `messages_delivered`): `(name, kind, shape, data)`, `data` a numpy array (kind
    /// `array`) or, for a field of varying length (`lost`, `restarted`), a list of its values
    /// run by run (kind `O`).
    /// (`python/tests/test_run.py` holds the names to the JSON record's fields.)
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Vec<Column>> {
        let runs = &self.result.runs;
        let n = runs.len();
        let mut out = Columns {
            py,
            n,
            out: Vec::new(),
        };
        // The scalar fields in one pass over the records (a pass per field reads every
        // record again: slower by the number of fields at 100 000 runs).
        let names = scalar_names();
        let mut buffers: Vec<Buffer> = names
            .iter()
            .map(|(_, kind)| match kind {
                Scalar::U(_) => Buffer::U(Vec::with_capacity(n)),
                Scalar::F(_) => Buffer::F(Vec::with_capacity(n)),
                Scalar::B(_) => Buffer::B(Vec::with_capacity(n)),
            })
            .collect();
        for r in runs {
            for (buffer, value) in buffers.iter_mut().zip(scalars(r)) {
                match (buffer, value) {
                    (Buffer::U(b), Scalar::U(v)) => b.push(v),
                    (Buffer::F(b), Scalar::F(v)) => b.push(v),
                    (Buffer::B(b), Scalar::B(v)) => b.push(v),
                    _ => {}
                }
            }
        }
        for ((name, _), buffer) in names.iter().zip(buffers) {
            let array = match buffer {
                Buffer::U(v) => PyArray1::from_vec(py, v).into_any(),
                Buffer::F(v) => PyArray1::from_vec(py, v).into_any(),
                Buffer::B(v) => PyArray1::from_vec(py, v).into_any(),
            };
            out.array(name, array);
        }
        let fires = runs.first().map_or(0, |r| r.fires.len());
        if runs.iter().all(|r| r.fires.len() == fires) {
            let cells: Vec<u64> = runs
                .iter()
                .flat_map(|r| r.fires.iter().flat_map(|c| c.pair()).map(u64::from))
                .collect();
            let cells = PyArray1::from_vec(py, cells).reshape([n, fires, 2])?;
            out.array("fires", cells.into_any());
        } else {
            out.objects("fires", runs.iter().map(|r| &r.fires))?;
        }
        let m = self.result.config.agents as usize;
        let distances: Vec<f64> = runs
            .iter()
            .flat_map(|r| (0..m).map(move |u| r.distance_m.get(u).copied().unwrap_or(f64::NAN)))
            .collect();
        let distances = PyArray1::from_vec(py, distances).reshape([n, m])?;
        out.array("distance_m", distances.into_any());
        out.events("lost", runs.iter().map(|r| &r.lost[..]))?;
        out.events("restarted", runs.iter().map(|r| &r.restarted[..]))?;
        Ok(out.out)
    }
}

/// The values of one scalar column.
enum Buffer {
    U(Vec<u64>),
    F(Vec<f64>),
    B(Vec<bool>),
}

/// A scalar field of a run's record.
#[derive(Debug, Clone, Copy)]
enum Scalar {
    U(u64),
    F(f64),
    B(bool),
}

/// The scalar fields of a record, in [`scalar_names`]' order.
fn scalars(r: &arson_orchestrator::scoring::RunRecord) -> Vec<Scalar> {
    use Scalar::{B, F, U};
    let m = &r.messages;
    let mut v = vec![
        U(r.run),
        U(r.run_seed),
        B(r.found),
        U(u64::from(r.fires_found)),
        B(r.censored),
        F(r.search_time_s),
        U(u64::from(r.errors)),
        U(r.samples),
        U(m.sent),
        U(m.delivered),
        U(m.dropped),
        U(m.delayed),
        U(m.queued),
        U(m.queue_dropped),
        U(r.duplicate_looks),
        F(r.belief_spread.max_log_odds_gap),
        U(r.belief_spread.confirmation_disagreements),
    ];
    v.extend(
        arson_protocol::rejection::Rejection::ALL
            .into_iter()
            .map(|kind| U(r.rejected_messages.0[kind.index()])),
    );
    v
}

/// The names of [`scalars`]' fields (nested ones joined with `_`), each with a value of its
/// kind.
fn scalar_names() -> Vec<(String, Scalar)> {
    use Scalar::{B, F, U};
    let fixed = [
        ("run", U(0)),
        ("run_seed", U(0)),
        ("found", B(false)),
        ("fires_found", U(0)),
        ("censored", B(false)),
        ("search_time_s", F(0.0)),
        ("errors", U(0)),
        ("samples", U(0)),
        ("messages_sent", U(0)),
        ("messages_delivered", U(0)),
        ("messages_dropped", U(0)),
        ("messages_delayed", U(0)),
        ("messages_queued", U(0)),
        ("messages_queue_dropped", U(0)),
        ("duplicate_looks", U(0)),
        ("belief_spread_max_log_odds_gap", F(0.0)),
        ("belief_spread_confirmation_disagreements", U(0)),
    ];
    fixed
        .into_iter()
        .map(|(n, k)| (n.to_string(), k))
        .chain(
            arson_protocol::rejection::Rejection::ALL
                .into_iter()
                .map(|kind| (format!("rejected_messages_{}", kind.key()), U(0))),
        )
        .collect()
}

/// The columns being made.
struct Columns<'py> {
    py: Python<'py>,
    n: usize,
    out: Vec<Column>,
}

impl Columns<'_> {
    /// A column made as a numpy array.
    fn array(&mut self, name: &str, array: Bound<'_, PyAny>) {
        let shape = vec![self.n];
        self.out
            .push((name.to_string(), "array".into(), shape, array.unbind()));
    }

    /// A column of Python objects, run by run.
    fn listed(&mut self, name: &str, list: Bound<'_, PyList>) {
        let shape = vec![self.n];
        self.out.push((
            name.to_string(),
            "O".into(),
            shape,
            list.into_any().unbind(),
        ));
    }

    /// Losses or restarts: per run a tuple of `{"uav": .., "t_s": ..}` (the JSON's list), the
    /// runs without any sharing one empty tuple (no object a run: 100 000 lists would cost
    /// the garbage collector more than the rest of the columns).
    fn events<'a>(
        &mut self,
        name: &str,
        values: impl Iterator<Item = &'a [arson_orchestrator::scoring::LostUav]>,
    ) -> PyResult<()> {
        let py = self.py;
        let none = PyTuple::empty(py);
        let list = PyList::empty(py);
        for events in values {
            if events.is_empty() {
                list.append(&none)?;
                continue;
            }
            let mut items = Vec::with_capacity(events.len());
            for e in events {
                let d = PyDict::new(py);
                d.set_item("uav", e.uav)?;
                d.set_item("t_s", e.t_s)?;
                items.push(d);
            }
            list.append(PyTuple::new(py, items)?)?;
        }
        self.listed(name, list);
        Ok(())
    }

    /// A field of varying length: its values as Python objects (through their JSON).
    fn objects<'a, T: serde::Serialize + 'a>(
        &mut self,
        name: &str,
        values: impl Iterator<Item = &'a T>,
    ) -> PyResult<()> {
        let values: Vec<&T> = values.collect();
        let text =
            serde_json::to_string(&values).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let list = loads(self.py, &text)?.cast_into::<PyList>()?;
        self.listed(name, list);
        Ok(())
    }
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
    // All three validated before any runs, as `arson compare` does.
    let mut configs = Vec::with_capacity(3);
    for policy in [a, b, "psychic"] {
        let with = PyDict::new(py);
        if let Some(k) = kwargs {
            with.update(k.as_mapping())?;
        }
        with.set_item("policy", policy)?;
        configs.push(configured(py, Some(&with))?);
    }
    let mut results = Vec::with_capacity(3);
    for (cfg, options) in &configs {
        results.push(experiment(py, cfg, options, progress)?);
    }
    let cfg = &configs[0].0;
    let bound = blocking(py, cfg.runs, None, |_| {
        arson_orchestrator::bound::bound(cfg)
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
