#!/usr/bin/env bash
# The attack run: attacks on a running process swarm from outside the tests, each checked
# against the in-process engine. Each prints PASS or FAIL with what it saw; the script exits 1
# if any failed. docs/RELIABILITY.md records its figures.
#
# Usage: scripts/attack.sh [ATTACK ...]   (default: every attack)
# Attacks:
#   kill-storm   300 runs of 4 UAVs, an agent SIGKILLed every 10-60 ms (56 kills), restarts
#                after 1 min: every run ends, and the runs that lost no UAV equal inproc's
#   stopped      one agent SIGSTOPped: it is killed as hung and lost, the experiment finishes
#   concurrent   20 experiments at once under ipc, each equal to its inproc run
#   flood        under Zenoh, a million UDP datagrams sent to the orchestrator's QUIC port for
#                up to 20 s: the runs equal inproc's
#   journal-full the journal folder on a 256 KiB tmpfs (a mount namespace of its own; root):
#                the experiment ends with an error that names the journal, or finishes equal
#                to inproc; never a hang, a panic or a changed result
#   sigterm      SIGTERM and SIGINT to the orchestrator mid-experiment: exit 130 for either (as
#                for Ctrl-C), the finished runs printed with `stopped`, no agent left
# Environment: ARSON_BIN and ARSON_AGENT_BIN (default: this checkout's release build, built first).
set -euo pipefail
source "$(dirname "$0")/common.sh"
find_arson_and_agent
arson=$(realpath -- "$ARSON_BIN")
agent=$(realpath -- "$ARSON_AGENT_BIN")

