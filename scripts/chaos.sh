#!/usr/bin/env bash
# Chaos run: R runs of M = 8 UAVs under the multi-process engine while random agents are killed
# with SIGKILL at random wall-clock moments. Every run must end (found, or censored when no UAV is
# left), none may hang, and nothing may be left in shared memory afterwards.
#
# Each run is one `arson run --runs 1` (seed = run number) of planned-fee (150 PSO iterations,
# P_TP 0.75) on a 20x20 grid, a fraction of a second of wall time; odd runs restart lost UAVs after 60 s of
# simulation time, even runs do not. A killer sends SIGKILL to a random live agent of the run every
# 5-40 ms of wall time, K times (K uniform in 1..8, drawn per run), or until the run ends. Every
# fourth run (P_TP 0.6 there) kills all 8 once they are up (every 5-20 ms, no restarts): no UAV is
# left, and unless the fire was found first the run must end censored. (The pauses were 20-150 ms
# and 20-60 ms while a run took about a second; runs got shorter and the pauses with them.)
#
# Environment: CHAOS_RUNS (R, default 50), ARSON_BIN, ARSON_AGENT_BIN (default: the release build,
# built if missing), CHAOS_NAME (experiment name, default chaos<pid>), CHAOS_TIMEOUT_S (a run
# longer than this counts as a hang, default 120), CHAOS_LOGS (a folder that keeps the log of every
# run that hung, default none).
#
# Prints one line per run, then the totals:
#   runs=R, found=F, censored=C, kills=K, restarts=S, hangs=H, leftovers=L
set -euo pipefail
cd "$(dirname "$0")/.."

runs=${CHAOS_RUNS:-50}
name=${CHAOS_NAME:-chaos$$}
timeout_s=${CHAOS_TIMEOUT_S:-120}
source scripts/common.sh
find_arson_and_agent

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

leftovers_of() {
    local n=0
    n=$(( $(find /dev/shm -maxdepth 1 -name "${name}.*" ! -name '*global_mgmt' 2>/dev/null | wc -l) ))
    if [[ -d /dev/shm/arson/$name ]]; then
        n=$(( n + $(find "/dev/shm/arson/$name" -type f | wc -l) ))
    fi
    echo "$n"
}

found=0 censored=0 kills=0 restarts=0 hangs=0 leftovers=0
for ((i = 1; i <= runs; i++)); do
    restart=()
    if (( i % 2 == 1 )); then restart=(--restart-after 60s); fi
    # The kill-all runs search longer (a poorer sensor), so that the killer gets there first.
    ptp=0.75
    if (( i % 4 == 0 )); then ptp=0.6; fi
    "$ARSON_BIN" run --agents 8 --runs 1 --seed "$i" --grid 20x20 --policy planned-fee --pso-iterations 150 --ptp "$ptp" \
        --json --ipc-name "$name" "${restart[@]}" >"$out/run.json" 2>"$out/run.err" &
    pid=$!
    start=$SECONDS
    run_kills=0
    budget=$(( 1 + RANDOM % 8 ))
    if (( i % 4 == 0 )); then budget=8; fi
    hung=0
    if (( i % 4 == 0 )); then
        # Past the start-up (an agent killed then is only started again): all 8 up, and a moment.
        while kill -0 "$pid" 2>/dev/null && (( $(pgrep -c -P "$pid" || true) < 8 )) \
            && (( SECONDS - start <= timeout_s )); do
            sleep 0.01
        done
        sleep 0.05
    fi
    while kill -0 "$pid" 2>/dev/null; do
        if (( i % 4 == 0 )); then pause_ms=$(( 5 + RANDOM % 15 )); else pause_ms=$(( 5 + RANDOM % 35 )); fi
        sleep "0.$(printf '%03d' "$pause_ms")"
        mapfile -t agents < <(pgrep -P "$pid" || true)
        if (( ${#agents[@]} > 0 && run_kills < budget )); then
            victim=${agents[RANDOM % ${#agents[@]}]}
            if kill -9 "$victim" 2>/dev/null; then run_kills=$(( run_kills + 1 )); fi
        fi
        if (( SECONDS - start > timeout_s )); then
            hung=1
            pkill -9 -P "$pid" 2>/dev/null || true
            kill -9 "$pid" 2>/dev/null || true
            break
        fi
    done
    status=0
    wait "$pid" || status=$?
    kills=$(( kills + run_kills ))
    result="hang"
    if (( hung )); then
        hangs=$(( hangs + 1 ))
        if [[ -n "${CHAOS_LOGS:-}" ]]; then
            mkdir -p "$CHAOS_LOGS"
            cp "$out/run.err" "$CHAOS_LOGS/run-$i.err"
        fi
    elif (( status != 0 )); then
        echo "run $i: arson failed (exit $status):" >&2
        cat "$out/run.err" >&2
        exit 1
    else
        read -r f c s l < <(python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))["runs"][0]
print(int(r["found"]), int(r["censored"]), len(r["restarted"]), len(r["lost"]))' "$out/run.json")
        found=$(( found + f ))
        censored=$(( censored + c ))
        restarts=$(( restarts + s ))
        if (( f )); then result="found"; else result="censored"; fi
        result="$result, lost $l, restarted $s"
    fi
    left=$(leftovers_of)
    leftovers=$(( leftovers + left ))
    echo "run $i: $result, kills $run_kills, leftovers $left, $(( SECONDS - start )) s"
done
echo "runs=$runs, found=$found, censored=$censored, kills=$kills, restarts=$restarts, hangs=$hangs, leftovers=$leftovers"
