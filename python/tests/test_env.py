"""arson.env: Gymnasium's and PettingZoo's own checkers, and the engine's runs reproduced by
stepping the environments."""

import json
import os
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pettingzoo = pytest.importorskip("pettingzoo")

sys.path.insert(0, os.path.dirname(__file__))

import arson.env  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test  # noqa: E402


def test_gymnasiums_env_checker_passes():
    check_env(arson.env.SearchEnv(grid="6x5"), skip_render_check=False)
    check_env(arson.env.SearchEnv(grid="6x5", render_mode="rgb_array"), skip_render_check=False)


def test_the_env_is_registered_with_gymnasium():
    env = gymnasium.make("arson/Search-v0", grid="5x4")
    obs, info = env.reset(seed=3)
    assert obs["belief"].shape == (4, 5)
    assert info["run"] == 0 and info["seed"] == 3


def test_pettingzoos_api_tests_pass():
    api_test(arson.env.aec_env(agents=3, grid="6x5"), num_cycles=1000)
    parallel_api_test(arson.env.parallel_env(agents=3, grid="6x5"), num_cycles=1000)


def test_pettingzoos_seed_tests_pass():
    seed_test(lambda: arson.env.aec_env(agents=3, grid="6x5"), num_cycles=200)
    parallel_seed_test(lambda: arson.env.parallel_env(agents=3, grid="6x5"), num_cycles=200)


@pytest.mark.parametrize("policy", ["greedy", "greedy-fee", "odds-time-claim", "planned"])
@pytest.mark.parametrize("agents", [1, 3])
def test_stepping_with_suggestions_reproduces_the_command_line(cli, policy, agents):
    runs, seed = 15, 11
    want = json.loads(
        cli("run", "--json", f"--policy={policy}", f"--agents={agents}", f"--runs={runs}",
            f"--seed={seed}", "--grid=8x7", "--ptp=0.8", "--pfp=0.1")
    )["runs"]
    env = arson.env.aec_env(agents=agents, grid="8x7", ptp=0.8, pfp=0.1)
    for run in range(runs):
        env.reset(seed=seed) if run == 0 else env.reset()
        returns = {a: 0.0 for a in env.possible_agents}
        info = None
        for agent in env.agent_iter():
            obs, reward, terminated, truncated, info = env.last()
            returns[agent] += reward
            if terminated or truncated:
                env.step(None)
                continue
            env.step(env.suggest(agent, policy))
        assert info["search_time_s"] == want[run]["search_time_s"], (policy, agents, run)
        assert info["found"] == want[run]["found"]
        assert info["errors"] == want[run]["errors"]
        for a in env.possible_agents:
            assert returns[a] == pytest.approx(-want[run]["search_time_s"], abs=1e-6)


def test_single_uav_return_is_minus_the_search_time_and_the_mask_hides_confirmed_cells():
    env = arson.env.SearchEnv(grid="6x6", ptp=0.9, pfp=0.05)
    obs, info = env.reset(seed=5)
    total, done = 0.0, False
    while not done:
        mask = obs["action_mask"]
        belief = obs["belief"].reshape(-1)
        # A cell confirmed (posterior at the confirmation threshold) is masked.
        assert all(mask[c] == 0 for c in np.flatnonzero(belief >= 0.95))
        obs, reward, terminated, truncated, info = env.step(env.suggest("greedy"))
        total += reward
        done = terminated or truncated
    assert total == pytest.approx(-info["search_time_s"], abs=1e-6)


def test_bad_options_and_actions_are_refused_with_their_words():
    with pytest.raises(arson.ConfigError, match="agents = 2"):
        arson.env.SearchEnv(agents=2)
    with pytest.raises(arson.ConfigError, match="transport = ipc"):
        arson.env.SearchEnv(transport="ipc")
    env = arson.env.SearchEnv(grid="4x4")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="a cell from 0 to 15"):
        env.step(16)


