//! The worlds of `arson.env.VectorSearchEnv`: N one-UAV worlds of one configuration stepped
//! together in Rust, their observations stacked into one array per field.
//!
//! Env `i`'s episode `k` is run `k N + i` of the experiment (its world is the one `arson run`
//! draws for that run), so the N envs together go through the experiment's runs in order. An
//! env whose episode ended is started on its next episode by the step after (Gymnasium's
//! next-step autoreset): that step ignores its action and rewards 0.

use arson_orchestrator::config::RunConfig;
use arson_orchestrator::engine::stepped::Stepped;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::observation::{Buffers, numpy};
use crate::stepper::{in_process, step_error};

/// One env of the vector.
struct Slot {
    world: Stepped,
    episode: u64,
    /// Its episode ended at the last step: the next one starts it again.
    ended: bool,
    t_s: f64,
}

/// N worlds stepped together (see the module's documentation).
#[pyclass(unsendable, module = "arson._arson")]
pub(crate) struct VectorStepper {
    cfg: RunConfig,
    slots: Vec<Slot>,
}

/// What a step gives per env, before it is made into arrays.
#[derive(Default)]
struct Outcomes {
    position: Vec<u8>,
    t_s: Vec<u8>,
    reward: Vec<u8>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
    search_time_s: Vec<u8>,
    run: Vec<u8>,
    /// Per changed cell: its env, the cell, its posterior and its mask byte.
    changed_env: Vec<u8>,
    changed_cell: Vec<u8>,
    changed_belief: Vec<u8>,
    changed_mask: Vec<u8>,
    /// The envs that started an episode, and their whole observations.
    started: Vec<u8>,
    started_obs: Buffers,
}

impl VectorStepper {
    fn start(&mut self, i: usize, out: &mut Outcomes) -> PyResult<()> {
        let n = self.slots.len() as u64;
        let slot = &mut self.slots[i];
        slot.world
            .start(slot.episode * n + i as u64)
            .map_err(step_error)?;
        slot.ended = false;
        slot.t_s = slot.world.due().map_or(0.0, |d| d.t_s);
        let agent = slot
            .world
            .agent(0)
            .ok_or_else(|| PyValueError::new_err("an env without its UAV"))?;
        out.started_obs.push(&agent.context());
        out.started.extend_from_slice(&(i as i64).to_le_bytes());
        Ok(())
    }

    /// Notes the change of env `i`'s observation at `cell` (the cell its UAV flew to).
    fn changed(&self, out: &mut Outcomes, i: usize, cell: u32) {
        let Some(agent) = self.slots[i].world.agent(0) else {
            return;
        };
        let belief = agent.belief();
        out.changed_env.extend_from_slice(&(i as i64).to_le_bytes());
        out.changed_cell
            .extend_from_slice(&i64::from(cell).to_le_bytes());
        out.changed_belief
            .extend_from_slice(&(belief.posterior(cell) as f32).to_le_bytes());
        let weight = belief.target_weights()[cell as usize];
        out.changed_mask.push(u8::from(weight >= 0.0));
    }

    /// The arrays of the step (or reset) just taken: `(position, t_s, reward, terminated,
    /// truncated, search_time_s, run, changes, starts)`, `changes` as `(env, cell, belief,
    /// mask)` and `starts` as `(env, belief rows, mask rows)`.
    fn arrays<'py>(&self, py: Python<'py>, out: &Outcomes) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.slots.len();
        let cells = self.cfg.cells();
        let k = out.changed_env.len() / 8;
        let started = out.started.len() / 8;
        let changes = PyTuple::new(
            py,
            [
                numpy(py, &out.changed_env, "<i8", &[k])?,
                numpy(py, &out.changed_cell, "<i8", &[k])?,
                numpy(py, &out.changed_belief, "<f4", &[k])?,
                numpy(py, &out.changed_mask, "i1", &[k])?,
            ],
        )?;
        let starts = PyTuple::new(
            py,
            [
                numpy(py, &out.started, "<i8", &[started])?,
                numpy(py, &out.started_obs.belief, "<f4", &[started, cells])?,
                numpy(py, &out.started_obs.mask, "i1", &[started, cells])?,
            ],
        )?;
        PyTuple::new(
            py,
            [
                numpy(py, &out.position, "<i8", &[n])?,
                numpy(py, &out.t_s, "<f8", &[n, 1])?,
                numpy(py, &out.reward, "<f8", &[n])?,
                numpy(py, &out.terminated, "|b1", &[n])?,
                numpy(py, &out.truncated, "|b1", &[n])?,
                numpy(py, &out.search_time_s, "<f8", &[n])?,
                numpy(py, &out.run, "<i8", &[n])?,
                changes.into_any(),
                starts.into_any(),
            ],
        )
    }

    fn note(&self, out: &mut Outcomes, i: usize, reward: f64, ended: Option<(bool, f64)>) {
        let slot = &self.slots[i];
        let position = slot.world.agent(0).map_or(0, |a| a.position());
        out.position
            .extend_from_slice(&i64::from(position).to_le_bytes());
        out.t_s.extend_from_slice(&slot.t_s.to_le_bytes());
        out.reward.extend_from_slice(&reward.to_le_bytes());
        let (terminated, truncated, time) = match ended {
            Some((censored, t)) => (!censored, censored, t),
            None => (false, false, f64::NAN),
        };
        out.terminated.push(u8::from(terminated));
        out.truncated.push(u8::from(truncated));
        out.search_time_s.extend_from_slice(&time.to_le_bytes());
        out.run
            .extend_from_slice(&(slot.world.run() as i64).to_le_bytes());
    }
}

