//! The world the Python environments step (`arson.env`): one run of the in-process engine at a
//! time, its turns taken from Python ([`arson_orchestrator::engine::stepped`]).

use arson_agents::policy::odds_time::CLAIM_DEPTH;
use arson_agents::policy::{Policy, registry};
use arson_lab::figures::common::svg_to_rgb;
use arson_lab::figures::run::{RunPicture, run_picture_svg};
use arson_orchestrator::config::{RunConfig, Transport};
use arson_orchestrator::engine::stepped::{StepError, Stepped};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::observation::observation;
use crate::options::{configured, refused};

pub(crate) fn step_error(e: StepError) -> PyErr {
    match e {
        StepError::Engine(e) => PyRuntimeError::new_err(e.to_string()),
        e => PyValueError::new_err(e.to_string()),
    }
}

/// The validated configuration of an environment's options: in-process unless told otherwise,
/// and then refused.
pub(crate) fn in_process(
    py: Python<'_>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<RunConfig> {
    let with = PyDict::new(py);
    with.set_item("transport", "inproc")?;
    if let Some(k) = kwargs {
        with.update(k.as_mapping())?;
    }
    let (cfg, _) = configured(py, Some(&with))?;
    if cfg.transport != Transport::Inproc {
        return Err(refused(format!(
            "transport = {}: an environment steps the in-process engine (inproc); run agent \
             processes with arson.run",
            cfg.transport.name()
        )));
    }
    Ok(cfg)
}

/// A turn: its UAV and its time, seconds.
type NextTurn = (u32, f64);

/// One world of an experiment's configuration, stepped turn by turn: `start(run)` draws run
/// `run`'s world (the one `arson run` draws for it), `due()` says whose turn it is, `choose`
/// gives that UAV its next cell.
#[pyclass(unsendable, module = "arson._arson")]
pub(crate) struct Stepper {
    base: RunConfig,
    world: Stepped,
    /// The route the last suggestion of this turn gave, and its policy.
    suggested: Option<Vec<u32>>,
}

fn policy_named(name: &str) -> PyResult<Policy> {
    registry::find(name).ok_or_else(|| {
        refused(format!(
            "unknown policy {name:?}: one of {}",
            registry::names()
        ))
    })
}

#[pymethods]
impl Stepper {
    /// The world of `arson run`'s options (in snake case); the in-process engine only.
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(py: Python<'_>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let cfg = in_process(py, kwargs)?;
        Ok(Self {
            world: Stepped::new(cfg.clone()),
            base: cfg,
            suggested: None,
        })
    }

    /// `(A, B)`: cells along x and along y.
    #[getter]
    fn grid(&self) -> (u32, u32) {
        (self.base.grid_a, self.base.grid_b)
    }

    /// Number of UAVs.
    #[getter]
    fn agents(&self) -> u32 {
        self.base.agents
    }

    /// The censoring time, seconds.
    #[getter]
    fn max_time_s(&self) -> f64 {
        self.base.max_time_s()
    }

