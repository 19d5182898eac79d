#!/usr/bin/env bash
# Runs the cooperation experiments (experiments/comm-*.toml): issue 6's search time, duplicate
# looks and belief spread against message loss, radio range and latency for greedy and greedy-fee
# at M in {2, 4, 10}; issue 15's claiming policies (comm-claim-*) and region policies
# (comm-split-*) under the same limits. Full outputs go to results/cooperation/<sweep>/; the
# summary tables, the baselines and the line figures that docs/COOPERATION.md shows are copied to
# experiments/results/<sweep>/. With --out DIR, the full outputs go to DIR/<sweep>/ and nothing is
# written into the checkout.
#
# Usage: scripts/cooperation.sh [--out DIR] [--transport ipc|inproc] [--runs N]
#   --transport T  the engine (default inproc: fastest; both engines give the same numbers)
#   --runs N       N runs a cell instead of the sweep files' (a smoke run, not the figures)
# ARSON_BIN: the arson to run (default: the release build, built first). See scripts/common.sh.
set -euo pipefail
source "$(dirname "$0")/common.sh"
parse_options "" "$@"
find_arson
keep_in_checkout=1
if [[ -n $out ]]; then keep_in_checkout=0; else out=$checkout/results/cooperation; fi
SECONDS=0
for sweep in comm-drop comm-range comm-latency \
  comm-claim-drop comm-claim-latency comm-claim-range \
  comm-split-drop comm-split-latency comm-split-range; do
  folder=$out/$sweep
  rm -rf "$folder"
  "$arson" sweep "$checkout/experiments/$sweep.toml" --out "$folder" --transport "$transport" \
    --quiet "${runs_args[@]}"
  (( keep_in_checkout )) || continue
  keep=$checkout/experiments/results/$sweep
  rm -rf "$keep"
  mkdir -p "$keep"
  cp "$folder/summary.csv" "$folder/baselines.csv" "$keep/"
  for figure in mean duplicate_looks belief_gap; do
    if [ -f "$folder/figures/$figure.svg" ]; then cp "$folder/figures/$figure.svg" "$keep/"; fi
  done
done
echo "cooperation experiments: ${SECONDS} s ($transport)"
