#!/usr/bin/env bash
# ARSOn's test command: installs what the tests need and this machine lacks, builds the binaries
# the tests start once, runs the whole suite with cargo-nextest, and prints the ten slowest tests.
#
#   scripts/test.sh                      # everything (as root: tests/netns.rs makes namespaces)
#   scripts/test.sh -E 'binary(zenoh)'   # arguments go to `cargo nextest run` (a filter, say)
#   scripts/test.sh --no-install         # install nothing; say what is missing and stop (exit 2)
#
# What it may install, each only when missing (docs/TESTING.md says which tests need what):
#   Debian's chromium        tests/replay.rs opens the replay page in a real headless browser
#   Debian's iproute2        tests/netns.rs makes hosts in network namespaces (`ip netns`, root)
#   Debian's slurmctld, slurmd, slurm-client, munge
#                            tests/slurm.rs starts a one-node Slurm of its own (root)
#   Debian's python3-venv    the virtual environment below
#   PyPI into target/py      tests/field.rs checks missions with pymavlink, shapely and geojson;
#                            python/tests needs pytest, numpy, pandas, Gymnasium, PettingZoo
#                            and maturin (ARSOn's own package is built into it: pip install ./python)
#   cargo-nextest (crates.io) the test runner
set -euo pipefail
cd "$(dirname "$0")/.."

install=yes
nextest_args=()
for arg in "$@"; do
    case "$arg" in
        --no-install) install=no ;;
        -h | --help)
            sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'
            exit 0
            ;;
        *) nextest_args+=("$arg") ;;
    esac
done

say() { printf '== %s\n' "$*"; }

# Each step says how long it took (what is slow, besides the tests' own table at the end).
step_start=$SECONDS
step_name=
step() {
    if [ -n "$step_name" ]; then
        say "$step_name: $((SECONDS - step_start)) s"
    fi
    step_name=$1
    step_start=$SECONDS
    [ -n "$step_name" ] && say "$step_name"
    return 0
}
step "what the tests need"

# --- what the tests need beyond Rust -------------------------------------------------------------
debs=()
why=()
sudo=()
if [ -z "${ARSON_CHROMIUM:-}" ] && ! command -v chromium >/dev/null 2>&1; then
    debs+=(chromium)
    why+=("chromium: tests/replay.rs opens the replay page in headless Chromium")
fi
if ! command -v ip >/dev/null 2>&1; then
    debs+=(iproute2)
    why+=("iproute2: tests/netns.rs makes network namespaces with ip")
fi
slurm_missing=()
for program in slurmctld slurmd sbatch munged; do
    command -v "$program" >/dev/null 2>&1 || slurm_missing+=("$program")
