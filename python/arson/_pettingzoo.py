"""The PettingZoo environments of :mod:`arson.env` (AEC and Parallel) over one
:class:`arson.env.SearchWorld`."""

try:
    from pettingzoo import AECEnv, ParallelEnv
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError(
        "arson.env.aec_env and parallel_env need pettingzoo: pip install 'arson[env]'"
    ) from e

from arson import _arson


def _names(m):
    return [f"uav_{i}" for i in range(m)]


def _check_render(render_mode):
    if render_mode not in (None, "rgb_array"):
        raise _arson.ConfigError(f"render_mode = {render_mode!r}: None or 'rgb_array' is allowed")


class _Spaces:
    """What both environments hold: the world, its UAVs' names and spaces."""

    def _take(self, world, render_mode):
        _check_render(render_mode)
        self.world = world
        self.render_mode = render_mode
        self.possible_agents = _names(world.agents)
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self.observation_spaces = {a: world.observation_space() for a in self.possible_agents}
        self.action_spaces = {a: world.action_space() for a in self.possible_agents}
        self.agents = []

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    def render(self):
        if self.render_mode == "rgb_array":
            return self.world.render()
        return None

    def close(self):
        pass


class SearchAEC(_Spaces, AECEnv):
    """M UAVs, one decision at a time: ``agent_selection`` is the UAV whose decision is due
    next in simulated time (ties by UAV index); every UAV is rewarded minus the seconds that
    pass until the next decision."""

    metadata = {"name": "arson_search_v0", "render_modes": ["rgb_array"], "is_parallelizable": False}

    def __init__(self, world, render_mode=None):
        super().__init__()
        self._take(world, render_mode)

    def reset(self, seed=None, options=None):
        self.world.start(seed, options)
        self.agents = self.possible_agents[:]
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: self.world.info() for a in self.agents}
        self._select()

    def _select(self):
        due = self.world.due_uav
        if due is not None:
            self.agent_selection = self.possible_agents[due]
        elif self.agents:
            self.agent_selection = self.agents[0]

    def observe(self, agent):
        world = self.world
        return world._stepper.observe(self._index[agent], world.t_s)

    def step(self, action):
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        self._cumulative_rewards[agent] = 0.0
        elapsed, confirmed = self.world.act(self._index[agent], action)
        # One info for every UAV: the step's (its "confirmed" are the acting UAV's, "uav").
        info = self.world.info(confirmed)
        info["uav"] = agent
        self.rewards = dict.fromkeys(self.agents, -elapsed)
        self.infos = dict.fromkeys(self.agents, info)
        if self.world.over:
            for a in self.agents:
                self.terminations[a] = self.world.terminated
                self.truncations[a] = self.world.truncated
        self._select()
        self._accumulate_rewards()

    def suggest(self, agent, policy="greedy"):
        """The action the built-in policy ``policy`` would take for ``agent`` (the UAV whose
        turn it is). Asked at every turn of every UAV, it flies as ``arson run --policy
        POLICY`` does, run for run."""
        if agent != self.agent_selection:
            raise ValueError(f"{agent} is not the UAV whose turn it is ({self.agent_selection})")
        return self.world.suggest(policy)



class SearchParallel(_Spaces, ParallelEnv):
    """M UAVs; each step applies the actions of the UAVs whose decisions are due at the
    current simulated time (``infos[agent]["due"]``; the others' actions are not used), then
    runs to the next time a decision is due. Every UAV is rewarded minus the seconds that
    pass."""

    metadata = {"name": "arson_search_parallel_v0", "render_modes": ["rgb_array"]}

    def __init__(self, world, render_mode=None):
        self._take(world, render_mode)

    def _observe_all(self, confirmed):
        due = set()
        if not self.world.over:
            due = {self.possible_agents[u] for u in self._turns_at(self.world.t_s)}
        observations = {a: self.world.observe(self._index[a]) for a in self.agents}
        infos = {}
        for a in self.agents:
            info = self.world.info(confirmed.get(a, ()))
            info["due"] = a in due
            infos[a] = info
        return observations, infos

    def _turns_at(self, t_s):
        # The UAVs due now: at t = 0 every UAV (all start together); after that, the UAV of the
        # next turn (two arrivals at the very same time are rare: the step takes the second
        # one's action too, though its info did not say it was due).
        if t_s == 0.0:
            return range(self.world.agents)
        return [self.world.due()]

    def reset(self, seed=None, options=None):
        self.world.start(seed, options)
        self.agents = self.possible_agents[:]
        return self._observe_all({})

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("the episode is over: call reset()")
        t0 = self.world.t_s
        confirmed = {}
        while not self.world.over and self.world.t_s == t0:
            agent = self.possible_agents[self.world.due()]
            if agent not in actions:
                raise ValueError(f"no action for {agent}, whose decision is due")
            _, cells = self.world.act(self._index[agent], actions[agent])
            confirmed[agent] = cells
        elapsed = self.world.t_s - t0
        rewards = {a: -elapsed for a in self.agents}
        over = self.world.over
        terminations = {a: over and self.world.terminated for a in self.agents}
        truncations = {a: over and self.world.truncated for a in self.agents}
        observations, infos = self._observe_all(confirmed)
        if over:
            self.agents = []
        return observations, rewards, terminations, truncations, infos
