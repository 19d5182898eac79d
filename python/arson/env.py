"""ARSOn's search as environments: Gymnasium (one UAV) and PettingZoo (M UAVs, AEC and
Parallel), stepping ARSOn's own engine: the same sensor, belief, travel, loiter,
confirmation, channel and prior maps as ``arson run``, and the same runs.

- ``SearchEnv(**options)``: Gymnasium, one UAV; registered as ``arson/Search-v0``.
- ``aec_env(agents=M, **options)``: PettingZoo AEC; ``agent_selection`` is the UAV whose
  decision is due next in simulated time (ties by UAV index).
- ``parallel_env(agents=M, **options)``: PettingZoo Parallel; each step applies the actions
  of the UAVs whose decisions are due at the current time (``info["due"]``), the others'
  are not used.

``options`` are those of ``arson run`` in snake case (``grid="20x20"``, ``ptp=0.75``,
``prior_map="map.csv"``, ``latency_s=2``...). The action is the next cell to fly to,
``b * A + a`` (``Discrete(A * B)``); the observation is a dict:

- ``belief``: the UAV's own posterior per cell, ``float32`` of shape ``(B, A)``;
- ``position``: the cell it is at;
- ``t_s``: the simulated time, seconds;
- ``plans``: per UAV, the first waypoints of the last plan it heard from it (-1: none);
- ``action_mask``: 1 for cells worth flying to (not confirmed, prior above 0), ``int8``.

The reward is minus the simulated seconds that pass until the next decision, so that a return
is minus the search time. An episode terminates when every fire is confirmed and is truncated
at the censoring time (or when no UAV is left). ``info`` carries the decision's
confirmations and the false confirmations so far; at the end, every agent's ``info`` holds the
run's ``search_time_s``. ``reset(seed=S)`` starts run 0 of the experiment seeded ``S`` (the
run ``arson run --seed S`` starts with); each later ``reset()`` the next run;
``options={"run": k}`` run ``k``.
"""

import numpy as np

from arson import _arson

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError(
        "arson.env needs gymnasium (and pettingzoo for the multi-UAV environments): "
        "pip install 'arson[env]'"
    ) from e

__all__ = ["SearchEnv", "VectorSearchEnv", "aec_env", "parallel_env", "SearchWorld"]


