#!/usr/bin/env bash
# Fuzzing: runs each cargo-fuzz target of fuzz/ (every decoder of outside bytes: the wire types,
# the journal, config and sweep files, traces, prior maps, GeoJSON) for a bounded time, from its
# seed corpus in fuzz/corpus/TARGET (the inputs it finds are added there, in a copy under
# target/fuzz-corpus so that the checkout's seeds stay as committed).
#
# Usage: scripts/fuzz.sh [TARGET ...]        (default: every target)
# Environment:
#   FUZZ_SECONDS    each target's time (default 60; hours for a long run)
#   FUZZ_SANITIZER  address (default: libFuzzer with the address sanitizer, optimised; needs the
#                   nightly toolchain) or none (coverage-guided only, unoptimised, built in a
#                   fraction of the time on the machine's own toolchain: what CI runs)
#   FUZZ_JOBS       parallel libFuzzer jobs per target (default 1)
#
# The targets build on arson-decoders, which compiles ARSOn's crates without their `process`
# features: neither iceoryx2 nor Zenoh is in the fuzz build. cargo-fuzz is installed from
# crates.io when missing. A crash stops the script with exit 1 and leaves its input in
# fuzz/artifacts/TARGET/ (replay it with `cargo fuzz run -s SANITIZER TARGET FILE`).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${FUZZ_SECONDS:-60}
jobs=${FUZZ_JOBS:-1}
sanitizer=${FUZZ_SANITIZER:-address}
all=(wire journal config sweep trace prior_map geojson)
targets=("$@")
if (( ${#targets[@]} == 0 )); then targets=("${all[@]}"); fi
for t in "${targets[@]}"; do
    if [[ ! " ${all[*]} " == *" $t "* ]]; then
        echo "fuzz.sh: no target $t: allowed: ${all[*]}" >&2
        exit 2
    fi
done
if ! [[ "$seconds" =~ ^[1-9][0-9]*$ ]]; then
    echo "fuzz.sh: FUZZ_SECONDS=$seconds: allowed: a whole number of seconds, 1 or more" >&2
    exit 2
fi
if ! [[ "$jobs" =~ ^[1-9][0-9]*$ ]]; then
    echo "fuzz.sh: FUZZ_JOBS=$jobs: allowed: a whole number, 1 or more" >&2
    exit 2
fi
case "$sanitizer" in
    address)
        if ! rustup toolchain list | grep -q '^nightly'; then
            echo "fuzz.sh: FUZZ_SANITIZER=address needs the nightly toolchain" \
                "(rustup toolchain install nightly); FUZZ_SANITIZER=none runs without it" >&2
            exit 2
        fi
        toolchain=+nightly
        build=(-s address)
        ;;
    none)
        toolchain=
        build=(-s none --dev)
        ;;
    *)
        echo "fuzz.sh: FUZZ_SANITIZER=$sanitizer: allowed: address, none" >&2
        exit 2
        ;;
esac
if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "== installing cargo-fuzz from crates.io (cargo install cargo-fuzz --locked)"
    start=$SECONDS
    cargo install cargo-fuzz --locked --quiet
    echo "== installed in $(( SECONDS - start )) s"
fi

mkdir -p target
echo "== building the fuzz targets (sanitizer: $sanitizer)"
start=$SECONDS
# Every target in one cargo build (they share the crates), else each one asked for.
if (( ${#targets[@]} == ${#all[@]} )); then wanted=(""); else wanted=("${targets[@]}"); fi
(cd fuzz && for t in "${wanted[@]}"; do
    cargo $toolchain fuzz build "${build[@]}" $t || exit 1
done) >target/fuzz-build.log 2>&1 || {
    tail -20 target/fuzz-build.log >&2
    echo "fuzz.sh: the build of the fuzz targets failed (target/fuzz-build.log)" >&2
    exit 1
}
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
    if (cd fuzz && cargo $toolchain fuzz run "${build[@]}" "$t" "../$corpus" -- \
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
