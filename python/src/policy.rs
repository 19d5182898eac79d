//! A search policy written in Python: registered as `python` in this module's registry, it
//! asks a Python object where to fly. `arson.run(policy=obj)` sets the object (the
//! prototype); each UAV gets its own deep copy, told each run's start
//! (`obj.start_run(uav=, agents=, run_seed=)`, if it has one) and asked at each decision
//! (`obj.decide(observation) -> cell`, the observation of `observation`). Its state, for an
//! agent process's checkpoints, is `obj.state()` (and `obj.restore(state)` takes it back),
//! pickled; without those methods the object itself is pickled.
//!
//! An agent process (`python -m arson.agent`) gets the prototype pickled in the environment
//! variable [`PROTOTYPE_VAR`], so that UAVs in processes decide as they do in-process.
//!
//! A Python error in `decide` (an exception, or an answer that is not a cell of the grid)
//! stops the experiment: in-process it is kept and raised when the experiment has stopped
//! ([`take_failure`]); in an agent process, printed, and the process exits with code 1.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use arson_agents::Grid;
use arson_agents::policy::{
    DecisionContext, PolicyLimit, PolicyParams, PolicySpec, RunInfo, SearchPolicy,
};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::observation::observation;

/// The environment variable that carries the prototype, pickled and base64-encoded, to agent
/// processes.
pub(crate) const PROTOTYPE_VAR: &str = "ARSON_PYTHON_POLICY";

/// The policy of `arson.run(policy=obj)`.
pub(crate) static PYTHON: PolicySpec = PolicySpec::new(
    "python",
    "a policy written in Python: arson.run(policy=obj) asks obj.decide(observation) for each \
     next cell",
    make,
)
.with_check(prototype_set);

static PROTOTYPE: Mutex<Option<Py<PyAny>>> = Mutex::new(None);
static FAILURE: Mutex<Option<PyErr>> = Mutex::new(None);
/// Whether this process is an agent process (a failure then ends it).
static AGENT_PROCESS: AtomicBool = AtomicBool::new(false);

/// Sets (or, with `None`, clears) the prototype of the `python` policy.
#[pyfunction]
#[pyo3(signature = (prototype))]
pub(crate) fn set_policy(prototype: Option<Py<PyAny>>) {
    if let Ok(mut p) = PROTOTYPE.lock() {
        *p = prototype;
    }
}

/// This process serves as an agent process: a failure of the policy ends it.
pub(crate) fn in_agent_process() {
    AGENT_PROCESS.store(true, Ordering::SeqCst);
}

/// The first failure of a Python policy since the last call, if any.
pub(crate) fn take_failure() -> Option<PyErr> {
    FAILURE.lock().ok().and_then(|mut f| f.take())
}

fn prototype_set(_agents: u32, _grid: &Grid) -> Result<(), PolicyLimit> {
    match PROTOTYPE.lock() {
        Ok(p) if p.is_some() => Ok(()),
        _ => Err(PolicyLimit {
            option: "policy",
            value: "python".into(),
            allowed: "give the policy object itself: arson.run(policy=MyPolicy(), ...)".into(),
        }),
    }
}

fn prototype(py: Python<'_>) -> PyResult<Py<PyAny>> {
    PROTOTYPE
        .lock()
        .ok()
        .and_then(|p| p.as_ref().map(|o| o.clone_ref(py)))
        .ok_or_else(|| {
            pyo3::exceptions::PyRuntimeError::new_err("no Python policy is set (set_policy)")
        })
}

fn deep_copy<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    py.import("copy")?.call_method1("deepcopy", (obj,))
}

/// Keeps the first failure and stops the experiment (in an agent process: ends it).
fn fail(py: Python<'_>, e: PyErr) {
    if AGENT_PROCESS.load(Ordering::SeqCst) {
        e.print(py);
        std::process::exit(1);
    }
    if let Ok(mut f) = FAILURE.lock()
        && f.is_none()
    {
        *f = Some(e);
    }
    arson_orchestrator::experiment::interrupt();
}

/// One UAV's copy of the Python policy.
pub(crate) struct PyPolicy {
    /// `None` only after a failure to copy the prototype (the failure is kept).
    obj: Option<Py<PyAny>>,
    uav_id: u32,
    agents: u32,
}

