#!/usr/bin/env bash
# Runs the cooperation experiments (experiments/comm-*.toml): issue 6's search time, duplicate
# looks and belief spread against message loss, radio range and latency for greedy and greedy-fee
# at M in {2, 4, 10}; issue 15's claiming policies (comm-claim-*) and region policies
# (comm-split-*) under the same limits. Full outputs go to results/cooperation/<sweep>/; the
# summary tables, the baselines and the line figures that docs/COOPERATION.md shows are copied to
# experiments/results/<sweep>/.
#
# Usage: scripts/cooperation.sh [--transport ipc|inproc]   (default inproc: fastest; both engines
# give the same numbers)
set -euo pipefail
cd "$(dirname "$0")/.."
transport=inproc
if [ "${1:-}" = "--transport" ]; then transport="$2"; fi

cargo build --release --bins --quiet
arson=target/release/arson
SECONDS=0
for sweep in comm-drop comm-range comm-latency \
  comm-claim-drop comm-claim-latency comm-claim-range \
  comm-split-drop comm-split-latency comm-split-range; do
  out=results/cooperation/$sweep
  rm -rf "$out"
  "$arson" sweep "experiments/$sweep.toml" --out "$out" --transport "$transport" --quiet
  keep=experiments/results/$sweep
  rm -rf "$keep"
  mkdir -p "$keep"
  cp "$out/summary.csv" "$out/baselines.csv" "$keep/"
  for figure in mean duplicate_looks belief_gap; do
    if [ -f "$out/figures/$figure.svg" ]; then cp "$out/figures/$figure.svg" "$keep/"; fi
  done
done
echo "cooperation experiments: ${SECONDS} s ($transport)"
