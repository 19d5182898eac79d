#!/usr/bin/env bash
# Fuzzing: runs each cargo-fuzz target of fuzz/ (every decoder of outside bytes: the wire types,
# the journal, config and sweep files, traces, prior maps, GeoJSON) for a bounded time, from its
# seed corpus in fuzz/corpus/TARGET (the inputs it finds are added there, in a copy under
# target/fuzz-corpus so that the checkout's seeds stay as committed).
#
# Usage: scripts/fuzz.sh [TARGET ...]        (default: every target)
# Environment: FUZZ_SECONDS (each target's time, default 60; hours for a long run), FUZZ_JOBS
# (parallel libFuzzer jobs per target, default 1).
#
# Needs the nightly toolchain (cargo-fuzz's sanitizers) and cargo-fuzz, installed from crates.io
# when missing. A crash stops the script with exit 1 and leaves its input in
# fuzz/artifacts/TARGET/ (replay it with `cargo +nightly fuzz run TARGET FILE`).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${FUZZ_SECONDS:-60}
jobs=${FUZZ_JOBS:-1}
all=(wire journal config sweep trace prior_map geojson)
targets=("$@")
if (( ${#targets[@]} == 0 )); then targets=("${all[@]}"); fi
for t in "${targets[@]}"; do
    if [[ ! " ${all[*]} " == *" $t "* ]]; then
        echo "fuzz.sh: no target $t: allowed: ${all[*]}" >&2
        exit 2
    fi
done
if ! rustup toolchain list | grep -q '^nightly'; then
    echo "fuzz.sh: the nightly toolchain is needed (rustup toolchain install nightly)" >&2
    exit 2
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "== installing cargo-fuzz from crates.io (cargo install cargo-fuzz --locked)"
    cargo install cargo-fuzz --locked
fi

echo "== building the fuzz targets (nightly, address sanitizer)"
start=$SECONDS
for t in "${targets[@]}"; do
    (cd fuzz && cargo +nightly fuzz build "$t") >target/fuzz-build.log 2>&1 || {
        tail -20 target/fuzz-build.log >&2
        echo "fuzz.sh: the build of $t failed (target/fuzz-build.log)" >&2
        exit 1
    }
done
echo "== built in $(( SECONDS - start )) s"

status=0
for t in "${targets[@]}"; do
    corpus=target/fuzz-corpus/$t
    mkdir -p "$corpus"
    cp -n fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
    log=target/fuzz-corpus/$t.log
    echo "== $t: ${seconds} s"
    # Parallel jobs only when asked: libFuzzer's -jobs writes each job's log into fuzz/.
    parallel=()
    if (( jobs > 1 )); then parallel=(-jobs="$jobs" -workers="$jobs"); fi
    if (cd fuzz && cargo +nightly fuzz run "$t" "../$corpus" -- \
        -max_total_time="$seconds" "${parallel[@]}" -rss_limit_mb=2048 \
        -max_len=65536 -print_final_stats=1) >"$log" 2>&1; then
        runs=$(grep -ao 'stat::number_of_executed_units: *[0-9]*' "$log" | awk '{s += $2} END {print s + 0}')
        echo "   $runs inputs, no failure; corpus $(find "$corpus" -type f | wc -l) inputs"
    else
        status=1
        echo "   FAILED: see $log and fuzz/artifacts/$t/"
        grep -a -m 5 -E 'panicked|ERROR: AddressSanitizer|SUMMARY|Test unit written' "$log" || true
    fi
done
exit "$status"
