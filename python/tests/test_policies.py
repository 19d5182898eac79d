"""Policies written in Python: in-process and in agent processes, the same runs; their
errors are raised, not lost; a greedy from the model's statement agrees with the engine's."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import pypolicies  # noqa: E402

import arson  # noqa: E402


def test_a_python_policy_runs_the_same_in_process_and_in_agent_processes():
    options = dict(agents=3, runs=8, seed=4, grid="7x6", ptp=0.85)
    for make in (pypolicies.Greedy, pypolicies.Wanderer):
        inproc = arson.run(policy=make(), transport="inproc", **options)
        ipc = arson.run(policy=make(), transport="ipc", ipc_name=f"pyp{os.getpid() % 10000}",
                        **options)
        assert ipc.records() == inproc.records(), make.__name__
        assert inproc.config["policy"] == "python"


def test_a_python_policy_survives_restarts_from_its_checkpoints():
    # Killed and restarted agent processes take the policy's state back from their
    # checkpoints (state/restore): the runs are the in-process ones.
    options = dict(agents=3, runs=6, seed=9, grid="6x6", kill="1@150", restart_after="60")
    inproc = arson.run(policy=pypolicies.Wanderer(), transport="inproc", **options)
    ipc = arson.run(policy=pypolicies.Wanderer(), transport="ipc",
                    ipc_name=f"pyr{os.getpid() % 10000}", **options)
    assert ipc.records() == inproc.records()
    assert any(r["restarted"] for r in inproc.records())


def test_the_policys_exception_is_raised_and_the_engine_goes_on_after():
    with pytest.raises(ZeroDivisionError, match="the policy's own bug"):
        arson.run(policy=pypolicies.Broken(), transport="inproc", runs=50, grid="5x5")
    with pytest.raises(arson.ConfigError, match="returned 25: a cell from 0 to 24"):
        arson.run(policy=pypolicies.OffTheGrid(), transport="inproc", runs=5, grid="5x5")
    with pytest.raises(arson.ConfigError, match="decide"):
        arson.run(policy=object(), transport="inproc")
    with pytest.raises(arson.ConfigError, match="give the policy object itself"):
        arson.run(policy="python", transport="inproc")
    assert len(arson.run(runs=4, transport="inproc")) == 4


def test_a_policy_that_does_not_pickle_is_refused_for_agent_processes():
    class Local(pypolicies.Greedy):
        pass

    with pytest.raises(arson.ConfigError, match="must pickle"):
        arson.run(policy=Local(), transport="ipc", runs=2)
    assert len(arson.run(policy=Local(), transport="inproc", runs=2, grid="4x4")) == 2


def test_a_greedy_written_from_spec_agrees_with_the_engines_through_the_env():
    pytest.importorskip("gymnasium")
    import arson.env

    runs, seed = 2000, 21
    options = dict(grid="10x10", ptp=0.9, pfp=0.05)
    engine = arson.run(policy="greedy", transport="inproc", runs=runs, seed=seed, **options)
    want = engine.runs["search_time_s"]
    env = arson.env.SearchEnv(**options)
    policy = pypolicies.Greedy()
    got = np.empty(runs)
    for run in range(runs):
        obs, info = env.reset(seed=seed) if run == 0 else env.reset()
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy.decide(obs))
            done = terminated or truncated
        got[run] = info["search_time_s"]
    half_width = 1.96 * want.std(ddof=1) / np.sqrt(runs)
    assert abs(got.mean() - want.mean()) <= half_width, (got.mean(), want.mean(), half_width)
    # Run for run most are the same: only a near tie read in float32 can go the other way.
    assert np.mean(got == want) > 0.9
