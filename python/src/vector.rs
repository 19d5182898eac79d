//! The worlds of `arson.env.VectorSearchEnv`: N one-UAV worlds of one configuration stepped
//! together in Rust, their observations stacked into one array per field.
//!
//! Env `i`'s episode `k` is run `k N + i` of the experiment (its world is the one `arson run`
//! draws for that run), so the N envs together go through the experiment's runs in order. An
//! env whose episode ended is started on its next episode by the step after (Gymnasium's
//! next-step autoreset): that step ignores its action and rewards 0.
//!
//! The observations are given as changes: a UAV alone changes its belief only at the cell it
//! flew to and sampled, so a step reports, per env, that cell's new posterior and mask, and
//! the whole belief of an env only when it starts an episode. The Python side keeps the
//! arrays and applies them (`arson.env.VectorSearchEnv`); `full()` gives the whole arrays, to
//! check them against.
//!
//! The envs are split into contiguous shards, one stepped on the calling thread and each other
//! on a thread of its own that owns its worlds (they never cross threads); a step sends every
//! worker its actions and merges the answers in env order. The envs are independent, so the
//! results do not depend on the number of shards.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Duration;

use arson_orchestrator::config::RunConfig;
use arson_orchestrator::engine::stepped::Stepped;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::observation::{Buffers, numpy};
use crate::stepper::in_process;

/// Fewest envs a shard of its own is worth (below, a thread's wake-up costs more than it
/// saves).
const MIN_SHARD: usize = 128;

/// Longest wait for a worker's answer to one step.
const WORKER_WAIT: Duration = Duration::from_secs(120);

/// One env of the vector.
struct Slot {
    world: Stepped,
    episode: u64,
    /// Its episode ended at the last step: the next one starts it again.
    ended: bool,
    t_s: f64,
}

/// What a step gives per env, before it is made into arrays; a shard's, or all of them merged.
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

impl Outcomes {
    /// Appends `other` (the next shard's).
    fn append(&mut self, mut other: Outcomes) {
        let pairs = [
            (&mut self.position, &mut other.position),
            (&mut self.t_s, &mut other.t_s),
            (&mut self.reward, &mut other.reward),
            (&mut self.terminated, &mut other.terminated),
            (&mut self.truncated, &mut other.truncated),
            (&mut self.search_time_s, &mut other.search_time_s),
            (&mut self.run, &mut other.run),
            (&mut self.changed_env, &mut other.changed_env),
            (&mut self.changed_cell, &mut other.changed_cell),
            (&mut self.changed_belief, &mut other.changed_belief),
            (&mut self.changed_mask, &mut other.changed_mask),
            (&mut self.started, &mut other.started),
            (&mut self.started_obs.belief, &mut other.started_obs.belief),
            (&mut self.started_obs.plans, &mut other.started_obs.plans),
            (&mut self.started_obs.mask, &mut other.started_obs.mask),
        ];
        for (mine, theirs) in pairs {
            mine.append(theirs);
        }
    }
}

/// Envs `first..first + slots.len()` of `total`.
struct Shard {
    cfg: RunConfig,
    first: usize,
    total: usize,
    slots: Vec<Slot>,
}

impl Shard {
    fn new(cfg: RunConfig, first: usize, len: usize, total: usize) -> Self {
        let slots = (0..len)
            .map(|_| Slot {
                world: Stepped::new(cfg.clone()),
                episode: 0,
                ended: false,
                t_s: 0.0,
            })
            .collect();
        Self {
            cfg,
            first,
            total,
            slots,
        }
    }

    /// Starts env `i` (of the shard) on its current episode.
    fn start(&mut self, i: usize, out: &mut Outcomes) -> Result<(), String> {
        let env = self.first + i;
        let slot = &mut self.slots[i];
        slot.world
            .start(slot.episode * self.total as u64 + env as u64)
            .map_err(|e| e.to_string())?;
        slot.ended = false;
        slot.t_s = slot.world.due().map_or(0.0, |d| d.t_s);
        let agent = slot
            .world
            .agent(0)
            .ok_or_else(|| "an env without its UAV".to_string())?;
        out.started_obs.push(&agent.context());
        out.started.extend_from_slice(&(env as i64).to_le_bytes());
        Ok(())
    }

