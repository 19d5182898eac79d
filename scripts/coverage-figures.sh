#!/usr/bin/env bash
# Redraws thesis chapter 3's figures (MODEL section 11): Fig 3-3 (overlap ratio), Fig 3-14 and
# 3-15 (best multi-UAV method and its loss ratio over M and sqrt(N)) from the thesis's formulas
# and from built, certified paths, and a picture of each method's paths.
#
# Usage: scripts/coverage-figures.sh [--out DIR] [--built-sqrt-n K]
#   --out DIR         where the figures go (default: the checkout's experiments/results/coverage/)
#   --built-sqrt-n K  the built maps up to N = K^2 (default 200: N = 40 000)
# ARSON_BIN: the arson to run (default: the release build, built first). See scripts/common.sh.
set -euo pipefail
source "$(dirname "$0")/common.sh"
parse_options "--built-sqrt-n" "$@"
[[ -z ${runs_args[*]} && $transport == inproc ]] ||
    usage_error "--runs and --transport do not apply to chapter 3's figures" ", --built-sqrt-n"
find_arson
out=${out:-$checkout/experiments/results/coverage}
SECONDS=0
"$arson" coverage-figures --out "$out" "${extra_args[@]}"
echo "coverage figures: ${SECONDS} s"
