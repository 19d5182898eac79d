#!/usr/bin/env bash
# Regenerates chapter 4's experiments (docs/RESULTS.md): one folder per figure with runs.csv,
# summary.csv, manifest.json and figures/*.svg.
#
# Fig 4-8's "theoretical individual" line is made as the thesis made it, from the grid-size data
# (Fig 4-7): single-UAV greedy on A B / M cells, interpolated linearly in A B between the measured
# grid sizes; it is written to results/thesis/fig4-8/theoretical_individual.csv and drawn into that
# figure's mean plot, labelled "theoretical individual (thesis)"; the fair split (global prior, common
# start) is the policy greedy-split of the same sweep (docs/POLICIES.md).
#
# Usage: scripts/reproduce-thesis.sh [--out DIR] [--transport ipc|inproc] [--runs N]
#   --out DIR      where the folders go (default: the checkout's results/thesis/)
#   --transport T  the engine (default inproc: fastest; ipc gives the same numbers)
#   --runs N       N runs a cell instead of the sweep files' (a smoke run, not the figures)
# ARSON_BIN: the arson to run (default: the release build, built first). See scripts/common.sh.
set -euo pipefail
source "$(dirname "$0")/common.sh"
parse_options "" "$@"
find_arson
out=${out:-$checkout/results/thesis}
experiments=$checkout/experiments
mkdir -p "$out"
start=$(date +%s.%N)
for fig in fig4-5 fig4-6 fig4-7; do
  rm -rf "${out:?}/$fig"
  "$arson" sweep "$experiments/$fig.toml" --out "$out/$fig" --transport "$transport" --quiet \
    "${runs_args[@]}"
done

# Theoretical individual: greedy mean (s) at A B / M cells from Fig 4-7's summary (A B = 100 here).
awk -F, '
  FNR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
  $col["policy"] == "greedy" { split($col["grid"], ab, "x"); n++; c[n] = ab[1] * ab[2]; m[n] = $col["mean_s"] }
  END {
    print "agents,cells_per_uav,mean_s"
    for (agents = 1; agents <= 10; agents++) {
      x = 100 / agents
      for (i = 1; i < n; i++) if (c[i] <= x && x <= c[i + 1]) break
      y = m[i] + (m[i + 1] - m[i]) * (x - c[i]) / (c[i + 1] - c[i])
      printf "%d,%.6g,%.6f\n", agents, x, y
    }
  }
' "$out/fig4-7/summary.csv" > "$out/theoretical_individual.csv"

for fig in fig4-8 fig4-9; do
  rm -rf "${out:?}/$fig"
  ref=()
  if [ "$fig" = fig4-8 ]; then ref=(--reference "theoretical individual (thesis)=$out/theoretical_individual.csv"); fi
  "$arson" sweep "$experiments/$fig.toml" --out "$out/$fig" --transport "$transport" --quiet \
    "${runs_args[@]}" "${ref[@]}"
done
mv "$out/theoretical_individual.csv" "$out/fig4-8/theoretical_individual.csv"

end=$(date +%s.%N)
echo "chapter 4 reproduced into $out in $(echo "$end - $start" | bc) s"
