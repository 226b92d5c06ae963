#!/usr/bin/env bash
# Repeat the process-level tests K times under N competing busy loops, and say which failed where.
#
# usage: scripts/stress_process_tests.sh [-k K | K] [-n N] [-o DIR] [-- PYTEST_ARGS...]
#   K  repetitions (default 20)          N  busy loops competing for the cores (default 2)
#   DIR  where each repetition's log and JUnit XML go (default: a new /tmp/stress-process-tests.*)
#
# The selection is an explicit list of files, not `-m slow`: the marker misses the node started in
# tests/common/test_node_start_stop.py and the driver's socket tests (in-process threads on real
# loopback UDP, as time-sensitive as the nodes), and it takes in tests/workspace/test_colcon_build.py,
# which runs colcon on a copy of src/ and starts no node and no DDS participant: it is left out of
# the repetition (no DDS or process race there; it costs ~10 s a run and is in ./run_tests.sh).
#
# Every repetition runs whatever happened before it (no -x, no stop on a failure). At the end:
# each repetition's result, every failed test id with the repetition it failed in, and
# "R of K repetitions passed". Exits 1 if any repetition failed.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
K=20
N=2
out=""
extra=()
while [ $# -gt 0 ]; do
    case "$1" in
        -k) K="$2"; shift 2 ;;
        -n) N="$2"; shift 2 ;;
        -o) out="$2"; shift 2 ;;
        -h|--help) sed -n '2,16p' "${BASH_SOURCE[0]}"; exit 0 ;;
        --) shift; extra=("$@"); break ;;
        *)
            if [[ "$1" =~ ^[0-9]+$ ]]; then K="$1"; shift
            else echo "stress_process_tests: unknown argument '$1' (see --help)" >&2; exit 2; fi ;;
    esac
done
[[ "$K" =~ ^[1-9][0-9]*$ ]] || { echo "stress_process_tests: K must be a positive integer, not '$K'" >&2; exit 2; }
[[ "$N" =~ ^[0-9]+$ ]] || { echo "stress_process_tests: N must be a non-negative integer, not '$N'" >&2; exit 2; }

FILES=(
    tests/common/test_node_start_stop.py
    tests/gait_phase/test_phase_estimator_node.py
    tests/graph/
    tests/orthosis_sim/test_sim_node.py
    tests/safe_orthosis_driver/
    tests/device_check/test_kit_processes.py
    tests/osl_orthosis_driver/
    tests/session_bag/test_recorder_node.py
    tests/session_bag/test_player.py
    tests/session_view/test_view_node.py
    tests/session_view/test_view_browser.py
)

"$root/scripts/setup_venv.sh" >/dev/null
# as ./run_tests.sh: without chromium the browser test skips, and a repetition would not be the suite's
"$root/scripts/setup_browser.sh" || true
cd "$root"
py="$root/.venv/bin/python"
[ -n "$out" ] || out="$(mktemp -d /tmp/stress-process-tests.XXXXXX)"
mkdir -p "$out"

busy=()
current=""  # the running pytest
# pytest with rclpy contexts open ignores SIGINT and SIGTERM (rclpy's handlers), and its node
# processes run in sessions of their own: on Ctrl-C freeze it, note its children, kill it, then
# end their process groups, all by pid.
stop_current() {
    [ -n "$current" ] || return 0
    local kids pid
    kill -STOP "$current" 2>/dev/null || true  # frozen, it starts no further node while we look
    kids="$(ps -o pid= --ppid "$current" 2>/dev/null || true)"
    kill -KILL "$current" 2>/dev/null || true
    for pid in $kids; do
        kill -TERM -- "-$pid" 2>/dev/null || kill -TERM "$pid" 2>/dev/null || true
    done
    sleep 2
    for pid in $kids; do
        kill -KILL -- "-$pid" 2>/dev/null || kill -KILL "$pid" 2>/dev/null || true
    done
    current=""
}
cleanup() {
    local pid
    for pid in "${busy[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${busy[@]}"; do
        wait "$pid" 2>/dev/null || true
    done
}
trap cleanup EXIT
trap 'stop_current; interrupted=1; report; exit 130' INT TERM
for _ in $(seq 1 "$N"); do
    python3 -c 'while True: pass' &
    busy+=("$!")
done

# Failed and errored test ids of one repetition, one a line: from pytest's short summary (-rfE:
# "FAILED <nodeid> - ...", "ERROR <nodeid> - ..."), else from the JUnit XML (a run cut short).
failed_ids() {
    local log="$1" xml="$2" ids
    ids="$(grep -E '^(FAILED|ERROR) ' "$log" | sed -E 's/^(FAILED|ERROR) ([^ ]+).*$/\2 (\1)/' || true)"
    if [ -n "$ids" ]; then
        printf '%s\n' "$ids"
        return
    fi
    "$py" - "$xml" <<'PY'
import sys
import xml.etree.ElementTree as ET

try:
    root = ET.parse(sys.argv[1]).getroot()
except (OSError, ET.ParseError) as exc:
    print(f"<no test failed in the report; see the log ({exc.__class__.__name__})>")
    sys.exit(0)
found = False
for case in root.iter("testcase"):
    bad = [c.tag for c in case if c.tag in ("failure", "error")]
    if bad:
        found = True
        module = case.get("classname", "").replace(".", "/")
        print(f"{module}.py::{case.get('name')} ({bad[0].upper()})")
if not found:
    print("<no test failed in the report; see the log>")
PY
}

results=()
failures=()
passed=0
interrupted=0
start_all=$(date +%s)
# The summary; on a signal, of the repetitions completed so far.
report() {
    local wall=$(( $(date +%s) - start_all )) done=${#results[@]}
    echo
    echo "==== results ($N busy loops, wall time ${wall} s) ===="
    [ "$done" -eq 0 ] || printf '%s\n' "${results[@]}"
    [ "$interrupted" -eq 0 ] || echo "(interrupted after $done of $K repetitions)"
    echo "==== failed tests ===="
    if [ "${#failures[@]}" -eq 0 ]; then
        echo "none"
    else
        printf '%s\n' "${failures[@]}"
    fi
    echo "$passed of $K repetitions passed"
}

echo "stress_process_tests: $K repetitions, $N busy loops, logs in $out"
echo "files: ${FILES[*]}"
for r in $(seq 1 "$K"); do
    t0=$(date +%s)
    "$py" -m pytest -p no:cacheprovider -q -rfE --junitxml="$out/rep$r.xml" "${FILES[@]}" "${extra[@]}" \
        >"$out/rep$r.log" 2>&1 &
    current=$!
    set +e
    wait "$current"
    rc=$?
    set -e
    current=""
    dt=$(( $(date +%s) - t0 ))
    summary="$(grep -E '^(=+ )?[0-9]+ (passed|failed|error)' "$out/rep$r.log" | tail -n 1 | sed -E 's/^=+ //; s/ =+$//')"
    if [ "$rc" -eq 0 ]; then
        passed=$((passed + 1))
        line="rep $r: PASS  (${dt} s) $summary"
    else
        line="rep $r: FAIL  (${dt} s, pytest exit $rc) $summary"
        while IFS= read -r id; do
            [ -n "$id" ] && failures+=("rep $r: $id")
        done < <(failed_ids "$out/rep$r.log" "$out/rep$r.xml")
    fi
    results+=("$line")
    echo "$line"
done
report
[ "$passed" -eq "$K" ]