class SearchWorld:
    """One world stepped turn by turn, shared by the environments: the engine's state and the
    observations made from it."""

    def __init__(self, **options):
        self._stepper = _arson.Stepper(**options)
        self.grid = self._stepper.grid
        self.agents = self._stepper.agents
        a, b = self.grid
        self.cells = a * b
        self.depth = self._stepper.claim_depth
        self.max_time_s = self._stepper.max_time_s
        self.base_seed = self._stepper.seed
        self.seed = self.base_seed
        self.run = -1
        self.t_s = 0.0
        self.due_uav = None
        self.record = None
        self.false_confirmations = set()
        self._fires = set()

    def observation_space(self):
        a, b = self.grid
        return spaces.Dict(
            {
                "belief": spaces.Box(0.0, 1.0, shape=(b, a), dtype=np.float32),
                "position": spaces.Discrete(self.cells),
                "t_s": spaces.Box(0.0, self.max_time_s, shape=(1,), dtype=np.float64),
                "plans": spaces.Box(
                    -1, self.cells - 1, shape=(self.agents, self.depth), dtype=np.int64
                ),
                "action_mask": spaces.Box(0, 1, shape=(self.cells,), dtype=np.int8),
            }
        )

    def action_space(self):
        return spaces.Discrete(self.cells)

    def start(self, seed=None, options=None):
        """Starts a run (see the module's documentation for which)."""
        if seed is not None:
            self.seed = int(seed)
            self.run = 0
        else:
            self.run += 1
        if options and "run" in options:
            self.run = int(options["run"])
        self._stepper.start(self.run, self.seed)
        self.record = None
        self.t_s = 0.0
        self.false_confirmations = set()
        self._fires = set(self._stepper.fires())
        self.paths = [[0] for _ in range(self.agents)]
        due = self._stepper.due()
        self.due_uav = None
        if due is not None:
            self.due_uav, self.t_s = due

    def due(self):
        """The UAV whose turn it is, or ``None`` once the run is over."""
        return self.due_uav

    def observe(self, uav):
        return self._stepper.observe(uav, self.t_s)

    def act(self, uav, action):
        """Gives the UAV whose turn it is (``uav``) its next cell; returns the simulated
        seconds until the next decision (or the end) and the cells the decision confirmed."""
        t0 = self.t_s
        action = int(action)
        due, confirmed = self._stepper.step(uav, action)
        self.paths[uav].append(action)
        if confirmed:
            self.false_confirmations.update(c for c in confirmed if c not in self._fires)
        if due is None:
            self.due_uav = None
            self.record = self._stepper.record()
            self.t_s = self.record["search_time_s"]
        else:
            self.due_uav, self.t_s = due
        return self.t_s - t0, confirmed

    def suggest(self, policy):
        """The next cell the policy ``policy`` would choose for the UAV whose turn it is."""
        return self._stepper.suggest(policy)[0]

    def info(self, confirmed=()):
        info = {
            "t_s": self.t_s,
            "confirmed": list(confirmed),
            "errors": len(self.false_confirmations),
            "run": self.run,
            "seed": self.seed,
        }
        if self.record is not None:
            for key in ("search_time_s", "found", "fires_found", "censored", "errors"):
                info[key] = self.record[key]
        return info

    @property
    def over(self):
        return self.record is not None

    @property
    def terminated(self):
        return self.record is not None and not self.record["censored"]

    @property
    def truncated(self):
        return self.record is not None and self.record["censored"]

    def render(self):
        """The project's picture of the run so far (``arson plot-run``'s): the belief of the
        UAV whose turn it is (or UAV 0), every UAV's waypoints, the fires and the cells that
        UAV confirmed; an RGB array of shape ``(height, width, 3)``."""
        uav = self.due() or 0
        w, h, rgb = self._stepper.render(uav, self.paths, self.t_s)
        return np.frombuffer(rgb, dtype=np.uint8).reshape(h, w, 3)