    /// The experiment's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.world.config().seed
    }

    /// The run under way.
    #[getter]
    fn run(&self) -> u64 {
        self.world.run()
    }

    /// Waypoints of each UAV's plan heard by the others (the rows of `plans`).
    #[getter]
    fn claim_depth(&self) -> usize {
        CLAIM_DEPTH
    }

    /// The configuration, as the TOML `arson run --print-config` prints.
    fn config_toml(&self) -> String {
        self.world.config().to_toml()
    }

    /// Starts run `run` of the experiment seeded `seed` (`None`: the seed it has).
    #[pyo3(signature = (run, seed=None))]
    fn start(&mut self, run: u64, seed: Option<u64>) -> PyResult<()> {
        if let Some(seed) = seed.filter(|&s| s != self.world.config().seed) {
            let mut cfg = self.base.clone();
            cfg.seed = seed;
            self.world = Stepped::new(cfg);
        }
        self.suggested = None;
        self.world.start(run).map_err(step_error)
    }

    /// `(uav, t_s)` of the turn waiting for its cell, or `None` once the run is over.
    fn due(&self) -> Option<(u32, f64)> {
        self.world.due().map(|d| (d.uav, d.t_s))
    }

    /// UAV `uav`'s observation at `t_s` (a dict, see `observation`): during its turn, what its
    /// policy would be shown.
    fn observe<'py>(&self, py: Python<'py>, uav: u32, t_s: f64) -> PyResult<Bound<'py, PyDict>> {
        let agent = self
            .world
            .agent(uav)
            .ok_or_else(|| PyValueError::new_err(format!("no UAV {uav}")))?;
        observation(py, &agent.context(), self.base.agents, t_s)
    }

    /// The route `policy` would fly from here for the UAV whose turn it is (see
    /// `Stepped::suggest`). Choosing its first cell next flies the whole route, as the policy
    /// would.
    fn suggest(&mut self, policy: &str) -> PyResult<Vec<u32>> {
        let policy = policy_named(policy)?;
        let route = self.world.suggest(policy).map_err(step_error)?;
        self.suggested = Some(route.clone());
        Ok(route)
    }

    /// Gives the UAV whose turn it is its next cell, and goes on to the next turn. When the
    /// last suggestion of this turn starts with `cell`, its whole route is flown.
    fn choose(&mut self, cell: i64) -> PyResult<()> {
        let cells = self.base.cells() as i64;
        if !(0..cells).contains(&cell) {
            return Err(PyValueError::new_err(format!(
                "action {cell}: a cell from 0 to {} is allowed",
                cells - 1
            )));
        }
        let cell = cell as u32;
        let route = match self.suggested.take() {
            Some(route) if route.first() == Some(&cell) => route,
            _ => vec![cell],
        };
        self.world.choose(&route).map_err(step_error)
    }

    /// The project's picture of the run so far (`arson plot-run`'s) as `(width, height, RGB
    /// bytes)`: UAV `uav`'s belief, every UAV's waypoints in `paths` (cells, in order), the
    /// fires and the cells that UAV has confirmed.
    fn render<'py>(
        &self,
        py: Python<'py>,
        uav: u32,
        paths: Vec<Vec<u32>>,
        t_s: f64,
    ) -> PyResult<(u32, u32, Bound<'py, PyBytes>)> {
        let agent = self
            .world
            .agent(uav)
            .ok_or_else(|| PyValueError::new_err(format!("no UAV {uav}")))?;
        let grid = agent.config().grid;
        let belief = agent.belief();
        let one_based = |cells: &[u32]| cells.iter().map(|&c| grid.one_based(c)).collect();
        let confirmed: Vec<u32> = (0..belief.cells() as u32)
            .filter(|&c| belief.is_confirmed(c))
            .collect();
        let pic = RunPicture {
            title: format!(
                "run {}, t = {t_s:.0} s: UAV {uav}'s belief",
                self.world.run()
            ),
            grid: [grid.a, grid.b],
            prior: self.base.sensor.prior,
            posterior: belief.posteriors().to_vec(),
            paths: paths.iter().map(|p| one_based(p)).collect(),
            fires: one_based(self.world.fires()),
            confirmed: one_based(&confirmed),
        };
        drop(agent);
        let svg = run_picture_svg(&pic).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let (w, h, rgb) = svg_to_rgb(&svg).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((w, h, PyBytes::new(py, &rgb)))
    }

    /// [`Stepper::choose`] for UAV `uav` (the one whose turn it is), then what the
    /// environments ask after it, in one call: `(due, confirmed)`, the next turn (`(uav,
    /// t_s)`, `None` once the run is over) and the cells the decision confirmed.
    fn step(&mut self, uav: u32, cell: i64) -> PyResult<(Option<NextTurn>, Vec<u32>)> {
        self.choose(cell)?;
        Ok((self.due(), self.world.confirmed(uav)))
    }

    /// The fire cells of the run.
    fn fires(&self) -> Vec<u32> {
        self.world.fires().to_vec()
    }

    /// The run's record once it is over (as a run of `arson run --json`), else `None`.
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(record) = self.world.record() else {
            return Ok(None);
        };
        let text =
            serde_json::to_string(record).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(Some(py.import("json")?.call_method1("loads", (text,))?))
    }
}
