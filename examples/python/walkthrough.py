# %% [markdown]
# # ARSOn from Python: a walk-through
#
# Cells in the `# %%` format (Jupyter, VS Code and `jupytext` open it as a notebook; `python
# examples/python/walkthrough.py` runs it whole). Needs `pip install ./python` (from the
# checkout's root) and, for the environments, `pip install gymnasium pettingzoo`; pandas and
# matplotlib are used when present. docs/PYTHON.md explains each step.

# %%
import numpy as np

import arson

print(arson.version)
print(list(arson.policies()))

# %% [markdown]
# ## 1. An experiment: the options of `arson run`, in snake case

# %%
result = arson.run(policy="greedy-fee", agents=4, ptp=0.75, pfp=0.1, runs=500, seed=0,
                   transport="inproc")
print(result)
times = result.runs["search_time_s"]  # numpy, one value per run
print(f"mean {times.mean():.1f} s, median {np.median(times):.1f} s")
print(result.summary["mean_search_time_s"], result.summary["ci95_lo_s"], result.summary["ci95_hi_s"])

# %% [markdown]
# ## 2. A DataFrame, a plot

# %%
try:
    frame = result.to_pandas()
    print(frame[["run", "search_time_s", "found", "errors"]].head())
except ImportError:
    print("(pandas is not installed)")
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.hist(times, bins=40)
    plt.xlabel("search time (s)")
    plt.ylabel("runs")
    plt.savefig("search-times.png")
    print("search-times.png")
except ImportError:
    print("(matplotlib is not installed)")

# %% [markdown]
# ## 3. The lower bound and a paired comparison

# %%
options = dict(agents=4, ptp=0.75, pfp=0.1, runs=500, seed=0, transport="inproc")
print("bound", arson.bound(**options)["bound_s"])
c = arson.compare("greedy-fee", "greedy", **options)
print({k: c[k] for k in ("diff_s", "diff_ci95_lo_s", "diff_ci95_hi_s", "a_faster_share")})

# %% [markdown]
# ## 4. A policy written in Python
#
# `decide(observation)` returns the next cell; the observation is what the environments
# show (`belief`, `position`, `t_s`, `plans`, `action_mask`). This one weighs each cell's
# posterior by `1 / (1 + distance)`, a steeper discount than greedy's, and is compared with
# the engine's greedy and the lower bound over the same runs.


# %%
class Discounted:
    def decide(self, obs):
        b, a = obs["belief"].shape
        allowed = obs["action_mask"] == 1
        here = int(obs["position"])
        if not allowed.any():
            return here
        rows, cols = np.divmod(np.arange(a * b), a)
        distance = np.hypot(cols - here % a, rows - here // a)
        value = obs["belief"].ravel() / (1.0 + distance)
        return int(np.argmax(np.where(allowed, value, -1.0)))


same = dict(agents=1, runs=300, seed=1, transport="inproc")
mine = arson.run(policy=Discounted(), **same)
engine = arson.run(policy="greedy", **same)
print("discounted", round(mine.summary["mean_search_time_s"], 1),
      "greedy", round(engine.summary["mean_search_time_s"], 1),
      "bound", round(arson.bound(**same)["bound_s"], 1))

# %% [markdown]
# ## 5. Gymnasium: a training loop's skeleton
#
# One UAV; the reward is minus the simulated seconds, so a return is minus the search time.

# %%
try:
    import arson.env

    env = arson.env.SearchEnv(grid="10x10", ptp=0.9, pfp=0.05)
    returns = []
    for episode in range(20):
        obs, info = env.reset(seed=0) if episode == 0 else env.reset()
        done, total = False, 0.0
        while not done:
            # A learned policy goes here; this one takes the engine's greedy choice.
            action = env.suggest("greedy")
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
    print("mean return", np.mean(returns), "= minus the mean search time")
except ImportError:
    print("(gymnasium is not installed)")

# %% [markdown]
# ## 6. PettingZoo: M UAVs, one decision at a time in simulated time

# %%
try:
    aec = arson.env.aec_env(agents=3, grid="10x10")
    aec.reset(seed=0)
    for agent in aec.agent_iter():
        obs, reward, terminated, truncated, info = aec.last()
        aec.step(None if terminated or truncated else aec.suggest(agent, "odds-time-claim"))
    print("search time", info["search_time_s"])
except (ImportError, NameError):
    print("(pettingzoo is not installed)")
