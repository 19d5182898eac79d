//! What a UAV is shown in Python, by the environments and by a policy written in Python: one
//! dict of numpy arrays, made in one place.
//!
//! - `belief`: its posterior per cell, `float32` of shape `(B, A)` (cell `b A + a`);
//! - `position`: the cell it is at;
//! - `t_s`: the simulated time, seconds (`float64`, shape `(1,)`);
//! - `plans`: per UAV, the first waypoints of the last plan it heard from it, `int64` of shape
//!   `(M, CLAIM_DEPTH)`, -1 where there is none (and its own row);
//! - `action_mask`: `int8` per cell, 1 for a cell worth flying to (not confirmed, prior above 0).

use arson_agents::policy::DecisionContext;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyByteArray, PyDict};

static FROMBUFFER: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
/// numpy's dtypes of the observation, by their names, made once (a name is parsed at each
/// use otherwise).
static DTYPES: PyOnceLock<Vec<(&'static str, Py<PyAny>)>> = PyOnceLock::new();

fn dtype<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let dtypes = DTYPES.get_or_try_init(py, || -> PyResult<_> {
        let np = py.import("numpy")?;
        ["<f4", "<f8", "<i8", "i1", "|b1"]
            .into_iter()
            .map(|n| Ok((n, np.call_method1("dtype", (n,))?.unbind())))
            .collect()
    })?;
    match dtypes.iter().find(|(n, _)| *n == name) {
        Some((_, d)) => Ok(d.bind(py).clone()),
        None => Ok(pyo3::types::PyString::new(py, name).into_any()),
    }
}

/// A writable numpy array of `dtype` over a copy of `bytes`, of `shape`.
fn array<'py>(
    py: Python<'py>,
    bytes: &[u8],
    dtype_name: &str,
    shape: Option<(usize, usize)>,
) -> PyResult<Bound<'py, PyAny>> {
    let frombuffer = FROMBUFFER.import(py, "numpy", "frombuffer")?;
    let a = frombuffer.call1((PyByteArray::new(py, bytes), dtype(py, dtype_name)?))?;
    match shape {
        Some(shape) => a.call_method1("reshape", (shape,)),
        None => Ok(a),
    }
}

/// Observations as bytes, UAV after UAV: the arrays of [`observation`] (or of many, stacked).
#[derive(Debug, Default)]
pub(crate) struct Buffers {
    /// `float32` posteriors.
    pub(crate) belief: Vec<u8>,
    /// `int64` plans heard.
    pub(crate) plans: Vec<u8>,
    /// `int8` action mask.
    pub(crate) mask: Vec<u8>,
}

impl Buffers {
    /// Appends what a UAV that sees `ctx` is shown.
    pub(crate) fn push(&mut self, ctx: &DecisionContext<'_>) {
        let belief = ctx.belief;
        let cells = belief.cells();
        let start = self.belief.len();
        self.belief.resize(start + cells * 4, 0);
        for (out, &p) in self.belief[start..]
            .chunks_exact_mut(4)
            .zip(belief.posteriors())
        {
            out.copy_from_slice(&(p as f32).to_le_bytes());
        }
        let start = self.plans.len();
        self.plans.resize(start + ctx.claims.len() * 8, 0);
        for (out, claim) in self.plans[start..].chunks_exact_mut(8).zip(ctx.claims) {
            out.copy_from_slice(&claim.map_or(-1, i64::from).to_le_bytes());
        }
        // Greedy's weights are negative exactly for the cells not worth flying to (confirmed,
        // or of prior 0).
        self.mask
            .extend(belief.target_weights().iter().map(|&w| u8::from(w >= 0.0)));
    }
}

/// A numpy array of `dtype` over a copy of `bytes`, of `shape`.
pub(crate) fn numpy<'py>(
    py: Python<'py>,
    bytes: &[u8],
    dtype: &str,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let a = array(py, bytes, dtype, None)?;
    a.call_method1("reshape", (pyo3::types::PyTuple::new(py, shape)?,))
}

/// The observation of a UAV that sees `ctx` at `t_s`, among `agents` UAVs (its arrays made
/// through numpy's C API: the environments make one at each step).
pub(crate) fn observation<'py>(
    py: Python<'py>,
    ctx: &DecisionContext<'_>,
    agents: u32,
    t_s: f64,
) -> PyResult<Bound<'py, PyDict>> {
    use numpy::{PyArray1, PyArrayMethods as _};
    let belief = ctx.belief;
    let (a, b) = (ctx.grid.a as usize, ctx.grid.b as usize);
    let depth = ctx.claims.len() / agents.max(1) as usize;
    let dict = PyDict::new(py);
    let posteriors = belief.posteriors().iter().map(|&p| p as f32);
    dict.set_item(
        "belief",
        PyArray1::from_iter(py, posteriors).reshape([b, a])?,
    )?;
    dict.set_item("position", ctx.position)?;
    dict.set_item("t_s", PyArray1::from_slice(py, &[t_s]))?;
    let plans = ctx.claims.iter().map(|c| c.map_or(-1, i64::from));
    dict.set_item(
        "plans",
        PyArray1::from_iter(py, plans).reshape([agents as usize, depth])?,
    )?;
    let mask = belief.target_weights().iter().map(|&w| i8::from(w >= 0.0));
    dict.set_item("action_mask", PyArray1::from_iter(py, mask))?;
    Ok(dict)
}
