#!/usr/bin/env bash
# The README's test command while a CPU hog keeps both cores busy (docs/testing.md, "A busy
# machine"): the suite must pass as it does on an idle one. Not part of .ci/run (it takes
# several times as long); run it before a release or after touching anything timed:
#
#     tools/busy_suite.sh [RUNS] [pytest arguments...]     # RUNS (default 3) in a row
#
# Each run gets a fresh `stress-ng --cpu N` (N = the number of cores, via nproc), stopped when
# the run ends (also on Ctrl-C). Prints per run the exit status, the pass/fail summary line
# and the wall time, and exits non-zero if any run failed. Needs stress-ng (Debian:
# apt-get install stress-ng) and the package installed as the README says.
set -uo pipefail
cd "$(dirname "$0")/.."

runs="${1:-3}"
[ $# -gt 0 ] && shift
command -v stress-ng >/dev/null || { echo "busy_suite: stress-ng is missing (apt-get install stress-ng)" >&2; exit 2; }
cores="$(nproc)"
export FRICTIONLAB_REQUIRE_EXTENSION=1 FRICTIONLAB_QUICK=1 MPLBACKEND=Agg

hog=""
stop_hog() { [ -n "$hog" ] && kill "$hog" 2>/dev/null && wait "$hog" 2>/dev/null; hog=""; }
trap 'stop_hog; exit 130' INT TERM

failed=0
for run in $(seq 1 "$runs"); do
    stress-ng --cpu "$cores" --quiet &
    hog=$!
    log="$(mktemp -t frictionlab-busy-suite.XXXXXX)"
    start=$(date +%s)
    pytest -q -p no:cacheprovider "$@" >"$log" 2>&1
    status=$?
    wall=$(( $(date +%s) - start ))
    load="$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo '?')"
    stop_hog
    summary="$(grep -E '(passed|failed|error)' "$log" | tail -1)"
    echo "busy_suite run $run/$runs: exit $status, ${wall} s, load average $load: $summary"
    if [ "$status" -ne 0 ]; then
        failed=1
        grep -E '^(FAILED|ERROR) ' "$log" | sed 's/^/    /'
        echo "    full output: $log"
    else
        rm -f "$log"
    fi
done
exit "$failed"