class SearchEnv(gymnasium.Env):
    """One UAV searching (Gymnasium). ``options``: those of ``arson run`` in snake case, with
    ``agents`` 1."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, render_mode=None, **options):
        if int(options.get("agents", 1)) != 1:
            raise _arson.ConfigError(
                f"agents = {options['agents']}: SearchEnv flies one UAV; use "
                "arson.env.aec_env or parallel_env for more"
            )
        if render_mode not in (None, "rgb_array"):
            raise _arson.ConfigError(
                f"render_mode = {render_mode!r}: None or 'rgb_array' is allowed"
            )
        self.render_mode = render_mode
        self.world = SearchWorld(**options)
        self.observation_space = self.world.observation_space()
        self.action_space = self.world.action_space()

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.world.start(seed, options)
        return self.world.observe(0), self.world.info()

    def step(self, action):
        if self.world.over:
            raise RuntimeError("the episode is over: call reset()")
        elapsed, confirmed = self.world.act(0, action)
        return (
            self.world.observe(0),
            -elapsed,
            self.world.terminated,
            self.world.truncated,
            self.world.info(confirmed),
        )

    def suggest(self, policy="greedy"):
        """The action the built-in policy ``policy`` would take now (asked at every step, it
        flies as it does in ``arson run``)."""
        return self.world.suggest(policy)

    def render(self):
        if self.render_mode == "rgb_array":
            return self.world.render()
        return None


def _register():
    """Registers ``arson/Search-v0`` with Gymnasium (done when this module is imported)."""
    if "arson/Search-v0" not in gymnasium.registry:
        gymnasium.register(id="arson/Search-v0", entry_point="arson.env:SearchEnv")


_register()


def aec_env(agents=1, render_mode=None, **options):
    """M UAVs searching, one decision at a time in simulated time (PettingZoo AEC)."""
    from arson._pettingzoo import SearchAEC

    return SearchAEC(SearchWorld(agents=agents, **options), render_mode)


def parallel_env(agents=1, render_mode=None, **options):
    """M UAVs searching; each step applies the actions of the UAVs due at the current time
    (PettingZoo Parallel)."""
    from arson._pettingzoo import SearchParallel

    return SearchParallel(SearchWorld(agents=agents, **options), render_mode)



class VectorSearchEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` one-UAV searches stepped together in Rust (a Gymnasium ``VectorEnv``):
    each step takes one cell per env and gives every observation field stacked over the envs.
    Env ``i``'s episode ``k`` is run ``k * num_envs + i`` of the experiment, so the envs go
    through ``arson run``'s runs in order. An env whose episode ended is reset by the next
    step (Gymnasium's next-step autoreset: that step's action for it is not used, its reward
    is 0). ``infos["search_time_s"]`` holds an ended episode's search time (NaN otherwise),
    ``infos["run"]`` each env's run.

    The observations are fresh arrays at each step; with ``copy=False`` they are the env's
    own arrays, changed in place by the next step (faster: no copy of every belief). The envs
    are stepped on ``threads`` threads (``None``: every CPU, each with at least 128 envs);
    the results do not depend on it."""

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs=1, copy=True, threads=None, **options):
        self._worlds = _arson.VectorStepper(num_envs, threads=threads, **options)
        probe = SearchWorld(**options)
        self.num_envs = num_envs
        self.copy = copy
        self.single_observation_space = probe.observation_space()
        self.single_action_space = probe.action_space()
        self.observation_space = gymnasium.vector.utils.batch_space(
            self.single_observation_space, num_envs
        )
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, num_envs)
        self.render_mode = None
        a, b = probe.grid
        self._shape = (num_envs, b, a)
        self._belief = np.zeros((num_envs, a * b), dtype=np.float32)
        self._mask = np.zeros((num_envs, a * b), dtype=np.int8)
        self._plans = np.full((num_envs, 1, probe.depth), -1, dtype=np.int64)

    def _observe(self, position, t_s, changes, starts):
        env, cell, belief, mask = changes
        # Through the arrays' flat views: a third of the time of indexing by (env, cell).
        flat = env * self._belief.shape[1] + cell
        self._belief.reshape(-1)[flat] = belief
        self._mask.reshape(-1)[flat] = mask
        started, rows, mask_rows = starts
        if len(started):
            self._belief[started] = rows
            self._mask[started] = mask_rows
        copy = np.copy if self.copy else (lambda x: x)
        return {
            "belief": copy(self._belief).reshape(self._shape),
            "position": position,
            "t_s": t_s,
            "plans": copy(self._plans),
            "action_mask": copy(self._mask),
        }

    def _infos(self, search_time_s, run):
        ended = ~np.isnan(search_time_s)
        return {
            "search_time_s": search_time_s,
            "_search_time_s": ended,
            "run": run,
            "_run": np.ones(self.num_envs, dtype=bool),
        }

    def reset(self, *, seed=None, options=None):
        if options:
            raise _arson.ConfigError(
                f"options = {options!r}: VectorSearchEnv.reset takes only a seed"
            )
        if isinstance(seed, (list, tuple)):
            raise _arson.ConfigError(
                "seed: one seed for the whole vector (env i runs the experiment's runs i, "
                "i + num_envs, ...)"
            )
        super().reset(seed=seed)
        position, t_s, _, _, _, times, run, changes, starts = self._worlds.reset(seed)
        return self._observe(position, t_s, changes, starts), self._infos(times, run)

    def step(self, actions):
        actions = np.ascontiguousarray(actions, dtype="<i8").reshape(self.num_envs)
        position, t_s, rewards, terminated, truncated, times, run, changes, starts = (
            self._worlds.step(actions.tobytes())
        )
        obs = self._observe(position, t_s, changes, starts)
        return obs, rewards, terminated, truncated, self._infos(times, run)

    def full_observation(self):
        """Every env's whole belief and mask from the engine (what the steps' changes add up
        to; for checks)."""
        belief, mask = self._worlds.full()
        return belief.reshape(self._shape), mask
