"""Policies written in plain Python for the tests (a module of its own, so that agent
processes can import them)."""

import numpy as np


class Greedy:
    """the model's greedy (thesis 4-3-4) in numpy: the unconfirmed cell maximising
    ``(l_max - |W - W_cur|) / l_max * P(W)``, ties to the lowest index; loiter when nothing is
    left. The distances are in cells (the factor does not depend on the cell width)."""

    def decide(self, obs):
        b, a = obs["belief"].shape
        mask = obs["action_mask"].astype(bool)
        position = int(obs["position"])
        if not mask.any():
            return position
        ys, xs = np.divmod(np.arange(a * b), a)
        d = np.hypot(xs - position % a, ys - position // a)
        l_max = np.hypot(a, b)
        score = (l_max - d) / l_max * obs["belief"].reshape(-1).astype(np.float64)
        score[~mask] = -np.inf
        return int(np.argmax(score))


class Wanderer:
    """A random walk to a neighbouring cell, seeded by the run: its state is its generator."""

    def start_run(self, uav, agents, run_seed):
        self.rng = np.random.default_rng([run_seed, uav])
        self.starts = getattr(self, "starts", 0) + 1

    def decide(self, obs):
        b, a = obs["belief"].shape
        p = int(obs["position"])
        x, y = p % a, p // a
        dx, dy = self.rng.integers(-1, 2, size=2)
        x, y = min(max(x + dx, 0), a - 1), min(max(y + dy, 0), b - 1)
        return int(y * a + x)

    def state(self):
        return self.rng.bit_generator.state

    def restore(self, state):
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = state


class Broken:
    """Raises at its third decision."""

    def __init__(self):
        self.calls = 0

    def decide(self, obs):
        self.calls += 1
        if self.calls == 3:
            raise ZeroDivisionError("the policy's own bug")
        return 0


class OffTheGrid:
    def decide(self, obs):
        return obs["belief"].size