    /// Notes the change of env `i`'s observation at `cell` (the cell its UAV flew to).
    fn changed(&self, out: &mut Outcomes, i: usize, cell: u32) {
        let Some(agent) = self.slots[i].world.agent(0) else {
            return;
        };
        let belief = agent.belief();
        out.changed_env
            .extend_from_slice(&((self.first + i) as i64).to_le_bytes());
        out.changed_cell
            .extend_from_slice(&i64::from(cell).to_le_bytes());
        out.changed_belief
            .extend_from_slice(&(belief.posterior(cell) as f32).to_le_bytes());
        let weight = belief.target_weights()[cell as usize];
        out.changed_mask.push(u8::from(weight >= 0.0));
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

    /// Every env on its first episode of the experiment seeded `seed` (`None`: the seed it has).
    fn reset(&mut self, seed: Option<u64>) -> Result<Outcomes, String> {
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
        Ok(out)
    }

    /// One step of every env of the shard, `actions` its cells (checked).
    fn step(&mut self, actions: &[i64]) -> Result<Outcomes, String> {
        // Every world's belief entries of its cell first, their cache misses together: at
        // 1024 worlds no world's state is still cached when its turn comes (issue 34).
        let warmed: f64 = (self.slots.iter().zip(actions))
            .filter(|(slot, _)| !slot.ended)
            .map(|(slot, &cell)| u32::try_from(cell).map_or(0.0, |c| slot.world.warm(c)))
            .sum();
        std::hint::black_box(warmed);
        let mut out = Outcomes::default();
        for (i, &cell) in actions.iter().enumerate() {
            if self.slots[i].ended {
                self.slots[i].episode += 1;
                self.start(i, &mut out)?;
                self.note(&mut out, i, 0.0, None);
                continue;
            }
            let slot = &mut self.slots[i];
            let t0 = slot.t_s;
            slot.world
                .choose(&[cell as u32])
                .map_err(|e| e.to_string())?;
            let ended = match slot.world.due() {
                Some(due) => {
                    slot.t_s = due.t_s;
                    None
                }
                None => {
                    let record = slot
                        .world
                        .record()
                        .ok_or_else(|| "a run over without its record".to_string())?;
                    slot.t_s = record.search_time_s;
                    slot.ended = true;
                    Some((record.censored, record.search_time_s))
                }
            };
            let reward = -(slot.t_s - t0);
            self.changed(&mut out, i, cell as u32);
            self.note(&mut out, i, reward, ended);
        }
        Ok(out)
    }

    /// The whole belief and mask of every env of the shard.
    fn full(&self) -> Result<Buffers, String> {
        let mut buffers = Buffers::default();
        for slot in &self.slots {
            let agent = slot
                .world
                .agent(0)
                .ok_or_else(|| "an env without its UAV".to_string())?;
            buffers.push(&agent.context());
        }
        Ok(buffers)
    }
}

/// What a worker is asked.
enum Ask {
    Reset(Option<u64>),
    Step(Vec<i64>),
    Full,
}

/// What a worker answers.
enum Answer {
    Outcomes(Box<Result<Outcomes, String>>),
    Full(Result<Buffers, String>),
}

/// A shard on a thread of its own.
struct Worker {
    asks: Sender<Ask>,
    answers: Receiver<Answer>,
    len: usize,
}

impl Worker {
    /// Starts the thread, which makes its shard's worlds itself.
    fn spawn(cfg: RunConfig, first: usize, len: usize, total: usize) -> PyResult<Self> {
        let (asks, asked) = channel::<Ask>();
        let (answer, answers) = channel::<Answer>();
        std::thread::Builder::new()
            .name(format!("arson-vector-{first}"))
            .spawn(move || {
                let mut shard = Shard::new(cfg, first, len, total);
                // Ends when the vector is dropped (its sender with it).
                while let Ok(ask) = asked.recv() {
                    let reply = match ask {
                        Ask::Reset(seed) => Answer::Outcomes(Box::new(shard.reset(seed))),
                        Ask::Step(actions) => Answer::Outcomes(Box::new(shard.step(&actions))),
                        Ask::Full => Answer::Full(shard.full()),
                    };
                    if answer.send(reply).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| PyRuntimeError::new_err(format!("starting a worker thread: {e}")))?;
        Ok(Self { asks, answers, len })
    }

    fn ask(&self, ask: Ask) -> PyResult<()> {
        self.asks
            .send(ask)
            .map_err(|_| PyRuntimeError::new_err("a worker thread of the vector is gone"))
    }

    fn answer(&self) -> PyResult<Answer> {
        self.answers
            .recv_timeout(WORKER_WAIT)
            .map_err(|e| PyRuntimeError::new_err(format!("a worker thread of the vector: {e}")))
    }
}

fn failed(e: String) -> PyErr {
    PyValueError::new_err(e)
}

/// N worlds stepped together (see the module's documentation).
#[pyclass(unsendable, module = "arson._arson")]
pub(crate) struct VectorStepper {
    cfg: RunConfig,
    n: usize,
    local: Shard,
    workers: Vec<Worker>,
}

impl VectorStepper {
    /// Runs `ask` on every shard (the workers' at the same time as the local one) and merges
    /// the outcomes in env order.
    fn everywhere(
        &mut self,
        ask: impl Fn(usize, usize) -> Ask,
        local: impl FnOnce(&mut Shard) -> Result<Outcomes, String>,
    ) -> PyResult<Outcomes> {
        let mut first = self.local.slots.len();
        for w in &self.workers {
            w.ask(ask(first, w.len))?;
            first += w.len;
        }
        // The local shard's worlds are not `Send`: stepped with the interpreter held.
        let mut out = local(&mut self.local).map_err(failed)?;
        for w in &self.workers {
            match w.answer()? {
                Answer::Outcomes(theirs) => out.append((*theirs).map_err(failed)?),
                Answer::Full(_) => return Err(PyRuntimeError::new_err("a worker answered wrong")),
            }
        }
        Ok(out)
    }

    /// The arrays of the step (or reset) just taken: `(position, t_s, reward, terminated,
    /// truncated, search_time_s, run, changes, starts)`, `changes` as `(env, cell, belief,
    /// mask)` and `starts` as `(env, belief rows, mask rows)`.
    fn arrays<'py>(&self, py: Python<'py>, out: &Outcomes) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.n;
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
}

#[pymethods]
impl VectorStepper {
    /// `num_envs` worlds of `arson run`'s options (one UAV, in-process), on `threads` threads
    /// (`None`: every CPU, each with at least 128 envs).
    #[new]
    #[pyo3(signature = (num_envs, threads=None, **kwargs))]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        threads: Option<usize>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if !(1..=1 << 20).contains(&num_envs) {
            return Err(crate::options::refused(format!(
                "num_envs = {num_envs}: 1 to 1048576 environments are allowed"
            )));
        }
        if threads == Some(0) {
            return Err(crate::options::refused(
                "threads = 0: at least 1 (None: every CPU)",
            ));
        }
        let cfg = in_process(py, kwargs)?;
        if cfg.agents != 1 {
            return Err(crate::options::refused(format!(
                "agents = {}: VectorSearchEnv flies one UAV per env",
                cfg.agents
            )));
        }
        let cpus = std::thread::available_parallelism().map_or(1, usize::from);
        let shards = threads
            .unwrap_or_else(|| cpus.min(num_envs / MIN_SHARD).max(1))
            .min(num_envs);
        let base = num_envs / shards;
        let extra = num_envs % shards;
        let len_of = |s: usize| base + usize::from(s < extra);
        let local = Shard::new(cfg.clone(), 0, len_of(0), num_envs);
        let mut workers = Vec::with_capacity(shards - 1);
        let mut first = len_of(0);
        for s in 1..shards {
            workers.push(Worker::spawn(cfg.clone(), first, len_of(s), num_envs)?);
            first += len_of(s);
        }
        Ok(Self {
            cfg,
            n: num_envs,
            local,
            workers,
        })
    }

