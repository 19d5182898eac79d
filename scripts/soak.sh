#!/usr/bin/env bash
# Soak: one long experiment of M = 16 UAVs under the multi-process engine (iceoryx2) while a
# random agent is killed with SIGKILL every 5 s of wall time, each lost UAV started again 30 s of
# simulation time later. It checks what a long life of the tool must keep true:
#
# - no evidence lost: the orchestrator checks every decision's belief digest against the samples
#   it knows the UAV holds, and a mismatch ends the experiment with an error; so the experiment
#   must end only by the Ctrl-C (SIGINT) this script sends at the end, with every finished run
#   written (`stopped` says interrupted);
# - memory flat: the resident memory (VmRSS) of the orchestrator and of every agent is sampled
#   every 5 s; the median of the last fifth of the samples must stay within 20 % (plus 2 MB) of
#   the median of the second fifth (the first fifth is the warm-up), for the largest agent of
#   each sample, and for the orchestrator, which may grow by what it keeps of the finished runs
#   for the results besides (at most 4 KB a run);
# - nothing left: after the end, no file of the experiment in /dev/shm and no journal folder.
#
# Environment: SOAK_SECONDS (default 3600), SOAK_AGENTS (default 16), SOAK_KILL_EVERY_S (default
# 5), SOAK_NAME (experiment name, default soak<pid>), SOAK_OUT (a folder that keeps the JSON, the
# log and the memory samples, default a temporary one), ARSON_BIN and ARSON_AGENT_BIN (default:
# the release build, built if missing).
#
# Prints a line per minute, then the totals:
#   seconds=S, runs=R, kills=K, lost=L, restarted=B, orchestrator_rss_kb=A->B,
#   agent_rss_kb=C->D, leftovers=N, verdict=ok|FAILED (...)
# and exits 1 when a check fails.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${SOAK_SECONDS:-3600}
agents=${SOAK_AGENTS:-16}
every=${SOAK_KILL_EVERY_S:-5}
name=${SOAK_NAME:-soak$$}
source scripts/common.sh
find_arson_and_agent
if [[ -n "${SOAK_OUT:-}" ]]; then
    out=$SOAK_OUT
    mkdir -p "$out"
else
    out=$(mktemp -d)
    trap 'rm -rf "$out"' EXIT
fi

rss_of() { awk '/^VmRSS:/ { print $2 }' "/proc/$1/status" 2>/dev/null || true; }

leftovers_of() {
    local n=0
    n=$(( $(find /dev/shm -maxdepth 1 -name "${name}.*" ! -name '*global_mgmt' 2>/dev/null | wc -l) ))
    if [[ -d /dev/shm/arson/$name ]]; then
        n=$(( n + $(find "/dev/shm/arson/$name" -type f | wc -l) ))
    fi
    if [[ -d /dev/shm/arson-journals/$name ]]; then n=$(( n + 1 )); fi
    echo "$n"
}

# Runs enough for any soak (each a few hundred milliseconds); the Ctrl-C ends the experiment.
"$ARSON_BIN" run --agents "$agents" --grid 20x20 --policy greedy-fee --runs 10000000 --seed 1 \
    --restart-after 30s --json --ipc-name "$name" >"$out/soak.json" 2>"$out/soak.err" &
pid=$!
echo "t_s,orchestrator_kb,agent_max_kb,agents" >"$out/rss.csv"
start=$SECONDS
kills=0
next_kill=$(( start + every ))
next_line=$(( start + 60 ))
while kill -0 "$pid" 2>/dev/null && (( SECONDS - start < seconds )); do
    sleep 1
    now=$SECONDS
    if (( now >= next_kill )); then
        next_kill=$(( now + every ))
        mapfile -t children < <(pgrep -P "$pid" || true)
        orch=$(rss_of "$pid")
        max=0
        for c in "${children[@]}"; do
            r=$(rss_of "$c")
            if [[ -n "$r" ]] && (( r > max )); then max=$r; fi
        done
        echo "$(( now - start )),${orch:-0},$max,${#children[@]}" >>"$out/rss.csv"
        if (( ${#children[@]} > 0 )); then
            victim=${children[RANDOM % ${#children[@]}]}
            if kill -9 "$victim" 2>/dev/null; then kills=$(( kills + 1 )); fi
        fi
    fi
    if (( now >= next_line )); then
        next_line=$(( now + 60 ))
        echo "$(( now - start )) s: kills $kills, orchestrator $(rss_of "$pid") KB"
    fi
done
status=0
if kill -0 "$pid" 2>/dev/null; then
    kill -INT "$pid"
    for ((i = 0; i < 600; i++)); do
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
    done
    if kill -0 "$pid" 2>/dev/null; then
        pkill -9 -P "$pid" 2>/dev/null || true
        kill -9 "$pid" 2>/dev/null || true
        echo "the orchestrator did not end within 60 s of its Ctrl-C" >&2
        status=99
    fi
fi
wait "$pid" || status=$?
left=$(leftovers_of)

python3 - "$out/soak.json" "$out/rss.csv" "$status" "$kills" "$left" "$(( SECONDS - start ))" <<'EOF'
import csv, json, statistics, sys

path, rss_path, status, kills, left, seconds = sys.argv[1:7]
why = []
if status != "130":
    why.append(f"exit {status}, not 130 (Ctrl-C): see the log")
try:
    v = json.load(open(path))
except Exception as e:
    v = {"runs": []}
    why.append(f"no results ({e})")
runs = v.get("runs", [])
stopped = v.get("stopped") or {}
if not stopped.get("interrupted"):
    why.append(f"the experiment did not end by the Ctrl-C: {stopped}")
lost = sum(len(r["lost"]) for r in runs)
restarted = sum(len(r["restarted"]) for r in runs)
rows = list(csv.DictReader(open(rss_path)))


def drift(col):
    values = [int(r[col]) for r in rows if int(r[col]) > 0]
    if len(values) < 10:
        return None, None
    fifth = len(values) // 5
    early = statistics.median(values[fifth : 2 * fifth])
    late = statistics.median(values[-fifth:])
    return early, late


orch = drift("orchestrator_kb")
agent = drift("agent_max_kb")
# The orchestrator keeps every finished run's record for the results (some hundred bytes a run
# of 16 UAVs): its growth may be that, at most 4 KB a run, and no more.
for label, (early, late), kept_kb in (
    ("orchestrator", orch, 4 * len(runs)),
    ("agent", agent, 0),
):
    if early is None:
        why.append(f"too few memory samples for the {label}")
    elif late > early * 1.2 + 2048 + kept_kb:
        why.append(f"{label} memory grew: {early:.0f} KB -> {late:.0f} KB")
if int(left) != 0:
    why.append(f"{left} files or folders of the experiment left")
if len(runs) == 0:
    why.append("no run finished")
verdict = "ok" if not why else "FAILED (" + "; ".join(why) + ")"
fmt = lambda d: "-" if d[0] is None else f"{d[0]:.0f}->{d[1]:.0f}"
print(
    f"seconds={seconds}, runs={len(runs)}, kills={kills}, lost={lost}, restarted={restarted}, "
    f"orchestrator_rss_kb={fmt(orch)}, agent_rss_kb={fmt(agent)}, leftovers={left}, "
    f"verdict={verdict}"
)
sys.exit(0 if not why else 1)
EOF
