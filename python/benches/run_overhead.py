"""The cost of arson.run over the command line's in-process engine, and of a policy written in
Python per decision, side by side in one run.

    python python/benches/run_overhead.py --arson PATH/TO/arson [--runs N]

1. `arson run --transport inproc --runs N` (the release binary, its human summary) against
   `arson.run(transport="inproc", runs=N)` with its columns made (`result.runs`), pair by
   pair, three pairs: the ratio of their wall times.
2. A policy written in Python (the model's greedy in numpy, `tests/pypolicies.py`), against the
   engine's greedy over the same runs (the same decisions, checked): the time per decision
   that is neither the engine's nor the policy's own (`decide` timed inside).
"""

import argparse
import os
import platform
import subprocess
import sys
import time

import numpy as np

import arson

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
import pypolicies  # noqa: E402


def wall(f):
    t0 = time.perf_counter()
    out = f()
    return time.perf_counter() - t0, out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--arson", required=True)
    parser.add_argument("--runs", type=int, default=100_000)
    parser.add_argument("--policy-runs", type=int, default=2000)
    args = parser.parse_args()
    print(f"# {arson.version}; {platform.machine()}, {os.cpu_count()} CPUs, "
          f"{time.strftime('%Y-%m-%d')}")

    options = dict(runs=args.runs, seed=0, transport="inproc")
    ratios = []
    for pair in range(3):
        cli_s, _ = wall(lambda: subprocess.run(
            [args.arson, "-q", "run", "--transport", "inproc", "--runs", str(args.runs),
             "--seed", "0"], check=True, capture_output=True))
        py_s, result = wall(lambda: arson.run(**options).runs)
        assert result.count == args.runs
        ratios.append(py_s / cli_s)
        print(f"pair {pair}: arson run {cli_s:.2f} s, arson.run {py_s:.2f} s, "
              f"ratio {py_s / cli_s:.3f}")
    print(f"arson.run / arson run over {args.runs} runs: median ratio {np.median(ratios):.3f}")

    # A policy in Python: its decisions are the engine's greedy's (asserted), so the
    # difference of the two runs' times, less the policy's own time, is the price of asking
    # Python.
    class Timed(pypolicies.Greedy):
        own_s = 0.0
        calls = 0

        def decide(self, obs):
            t0 = time.perf_counter()
            cell = super().decide(obs)
            Timed.own_s += time.perf_counter() - t0
            Timed.calls += 1
            return cell

    popts = dict(runs=args.policy_runs, seed=0, transport="inproc", grid="10x10")
    per = []
    for _ in range(3):
        Timed.own_s, Timed.calls = 0.0, 0
        engine_s, engine = wall(lambda: arson.run(policy="greedy", **popts))
        python_s, python = wall(lambda: arson.run(policy=Timed(), **popts))
        assert np.array_equal(engine.runs["search_time_s"], python.runs["search_time_s"])
        decisions = Timed.calls
        per.append((python_s - engine_s - Timed.own_s) / decisions * 1e6)
        print(f"python policy: {decisions} decisions, run {python_s:.3f} s, its own "
              f"{Timed.own_s:.3f} s, engine's greedy {engine_s:.3f} s: "
              f"{per[-1]:.2f} us a decision")
    print(f"price of a Python policy per decision: median {np.median(per):.2f} us")


if __name__ == "__main__":
    main()