def test_the_vector_env_steps_the_engines_runs_in_order(cli):
    n, seed = 4, 2
    want = json.loads(cli("run", "--json", "--policy=greedy", "--runs=12", f"--seed={seed}",
                          "--grid=6x5", "--agents=1"))["runs"]
    venv = arson.env.VectorSearchEnv(num_envs=n, grid="6x5")
    assert venv.observation_space["belief"].shape == (n, 5, 6)
    obs, infos = venv.reset(seed=seed)
    assert obs in venv.observation_space
    # The vector's env i, stepped with the engine's own greedy (a Python greedy: the model's), ends
    # its episodes with the search times of runs i, i + n, ...
    import pypolicies

    policy = pypolicies.Greedy()
    ended = {}
    returns = np.zeros(n)
    while not all(run in ended for run in range(12)):
        actions = np.array([policy.decide({k: v[i] for k, v in obs.items()}) for i in range(n)])
        obs, rewards, terminated, truncated, infos = venv.step(actions)
        # The observations the steps' changes make are the engine's whole ones.
        belief, mask = venv.full_observation()
        assert np.array_equal(obs["belief"], belief) and np.array_equal(obs["action_mask"], mask)
        returns += rewards
        for i in np.flatnonzero(terminated | truncated):
            ended[int(infos["run"][i])] = (infos["search_time_s"][i], returns[i])
            returns[i] = 0.0
    for run in range(12):
        assert ended[run][0] == want[run]["search_time_s"], run
        assert ended[run][1] == pytest.approx(-want[run]["search_time_s"], abs=1e-6)


def test_render_draws_the_projects_picture_of_the_run():
    env = arson.env.SearchEnv(grid="8x6", render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(5):
        env.step(env.suggest("greedy"))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] > 100 and frame.shape[1] > 100
    # Not a blank page: the belief map and the path are drawn.
    assert (frame < 250).any(axis=2).mean() > 0.05
    aec = arson.env.aec_env(agents=2, grid="5x5", render_mode="rgb_array")
    aec.reset(seed=0)
    assert aec.render().shape[2] == 3


@pytest.mark.parametrize("threads", [1, 3])
def test_the_vector_envs_observations_stay_the_engines_under_random_actions(threads):
    venv = arson.env.VectorSearchEnv(num_envs=8, grid="4x4", max_time_h=0.05, threads=threads)
    obs, _ = venv.reset(seed=5)
    rng = np.random.default_rng(0)
    ended, rewards = 0, []
    for _ in range(300):
        obs, reward, terminated, truncated, infos = venv.step(rng.integers(16, size=8))
        rewards.append(reward)
        ended += int((terminated | truncated).sum())
        belief, mask = venv.full_observation()
        assert np.array_equal(obs["belief"], belief) and np.array_equal(obs["action_mask"], mask)
    assert ended > 8  # autoresets happened
    # The same on any number of threads: compared with one thread's.
    if threads > 1:
        one = arson.env.VectorSearchEnv(num_envs=8, grid="4x4", max_time_h=0.05, threads=1)
        one.reset(seed=5)
        rng = np.random.default_rng(0)
        for reward in rewards:
            assert np.array_equal(one.step(rng.integers(16, size=8))[1], reward)


@pytest.mark.parametrize("policy", ["greedy-fee", "odds-time-claim"])
def test_the_env_is_the_engines_world_with_a_channel_and_a_prior_map(cli, tmp_path, policy):
    # A prior map (a column of prior 0 never flown to), a lossy, late channel: stepping with
    # the policy's suggestions still gives arson run's search times, run for run.
    rows = []
    for b in range(5):
        rows.append(",".join("0" if a == 0 else f"{0.02 + 0.01 * ((a + b) % 3):.2f}"
                             for a in range(6)))
    prior = tmp_path / "prior.csv"
    prior.write_text("\n".join(rows) + "\n")
    options = dict(agents=3, grid="6x5", drop=0.2, latency_s=3, prior_map=str(prior))
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in options.items()]
    want = json.loads(cli("run", "--json", f"--policy={policy}", "--runs=10", "--seed=4",
                          "--transport=inproc", *flags))["runs"]
    env = arson.env.aec_env(**options)
    for run in range(10):
        env.reset(seed=4) if run == 0 else env.reset()
        info = None
        for agent in env.agent_iter():
            obs, _, terminated, truncated, info = env.last()
            if terminated or truncated:
                env.step(None)
                continue
            # Never a cell of prior 0 in the mask.
            assert not obs["action_mask"].reshape(5, 6)[:, 0].any()
            env.step(env.suggest(agent, policy))
        assert info["search_time_s"] == want[run]["search_time_s"], (policy, run)
        assert info["errors"] == want[run]["errors"]
