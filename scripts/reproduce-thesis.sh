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
# Usage: scripts/reproduce-thesis.sh [--out DIR] [--transport ipc|inproc] [--runs N] [--only FIGS]
#   --out DIR      where the folders go (default: the checkout's results/thesis/)
#   --transport T  the engine (default inproc: fastest; ipc gives the same numbers)
#   --runs N       N runs a cell instead of the sweep files' (a smoke run, not the figures)
#   --only FIGS    only these figures, comma-separated: fig4-5, fig4-6, fig4-7, fig4-8, fig4-9
#                  (fig4-8's theoretical individual needs fig4-7: run too when DIR lacks it)
# ARSON_BIN: the arson to run (default: the release build, built first). See scripts/common.sh.
set -euo pipefail
source "$(dirname "$0")/common.sh"
parse_options "--only" "$@"
all=(fig4-5 fig4-6 fig4-7 fig4-8 fig4-9)
only=()
if (( ${#extra_args[@]} )); then
  IFS=, read -r -a only <<< "${extra_args[1]}"
  for fig in "${only[@]}"; do
    [[ " ${all[*]} " == *" $fig "* ]] || usage_error "--only $fig: one of ${all[*]}" ", --only FIGS"
  done
fi
wanted() { (( ${#only[@]} == 0 )) || [[ " ${only[*]} " == *" $1 "* ]]; }
find_arson
out=${out:-$checkout/results/thesis}
experiments=$checkout/experiments
mkdir -p "$out"
start=$(date +%s.%N)
# fig4-8 draws its theoretical individual from fig4-7's summary: made too when it is not there.
needs_47=no
if wanted fig4-8 && ! wanted fig4-7 && [[ ! -f $out/fig4-7/summary.csv ]]; then
  echo "reproduce-thesis.sh: fig4-8 needs fig4-7's summary, which $out lacks: running fig4-7 too" >&2
  needs_47=yes
fi
for fig in fig4-5 fig4-6 fig4-7; do
  wanted "$fig" || [[ $fig == fig4-7 && $needs_47 == yes ]] || continue
  rm -rf "${out:?}/$fig"
  "$arson" sweep "$experiments/$fig.toml" --out "$out/$fig" --transport "$transport" --quiet \
    "${runs_args[@]}"
done

# Theoretical individual: greedy mean (s) at A B / M cells from Fig 4-7's summary (A B = 100 here).
if wanted fig4-8; then
awk -F, '
  FNR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
  $col["policy"] == "greedy" { split($col["grid"], ab, "x"); n++; c[n] = ab[1] * ab[2]; m[n] = $col["mean_search_time_s"] }
  END {
    print "agents,cells_per_uav,mean_search_time_s"
    for (agents = 1; agents <= 10; agents++) {
      x = 100 / agents
      for (i = 1; i < n; i++) if (c[i] <= x && x <= c[i + 1]) break
      y = m[i] + (m[i + 1] - m[i]) * (x - c[i]) / (c[i + 1] - c[i])
      printf "%d,%.6g,%.6f\n", agents, x, y
    }
  }
' "$out/fig4-7/summary.csv" > "$out/theoretical_individual.csv"
fi

for fig in fig4-8 fig4-9; do
  wanted "$fig" || continue
  rm -rf "${out:?}/$fig"
  ref=()
  if [ "$fig" = fig4-8 ]; then ref=(--reference "theoretical individual (thesis)=$out/theoretical_individual.csv"); fi
  "$arson" sweep "$experiments/$fig.toml" --out "$out/$fig" --transport "$transport" --quiet \
    "${runs_args[@]}" "${ref[@]}"
done
if wanted fig4-8; then
  mv "$out/theoretical_individual.csv" "$out/fig4-8/theoretical_individual.csv"
fi

end=$(date +%s.%N)
if (( ${#only[@]} )); then
  echo "${only[*]} of chapter 4 reproduced into $out in $(echo "$end - $start" | bc) s"
else
  echo "chapter 4 reproduced into $out in $(echo "$end - $start" | bc) s"
fi
