#!/usr/bin/env bash
# Runs issue 6's cooperation experiments (experiments/comm-*.toml): search time, duplicate looks
# and belief spread against message loss, radio range and latency, for greedy and greedy-fee at
# M in {2, 4, 10}. Full outputs go to results/cooperation/<sweep>/; the summary tables and the
# figures that docs/COOPERATION.md shows are copied to experiments/results/<sweep>/.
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
for sweep in comm-drop comm-range comm-latency; do
  out=results/cooperation/$sweep
  rm -rf "$out"
  "$arson" sweep "experiments/$sweep.toml" --out "$out" --transport "$transport" --quiet
  keep=experiments/results/$sweep
  rm -rf "$keep"
  mkdir -p "$keep"
  cp "$out/summary.csv" "$keep/"
  cp "$out"/figures/{mean,duplicate_looks,belief_gap}.svg "$keep/"
done
echo "cooperation experiments: ${SECONDS} s ($transport)"