all=(kill-storm stopped concurrent flood journal-full sigterm)
attacks=("$@")
if (( ${#attacks[@]} == 0 )); then attacks=("${all[@]}"); fi
for a in "${attacks[@]}"; do
    if [[ ! " ${all[*]} " == *" $a "* ]]; then
        echo "attack.sh: no attack $a: allowed: ${all[*]}" >&2
        exit 2
    fi
done

work=$(mktemp -d /tmp/arson-attack.XXXXXX)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
    rm -rf "$work"
}
trap cleanup EXIT
prefix="atk$$"
# Every experiment of an attack ends within this many seconds, or the attack fails (timeout
# exits 124).
bound=600
failed=0

pass() { echo "PASS $1: $2"; }
fail() { echo "FAIL $1: $2"; failed=1; }

# same_runs A.json B.json [only-without-loss]: whether the runs of two `arson run --json`
# outputs are equal (every field but the wall clock), the second's runs that lost a UAV
# skipped when asked; prints what differs.
same_runs() {
    python3 - "$@" <<'EOF'
import json, sys
a = json.load(open(sys.argv[1]))["runs"]
b = json.load(open(sys.argv[2]))["runs"]
skip_lost = len(sys.argv) > 3
by_run = {r["run"]: r for r in a}
compared = 0
for r in b:
    if skip_lost and (r["lost"] or r["restarted"]):
        continue
    want = by_run.get(r["run"])
    keys = ["search_time_s", "found", "censored", "fires", "samples", "distance_m"]
    if want is None or any(want[k] != r[k] for k in keys):
        print(f"run {r['run']} differs")
        sys.exit(1)
    compared += 1
print(f"{compared} runs equal")
EOF
}

agents_left() {
    pgrep -f "arson-agent.*--experiment $1" | wc -l
}

kill_storm() {
    local name=${prefix}ks out=$work/ks.json ref=$work/ks-ref.json
    timeout "$bound" "$arson" run --transport inproc --agents 4 --runs 300 --seed 9 --json >"$ref"
    timeout "$bound" "$arson" run --agents 4 --runs 300 --seed 9 --restart-after 1min --ipc-name "$name" \
        --agent-bin "$agent" --json >"$out" 2>"$work/ks.err" &
    local run=$! kills=0
    pids+=("$run")
    while kill -0 "$run" 2>/dev/null && (( kills < 56 )); do
        sleep "0.0$(( RANDOM % 50 + 10 ))"
        local victim
        victim=$(pgrep -f "arson-agent.*--experiment $name" | shuf -n 1 || true)
        if [ -n "$victim" ] && kill -9 "$victim" 2>/dev/null; then kills=$((kills + 1)); fi
    done
    local status=0
    timeout 600 tail --pid="$run" -f /dev/null || true
    wait "$run" || status=$?
    local runs lost
    runs=$(python3 -c "import json;print(len(json.load(open('$out'))['runs']))" 2>/dev/null || echo 0)
    lost=$(python3 -c "import json;print(sum(len(r['lost']) for r in json.load(open('$out'))['runs']))" 2>/dev/null || echo 0)
    local same
    if (( status == 0 )) && (( runs == 300 )) && same=$(same_runs "$ref" "$out" skip-lost) \
        && (( $(agents_left "$name") == 0 )); then
        pass kill-storm "$kills kills, 300/300 runs ended, $lost losses; of the runs without a loss, $same to inproc"
    else
        fail kill-storm "exit $status, $runs runs, $(tail -2 "$work/ks.err" | tr '\n' ' ')"
    fi
}

stopped() {
    local name=${prefix}st out=$work/st.json
    timeout "$bound" "$arson" run --agents 4 --runs 40 --seed 3 --ipc-name "$name" --agent-bin "$agent" \
        --ipc-timeout-s 2 --json >"$out" 2>"$work/st.err" &
    local run=$! victim=""
    pids+=("$run")
    for _ in $(seq 100); do
        victim=$(pgrep -f "arson-agent.*--experiment $name.*--uav-id 2" | head -1 || true)
        [ -n "$victim" ] && break
        sleep 0.05
    done
    [ -n "$victim" ] && kill -STOP "$victim"
    local status=0
    wait "$run" || status=$?
    local hung
    hung=$(python3 -c "import json;print(sum(1 for i in json.load(open('$out')).get('incidents',[]) if i['kind']=='hung'))" 2>/dev/null || echo 0)
    if (( status == 0 )) && (( hung >= 1 )); then
        pass stopped "the stopped agent was killed as hung ($hung incident), 40 runs finished"
    else
        fail stopped "exit $status, $hung hung incidents: $(tail -2 "$work/st.err" | tr '\n' ' ')"
    fi
}

concurrent() {
    local i runs=()
    for i in $(seq 20); do
        timeout "$bound" "$arson" run --transport inproc --agents 2 --runs 20 --seed "$i" --json >"$work/c$i-ref.json"
    done
    for i in $(seq 20); do
        timeout "$bound" "$arson" run --agents 2 --runs 20 --seed "$i" --ipc-name "${prefix}c$i" \
            --agent-bin "$agent" --json >"$work/c$i.json" 2>"$work/c$i.err" &
        runs+=($!)
        pids+=($!)
    done
    local bad=0
    for i in $(seq 20); do
        if ! wait "${runs[$((i - 1))]}" || ! same_runs "$work/c$i-ref.json" "$work/c$i.json" >/dev/null; then
            bad=$((bad + 1))
        fi
    done
    if (( bad == 0 )); then
        pass concurrent "20 experiments at once, each equal to its inproc run"
    else
        fail concurrent "$bad of 20 failed or differed"
    fi
}

flood() {
    local out=$work/fl.json ref=$work/fl-ref.json port=$(( 20000 + RANDOM % 20000 ))
    timeout "$bound" "$arson" run --transport inproc --agents 4 --runs 200 --seed 4 --json >"$ref"
    local quiet_start=$SECONDS
    timeout "$bound" "$arson" run --transport zenoh --agents 4 --runs 200 --seed 4 --agent-bin "$agent" \
        --json >/dev/null 2>&1
    local quiet=$((SECONDS - quiet_start))
    local start=$SECONDS
    timeout "$bound" "$arson" run --transport zenoh --listen "quic/127.0.0.1:$port" --agents 4 --runs 200 \
        --seed 4 --agent-bin "$agent" --json >"$out" 2>"$work/fl.err" &
    local run=$!
    pids+=("$run")
    python3 - "$port" "$run" 2>"$work/fl.sent" <<'EOF' &
import os, socket, sys, time
port, run = int(sys.argv[1]), int(sys.argv[2])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
payload = os.urandom(1200)
sent, start = 0, time.time()
while sent < 1_000_000 and time.time() - start < 20:
    try:
        os.kill(run, 0)
    except OSError:
        break
    for _ in range(1000):
        try:
            s.sendto(payload, ("127.0.0.1", port))
        except OSError:
            pass
    sent += 1000
print(sent, file=sys.stderr)
EOF
    local flooder=$!
    pids+=("$flooder")
    local status=0
    wait "$run" || status=$?
    wait "$flooder" 2>/dev/null || true
    local same
    if (( status == 0 )) && same=$(same_runs "$ref" "$out"); then
        pass flood "$same to inproc under $(cat "$work/fl.sent") datagrams ($((SECONDS - start)) s; $quiet s without them)"
    else
        fail flood "exit $status: $(tail -2 "$work/fl.err" | tr '\n' ' ')"
    fi
}

journal_full() {
    if [ "$(id -u)" != 0 ]; then
        echo "SKIP journal-full: needs root (a tmpfs in a mount namespace)"
        return
    fi
    local ref=$work/jf-ref.json
    timeout "$bound" "$arson" run --transport inproc --agents 4 --runs 100 --seed 6 --max-time-h 3 --json >"$ref"
    local status=0
    timeout 300 unshare -m bash -c "
        mkdir -p '$work/jf' && mount -t tmpfs -o size=256k tmpfs '$work/jf' &&
        timeout $bound '$arson' run --agents 4 --runs 100 --seed 6 --max-time-h 3 --ipc-name '${prefix}jf' \
            --agent-bin '$agent' --journal-dir '$work/jf' --json >'$work/jf.json' 2>'$work/jf.err'
    " || status=$?
    if (( status == 124 )); then
        fail journal-full "no end within 300 s"
    elif grep -q "panicked" "$work/jf.err"; then
        fail journal-full "a panic: $(grep -m1 panicked "$work/jf.err")"
    elif (( status == 0 )) && same_runs "$ref" "$work/jf.json" >/dev/null; then
        pass journal-full "finished, the runs of inproc"
    elif (( status == 1 )) && grep -qi "journal" "$work/jf.err" \
        && same_runs "$ref" "$work/jf.json" >/dev/null 2>&1; then
        pass journal-full "exit 1 naming the journal: $(grep -m1 -i journal "$work/jf.err" | cut -c1-160); the runs before it equal inproc's"
    else
        fail journal-full "exit $status: $(tail -2 "$work/jf.err" | tr '\n' ' ')"
    fi
}

sigterm() {
    local sig code=130 name
    for sig in TERM INT; do
        name=${prefix}s$sig
        timeout "$bound" "$arson" run --agents 4 --runs 100000 --seed 2 --ipc-name "$name" --agent-bin "$agent" \
            --json >"$work/s$sig.json" 2>"$work/s$sig.err" &
        local run=$!
        pids+=("$run")
        sleep 3
        kill -s $sig "$run"
        local status=0
        wait "$run" || status=$?
        local stopped_line
        stopped_line=$(python3 -c "import json;d=json.load(open('$work/s$sig.json'));print(len(d['runs']), d['stopped']['interrupted'])" 2>/dev/null || echo "none")
        sleep 0.5
        if (( status == code )) && [[ "$stopped_line" == *True ]] && (( $(agents_left "$name") == 0 )); then
            pass sigterm "SIG$sig: exit $code, $stopped_line (runs, interrupted), no agent left"
        else
            fail sigterm "SIG$sig: exit $status, $stopped_line, $(agents_left "$name") agents left"
        fi
    done
}

for a in "${attacks[@]}"; do
    case $a in
        kill-storm) kill_storm ;;
        stopped) stopped ;;
        concurrent) concurrent ;;
        flood) flood ;;
        journal-full) journal_full ;;
        sigterm) sigterm ;;
    esac
done
exit "$failed"