done
if [ ${#slurm_missing[@]} -gt 0 ]; then
    debs+=(slurmctld slurmd slurm-client munge)
    why+=("slurmctld, slurmd, slurm-client, munge: tests/slurm.rs runs a sweep on a one-node Slurm of its own (missing: ${slurm_missing[*]})")
fi
if [ -z "${ARSON_TEST_PYTHON:-}" ]; then
    if ! command -v python3 >/dev/null 2>&1; then
        debs+=(python3 python3-venv)
        why+=("python3, python3-venv: the Python of tests/field.rs's outside parsers")
    elif ! python3 -m venv --help >/dev/null 2>&1; then
        debs+=(python3-venv)
        why+=("python3-venv: a virtual environment for tests/field.rs's outside parsers")
    fi
fi

if [ ${#debs[@]} -gt 0 ]; then
    say "missing Debian packages: ${debs[*]}"
    printf '   %s\n' "${why[@]}"
    if [ "$install" = no ]; then
        echo "scripts/test.sh: not installing (--no-install); install them, or run without it as root" >&2
        exit 2
    fi
    if [ "$(id -u)" -ne 0 ]; then
        if command -v sudo >/dev/null 2>&1; then
            sudo=(sudo)
        else
            echo "scripts/test.sh: installing ${debs[*]} needs root (or sudo); run as root, or install them" >&2
            exit 2
        fi
    fi
fi

if ! cargo nextest --version >/dev/null 2>&1; then
    say "missing cargo-nextest, the test runner"
    if [ "$install" = no ]; then
        echo "scripts/test.sh: not installing (--no-install): cargo install cargo-nextest --locked" >&2
        exit 2
    fi
    step "installing cargo-nextest from crates.io (cargo install cargo-nextest --locked)"
    cargo install cargo-nextest --locked --quiet
fi

# The Debian packages and the PyPI environment are installed while cargo builds (the build does
# not need them; the downloads wait on the network, the build on the CPU): their output goes to
# target/test-setup.log, printed when the build is done. A failed set-up stops the run before
# the tests.
setup_log=target/test-setup.log
mkdir -p target
setup() {
    local began=$SECONDS
    if [ ${#debs[@]} -gt 0 ]; then
        echo "== installing with apt-get: ${debs[*]}"
        "${sudo[@]}" apt-get update -qq
        DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${debs[@]}" >/dev/null
    fi
    if [ -z "${ARSON_TEST_PYTHON:-}" ]; then
        echo "== scripts/python-env.sh (target/py)"
        scripts/python-env.sh
    fi
    echo "== set-up: $((SECONDS - began)) s of its own"
}
setup_start=$SECONDS
setup >"$setup_log" 2>&1 &
setup_pid=$!
# Never left running: a build that fails (or Ctrl-C) ends the set-up and what it started too.
kill_tree() {
    local child
    for child in $(pgrep -P "$1" 2>/dev/null); do kill_tree "$child"; done
    kill "$1" 2>/dev/null || true
}
trap 'kill_tree "$setup_pid"' EXIT
step ""
say "set-up (apt-get: ${debs[*]:-nothing}; the PyPI environment) runs beside the build: $setup_log"
if [ "$(id -u)" -ne 0 ]; then
    say "not root: tests/netns.rs will fail (network namespaces need root)"
fi

# --- the binaries the tests start, built once for every test binary ------------------------------
step "cargo build --workspace --bins --tests (the binaries the tests start, and the tests)"
cargo build --workspace --bins --tests --locked

setup_status=0
wait "$setup_pid" || setup_status=$?
trap - EXIT
cat "$setup_log"
say "set-up and build both done $((SECONDS - setup_start)) s after the set-up started"
if [ "$setup_status" -ne 0 ]; then
    echo "scripts/test.sh: the set-up failed (exit $setup_status; its output is above and in $setup_log)" >&2
    exit "$setup_status"
fi
say "tools: $(cargo nextest --version 2>/dev/null | head -1); $(ip -V 2>/dev/null || echo 'no ip'); $("${ARSON_CHROMIUM:-chromium}" --version 2>/dev/null || echo 'no chromium')"

# --- the suite -----------------------------------------------------------------------------------
# The profile (.config/nextest.toml) bounds every test, groups the tests that need the whole
# machine and writes target/nextest/default/junit.xml, which the table below is read from.
step "cargo nextest run --workspace"
status=0
cargo nextest run --workspace --locked --no-fail-fast "${nextest_args[@]}" || status=$?

# Doctests: nextest does not run them.
if [ ${#nextest_args[@]} -eq 0 ]; then
    step "cargo test --doc --workspace"
    cargo test --doc --workspace --locked --quiet || status=$?
fi

# The Python package: built from this checkout into the test Python as a user installs it
# (pip install ./python, maturin from the requirements instead of a download), in the dev
# profile, so that it shares the build above; then its tests, with Gymnasium's and
# PettingZoo's own checkers. Skipped when nextest was given arguments.
if [ ${#nextest_args[@]} -eq 0 ]; then
    python="${ARSON_TEST_PYTHON:-$PWD/target/py/bin/python3}"
    step "pip install ./python (the arson package, into $python)"
    # maturin's build hook runs the maturin beside that Python.
    if PATH="$(dirname "$python"):$PATH" MATURIN_PEP517_ARGS="--profile dev --locked" \
        "$python" -m pip install -q \
        --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./python; then
        step "pytest python/tests"
        ARSON_BIN="$PWD/target/debug/arson" "$python" -m pytest -q -p no:cacheprovider \
            --junitxml=target/python-junit.xml python/tests || status=$?
    else
        status=1
    fi
fi
step ""

junit=target/nextest/default/junit.xml
if [ -f "$junit" ]; then
    say "the ten slowest tests"
    python3 - "$junit" <<'PY' || true
import sys, xml.etree.ElementTree as et
cases = [(float(c.get("time", "0")), c.get("classname", ""), c.get("name", ""))
         for c in et.parse(sys.argv[1]).getroot().iter("testcase")]
cases.sort(reverse=True)
total = sum(t for t, _, _ in cases)
print(f"{len(cases)} tests, {total:.0f} s of test time in all")
print(f"{'seconds':>8}  test")
for t, binary, name in cases[:10]:
    print(f"{t:8.1f}  {binary} {name}")
PY
fi
exit "$status"