fn make(params: &PolicyParams<'_>) -> Box<dyn arson_agents::policy::DynPolicy> {
    let obj = Python::attach(|py| {
        let made = prototype(py).and_then(|p| deep_copy(py, p.bind(py)).map(Bound::unbind));
        made.map_err(|e| fail(py, e)).ok()
    });
    Box::new(PyPolicy {
        obj,
        uav_id: params.uav_id,
        agents: params.agents,
    })
}

impl Clone for PyPolicy {
    fn clone(&self) -> Self {
        let obj = Python::attach(|py| {
            self.obj.as_ref().and_then(|o| {
                deep_copy(py, o.bind(py))
                    .map(Bound::unbind)
                    .map_err(|e| fail(py, e))
                    .ok()
            })
        });
        Self {
            obj,
            uav_id: self.uav_id,
            agents: self.agents,
        }
    }
}

impl std::fmt::Debug for PyPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PyPolicy")
            .field("uav_id", &self.uav_id)
            .finish_non_exhaustive()
    }
}

/// What a checkpoint holds: the UAV, and the pickled state.
#[derive(Serialize, Deserialize)]
struct Saved {
    uav_id: u32,
    agents: u32,
    pickled: Vec<u8>,
}

impl Serialize for PyPolicy {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let pickled = Python::attach(|py| -> PyResult<Vec<u8>> {
            let Some(obj) = &self.obj else {
                return Ok(Vec::new());
            };
            let obj = obj.bind(py);
            let state = if obj.hasattr("state")? {
                obj.call_method0("state")?
            } else {
                obj.clone()
            };
            py.import("pickle")?
                .call_method1("dumps", (state,))?
                .extract()
        })
        .map_err(serde::ser::Error::custom)?;
        Saved {
            uav_id: self.uav_id,
            agents: self.agents,
            pickled,
        }
        .serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for PyPolicy {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let saved = Saved::deserialize(deserializer)?;
        let obj = Python::attach(|py| -> PyResult<Option<Py<PyAny>>> {
            if saved.pickled.is_empty() {
                return Ok(None);
            }
            let state = py
                .import("pickle")?
                .call_method1("loads", (PyBytes::new(py, &saved.pickled),))?;
            let proto = prototype(py)?;
            let proto = proto.bind(py);
            if proto.hasattr("restore")? {
                let obj = deep_copy(py, proto)?;
                obj.call_method1("restore", (state,))?;
                Ok(Some(obj.unbind()))
            } else {
                Ok(Some(state.unbind()))
            }
        })
        .map_err(serde::de::Error::custom)?;
        Ok(Self {
            obj,
            uav_id: saved.uav_id,
            agents: saved.agents,
        })
    }
}

impl SearchPolicy for PyPolicy {
    fn start_run(&mut self, run: &RunInfo<'_>) {
        let Some(obj) = &self.obj else { return };
        Python::attach(|py| {
            let obj = obj.bind(py);
            let started = (|| -> PyResult<()> {
                if obj.hasattr("start_run")? {
                    let kwargs = pyo3::types::PyDict::new(py);
                    kwargs.set_item("uav", self.uav_id)?;
                    kwargs.set_item("agents", self.agents)?;
                    kwargs.set_item("run_seed", run.run_seed)?;
                    obj.call_method("start_run", (), Some(&kwargs))?;
                }
                Ok(())
            })();
            if let Err(e) = started {
                fail(py, e);
            }
        });
    }

    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        let Some(obj) = &self.obj else { return };
        let cells = ctx.grid.cells() as i64;
        let chosen = Python::attach(|py| {
            let answer = (|| -> PyResult<u32> {
                let obs = observation(py, ctx, self.agents, ctx.t_s)?;
                let cell: i64 = obj.bind(py).call_method1("decide", (obs,))?.extract()?;
                if !(0..cells).contains(&cell) {
                    return Err(crate::ConfigError::new_err(format!(
                        "the Python policy's decide returned {cell}: a cell from 0 to {} is \
                         allowed",
                        cells - 1
                    )));
                }
                Ok(cell as u32)
            })();
            answer.map_err(|e| fail(py, e)).ok()
        });
        route.clear();
        if let Some(cell) = chosen {
            route.push_back(cell);
        }
    }
}
