#!/usr/bin/env python3
"""The table of docs/POLICIES.md: every fast policy at three sensor settings and M = 1, 2, 4, 10.

The policies are those the program registers (`arson policies --json`), in its order: every one
but the oracle (told the fires: it is the bound's reference, not a search) and the costly ones.
A policy that is another one when alone (the region policies: greedy-split is greedy with one
UAV) is run at M > 1 only.

Each cell: the mean search time (4000 runs, seed 0, 10x10, in-process), its ratio to the lower
bound (`arson bound`, same seeds), the paired change against greedy (M = 1) or greedy-fee
(M > 1) with its 95% CI (`arson compare`), and the error ratio. planned and planned-fee are left
out of the main table (the costly policies: a PSO plan per decision makes 4000 runs at M = 10
take hours); `--planned RUNS` gives their rows over fewer runs (their bound and reference on the
same RUNS seeds).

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
RUNS = "4000"


def arson(*args):
    out = subprocess.run([ARSON, *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main():
    registered = [p for p in arson("policies", "--json")["policies"] if not p["needs_fires"]]
    # With one UAV these are another policy of the table: not run again.
    alone = {p["name"] for p in registered if p["alone_as"]}
    policies = [p["name"] for p in registered if not p["costly"]]
    runs = RUNS
    if PLANNED_RUNS is not None:
        policies, runs = [p["name"] for p in registered if p["costly"]], PLANNED_RUNS
    print("| sensor | M | policy | mean s | / bound | paired change (95% CI) | error ratio |")
    print("|---|---|---|---|---|---|---|")
    for ptp, pfp in SENSORS:
        for m in AGENTS:
            base = ["--ptp", str(ptp), "--pfp", str(pfp), "--agents", str(m),
                    "--runs", runs, "--transport", "inproc", "--json"]
            bound = arson("bound", *base)["bound_s"]
            ref = "greedy" if m == 1 else "greedy-fee"
            for policy in policies:
                if policy in alone and m == 1:
                    continue
                if policy == ref:
                    run = arson("run", "--policy", policy, *base)["summary"]
                    mean, errors, change = run["mean_search_time_s"], run["error_ratio"], "(reference)"
                else:
                    c = arson("compare", policy, ref, *base)
                    lo, hi = c["diff_ci95_lo_s"], c["diff_ci95_hi_s"]
                    mean, errors = c["mean_search_time_a_s"], c["error_ratio_a"]
                    change = f"{100 * c['rel_change']:+.1f} % ([{lo:.1f}, {hi:.1f}] s)"
                print(f"| ({ptp}, {pfp}) | {m} | {policy} | {mean:.1f} | {mean / bound:.2f} | "
                      f"{change} | {errors:.3f} |", flush=True)
            print(f"| ({ptp}, {pfp}) | {m} | *bound* | {bound:.1f} | 1.00 | | |", flush=True)


if __name__ == "__main__":
    main()