#[pymethods]
impl VectorStepper {
    /// `num_envs` worlds of `arson run`'s options (one UAV, in-process).
    #[new]
    #[pyo3(signature = (num_envs, **kwargs))]
    fn new(py: Python<'_>, num_envs: usize, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        if !(1..=1 << 20).contains(&num_envs) {
            return Err(crate::options::refused(format!(
                "num_envs = {num_envs}: 1 to 1048576 environments are allowed"
            )));
        }
        let cfg = in_process(py, kwargs)?;
        if cfg.agents != 1 {
            return Err(crate::options::refused(format!(
                "agents = {}: VectorSearchEnv flies one UAV per env",
                cfg.agents
            )));
        }
        let slots = (0..num_envs)
            .map(|_| Slot {
                world: Stepped::new(cfg.clone()),
                episode: 0,
                ended: false,
                t_s: 0.0,
            })
            .collect();
        Ok(Self { cfg, slots })
    }

    /// Starts every env on its first episode of the experiment seeded `seed` (`None`: the
    /// seed of the options). Returns `(observations, rewards, terminated, truncated,
    /// search_time_s, run)` as arrays.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyTuple>> {
        if let Some(seed) = seed {
            self.cfg.seed = seed;
            for slot in &mut self.slots {
                slot.world = Stepped::new(self.cfg.clone());
            }
        }
        let mut out = Outcomes::default();
        for i in 0..self.slots.len() {
            self.slots[i].episode = 0;
            self.start(i, &mut out)?;
            self.note(&mut out, i, 0.0, None);
        }
        self.arrays(py, &out)
    }

    /// Every env's whole belief and mask now, `(belief rows, mask rows)`: what the changes
    /// reported so far add up to.
    fn full<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let mut buffers = Buffers::default();
        for slot in &self.slots {
            let agent = slot
                .world
                .agent(0)
                .ok_or_else(|| PyValueError::new_err("an env without its UAV"))?;
            buffers.push(&agent.context());
        }
        let (n, cells) = (self.slots.len(), self.cfg.cells());
        PyTuple::new(
            py,
            [
                numpy(py, &buffers.belief, "<f4", &[n, cells])?,
                numpy(py, &buffers.mask, "i1", &[n, cells])?,
            ],
        )
    }

    /// One step of every env: `actions` holds one `int64` cell per env (little-endian bytes).
    fn step<'py>(&mut self, py: Python<'py>, actions: &[u8]) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.slots.len();
        if actions.len() != n * 8 {
            return Err(PyValueError::new_err(format!(
                "{} actions for {n} environments",
                actions.len() / 8
            )));
        }
        let cells = self.cfg.cells() as i64;
        let mut out = Outcomes::default();
        for i in 0..n {
            if self.slots[i].ended {
                self.slots[i].episode += 1;
                self.start(i, &mut out)?;
                self.note(&mut out, i, 0.0, None);
                continue;
            }
            let mut bytes = [0u8; 8];
            bytes.copy_from_slice(&actions[i * 8..i * 8 + 8]);
            let cell = i64::from_le_bytes(bytes);
            if !(0..cells).contains(&cell) {
                return Err(PyValueError::new_err(format!(
                    "env {i}: action {cell}: a cell from 0 to {} is allowed",
                    cells - 1
                )));
            }
            let slot = &mut self.slots[i];
            let t0 = slot.t_s;
            slot.world.choose(&[cell as u32]).map_err(step_error)?;
            let ended = match slot.world.due() {
                Some(due) => {
                    slot.t_s = due.t_s;
                    None
                }
                None => {
                    let record = slot
                        .world
                        .record()
                        .ok_or_else(|| PyValueError::new_err("a run over without its record"))?;
                    slot.t_s = record.search_time_s;
                    slot.ended = true;
                    Some((record.censored, record.search_time_s))
                }
            };
            let reward = -(slot.t_s - t0);
            self.changed(&mut out, i, cell as u32);
            self.note(&mut out, i, reward, ended);
        }
        self.arrays(py, &out)
    }
}
