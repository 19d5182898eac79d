# Sourced by the experiment scripts: their options, and the arson binary they run.
#
# Options (each script says which it takes and where its output goes by default):
#   --out DIR         write everything into DIR (created) and nothing into the checkout, so a
#                     read-only checkout works; without it the script refreshes the checkout's
#                     results/ and experiments/results/ as the docs show them
#   --transport T     ipc or inproc (the same numbers; inproc is fastest)
#   --runs N          every sweep's runs per cell set to N: a quick smoke run, not the figures
#   --built-sqrt-n K  (coverage-figures.sh) the built maps up to sqrt(N) = K
# Environment: ARSON_BIN, the arson to run (default: this checkout's release build, built first
# with `cargo build --release`, which the script says; give ARSON_BIN, e.g. ARSON_BIN=$(command -v
# arson) for the one on the path, when the checkout's target/ cannot be written).
#
# After `parse_options "$@"`: $checkout (the repository, absolute), $out (the --out folder,
# absolute, or empty), $transport, $runs_args (an array: --runs N or nothing), $extra_args (an
# array of the options a script passes on); after `find_arson`: $arson (the binary, absolute).

checkout=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=""
transport=inproc
runs_args=()
extra_args=()

usage_error() {
    echo "$(basename "$0"): $1" >&2
    echo "options: --out DIR, --transport ipc|inproc, --runs N$2 (see scripts/common.sh)" >&2
    exit 2
}

# parse_options ALLOWED_EXTRA "$@": ALLOWED_EXTRA lists the script's own options (e.g.
# "--built-sqrt-n"), each taking one value, passed on in $extra_args.
parse_options() {
    local allowed=$1
    shift
    while (( $# > 0 )); do
        case "$1" in
            --out | --transport | --runs)
                (( $# >= 2 )) || usage_error "$1 needs a value" "${allowed:+, $allowed}"
                case "$1" in
                    --out) out=$(realpath -m -- "$2") ;;
                    --transport)
                        [[ $2 == ipc || $2 == inproc ]] ||
                            usage_error "--transport $2: ipc or inproc" "${allowed:+, $allowed}"
                        transport=$2 ;;
                    --runs)
                        [[ $2 =~ ^[1-9][0-9]*$ ]] ||
                            usage_error "--runs $2: a whole number >= 1" "${allowed:+, $allowed}"
                        runs_args=(--runs "$2") ;;
                esac
                shift 2 ;;
            -h | --help)
                sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'
                exit 0 ;;
            *)
                if [[ -n $allowed && " $allowed " == *" $1 "* ]] && (( $# >= 2 )); then
                    extra_args+=("$1" "$2")
                    shift 2
                else
                    usage_error "unknown option $1" "${allowed:+, $allowed}"
                fi ;;
        esac
    done
}

# find_arson_and_agent: for the scripts that start agent processes (chaos.sh, soak.sh): keeps
# $ARSON_BIN and $ARSON_AGENT_BIN when ARSON_BIN is given, else sets both to the checkout's
# release build (built if missing); exports ARSON_AGENT_BIN, which arson starts its agents from.
find_arson_and_agent() {
    if [[ -z "${ARSON_BIN:-}" ]]; then
        if [[ ! -x $checkout/target/release/arson || ! -x $checkout/target/release/arson-agent ]]; then
            echo "$(basename "$0"): building this checkout's arson and arson-agent (cargo build --release; set ARSON_BIN to run another)" >&2
            (cd "$checkout" && cargo build --release --quiet --bins)
        fi
        ARSON_BIN=$checkout/target/release/arson
        ARSON_AGENT_BIN=${ARSON_AGENT_BIN:-$checkout/target/release/arson-agent}
    fi
    export ARSON_AGENT_BIN
}

# find_arson: sets $arson to $ARSON_BIN, or to the checkout's release build, built first.
find_arson() {
    if [[ -n ${ARSON_BIN:-} ]]; then
        arson=$(realpath -- "$ARSON_BIN")
    else
        echo "$(basename "$0"): building this checkout's arson (cargo build --release; set ARSON_BIN to run another, e.g. ARSON_BIN=\$(command -v arson))" >&2
        (cd "$checkout" && cargo build --release --bins --quiet)
        arson=$checkout/target/release/arson
    fi
    [[ -x $arson ]] || usage_error "ARSON_BIN=$arson is not an executable" ""
}
