#!/usr/bin/env bash
# Redraws the README's demo run: 3 UAVs flying greedy-fee on 10 x 10 cells, seed 39, whose one
# fire is in the far corner (cell 9, 9): traced by `arson run --trace`, played by `arson replay`,
# and photographed in headless Chromium at 35 % of the run and at its end
# (replay-demo-early.png, replay-demo-late.png, 1200 x 900).
#
# Usage: scripts/replay-demo.sh [--out DIR]
#   --out DIR      where the two PNGs (and the page, demo.html) go (default: docs/figures/)
# ARSON_BIN: the arson to run (default: this checkout's release build, built first);
# ARSON_CHROMIUM: the browser (default: chromium). See scripts/common.sh.
set -euo pipefail
source "$(dirname "$0")/common.sh"
parse_options "" "$@"
find_arson
out=${out:-$checkout/docs/figures}
mkdir -p "$out"
browser=${ARSON_CHROMIUM:-chromium}
command -v "$browser" >/dev/null || usage_error "no $browser: install Debian's chromium or set ARSON_CHROMIUM" ""
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$arson" run --agents 3 --policy greedy-fee --runs 1 --seed 39 --transport inproc \
  --trace "$work/demo.jsonl" --quiet > /dev/null
"$arson" replay "$work/demo.jsonl" --out "$out/demo.html" --title "demo: 3 UAVs, greedy-fee, seed 39" --quiet
for shot in early:0.35 late:1; do
  name=${shot%%:*}
  at=${shot#*:}
  "$browser" --headless --no-sandbox --disable-gpu --user-data-dir="$work/profile" \
    --window-size=1200,900 --hide-scrollbars --screenshot="$out/replay-demo-$name.png" \
    "file://$out/demo.html#t=$at" > /dev/null 2>&1
  [[ -s $out/replay-demo-$name.png ]] || { echo "replay-demo.sh: no screenshot from $browser" >&2; exit 1; }
done
rm -f "$out/demo.html"
echo "replay-demo.sh: $out/replay-demo-early.png, $out/replay-demo-late.png"
