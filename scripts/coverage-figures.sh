#!/usr/bin/env bash
# Redraws thesis chapter 3's figures (SPEC section 11) into experiments/results/coverage/: Fig 3-3
# (overlap ratio), Fig 3-14 and 3-15 (best multi-UAV method and its loss ratio over M and
# sqrt(N)) from the thesis's formulas and from built, certified paths, and a picture of each
# method's paths.
#
# Usage: scripts/coverage-figures.sh [--built-sqrt-n K]   (default 200: maps up to N = 40 000)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --bins --quiet
SECONDS=0
target/release/arson coverage-figures --out experiments/results/coverage "$@"
echo "coverage figures: ${SECONDS} s"