    /// Threads the envs are stepped on.
    #[getter]
    fn threads(&self) -> usize {
        1 + self.workers.len()
    }

    /// Starts every env on its first episode of the experiment seeded `seed` (`None`: the
    /// seed of the options). Returns the arrays of a step (see `step`).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyTuple>> {
        let out = self.everywhere(|_, _| Ask::Reset(seed), |s| s.reset(seed))?;
        self.arrays(py, &out)
    }

    /// One step of every env: `actions` holds one `int64` cell per env (little-endian bytes).
    fn step<'py>(&mut self, py: Python<'py>, actions: &[u8]) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.n;
        if actions.len() != n * 8 {
            return Err(PyValueError::new_err(format!(
                "{} actions for {n} environments",
                actions.len() / 8
            )));
        }
        let cells = self.cfg.cells() as i64;
        let mut cells_of = Vec::with_capacity(n);
        for (i, bytes) in actions.chunks_exact(8).enumerate() {
            let mut b = [0u8; 8];
            b.copy_from_slice(bytes);
            let cell = i64::from_le_bytes(b);
            if !(0..cells).contains(&cell) {
                return Err(PyValueError::new_err(format!(
                    "env {i}: action {cell}: a cell from 0 to {} is allowed",
                    cells - 1
                )));
            }
            cells_of.push(cell);
        }
        let local_len = self.local.slots.len();
        let (mine, theirs) = cells_of.split_at(local_len);
        let out = self.everywhere(
            |first, len| Ask::Step(theirs[first - local_len..first - local_len + len].to_vec()),
            |s| s.step(mine),
        )?;
        self.arrays(py, &out)
    }

    /// Every env's whole belief and mask now, `(belief rows, mask rows)`: what the changes
    /// reported so far add up to.
    fn full<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        for w in &self.workers {
            w.ask(Ask::Full)?;
        }
        let mut buffers = self.local.full().map_err(failed)?;
        for w in &self.workers {
            match w.answer()? {
                Answer::Full(theirs) => {
                    let mut theirs = theirs.map_err(failed)?;
                    buffers.belief.append(&mut theirs.belief);
                    buffers.mask.append(&mut theirs.mask);
                }
                Answer::Outcomes(_) => {
                    return Err(PyRuntimeError::new_err("a worker answered wrong"));
                }
            }
        }
        let (n, cells) = (self.n, self.cfg.cells());
        PyTuple::new(
            py,
            [
                numpy(py, &buffers.belief, "<f4", &[n, cells])?,
                numpy(py, &buffers.mask, "i1", &[n, cells])?,
            ],
        )
    }
}
