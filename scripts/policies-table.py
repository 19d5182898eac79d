#!/usr/bin/env python3
"""The table of docs/POLICIES.md: every fast policy at three sensor settings and M = 1, 2, 4, 10.

The region policies (greedy-split, odds-time-split, odds-time-mass) are run at M > 1 only.

Each cell: the mean search time (4000 runs, seed 0, 10x10, in-process), its ratio to the lower
bound (`arson bound`, same seeds), the paired change against greedy (M = 1) or greedy-fee
(M > 1) with its 95% CI (`arson compare`), and the error ratio. planned and planned-fee are left
out of the main table (a PSO plan per decision makes 4000 runs at M = 10 take hours); `--planned
RUNS` gives their rows over fewer runs (their bound and reference on the same RUNS seeds).

Usage: scripts/policies-table.py [--planned RUNS] [ARSON] (default target/release/arson).
"""
import json
import subprocess
import sys

ARGS = sys.argv[1:]
PLANNED_RUNS = None
if ARGS[:1] == ["--planned"]:
    PLANNED_RUNS, ARGS = ARGS[1], ARGS[2:]
ARSON = ARGS[0] if ARGS else "target/release/arson"
SENSORS = [(0.9, 0.05), (0.75, 0.10), (0.5, 0.15)]
AGENTS = [1, 2, 4, 10]
POLICIES = ["random", "coverage", "greedy", "greedy-fee", "odds-time", "odds-time-claim",
            "greedy-split", "odds-time-split", "odds-time-mass", "odds-time-pair"]
# With one UAV these are greedy, odds-time and odds-time-claim: not run again.
SPLIT = {"greedy-split", "odds-time-split", "odds-time-mass"}
RUNS = "4000"


def arson(*args):
    out = subprocess.run([ARSON, *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main():
    policies, runs = POLICIES, RUNS
    if PLANNED_RUNS is not None:
        policies, runs = ["planned", "planned-fee"], PLANNED_RUNS
    print("| sensor | M | policy | mean s | / bound | paired change (95% CI) | error ratio |")
    print("|---|---|---|---|---|---|---|")
    for ptp, pfp in SENSORS:
        for m in AGENTS:
            base = ["--ptp", str(ptp), "--pfp", str(pfp), "--agents", str(m),
                    "--runs", runs, "--transport", "inproc", "--json"]
            bound = arson("bound", *base)["bound_s"]
            ref = "greedy" if m == 1 else "greedy-fee"
            for policy in policies:
                if policy in SPLIT and m == 1:
                    continue
                if policy == ref:
                    run = arson("run", "--policy", policy, *base)["summary"]
                    mean, errors, change = run["mean_search_time_s"], run["error_ratio"], "(reference)"
                else:
                    c = arson("compare", policy, ref, *base)
                    lo, hi = c["diff_ci95_s"]
                    mean, errors = c["mean_a_s"], c["error_ratio_a"]
                    change = f"{100 * c['rel_change']:+.1f} % ([{lo:.1f}, {hi:.1f}] s)"
                print(f"| ({ptp}, {pfp}) | {m} | {policy} | {mean:.1f} | {mean / bound:.2f} | "
                      f"{change} | {errors:.3f} |", flush=True)
            print(f"| ({ptp}, {pfp}) | {m} | *bound* | {bound:.1f} | 1.00 | | |", flush=True)


if __name__ == "__main__":
    main()
