#!/usr/bin/env bash
# Run every bench/*.py and print one table: figure | value | limit or alternative (measured in
# the same run) | ratio. Each script prints its own rows as "figure | value | limit | ratio";
# lines without three " | " separators are the scripts' commentary and go to bench/last_run.log.
#   bench/run_all.sh [--quick]      (--quick: shorter runs, for a smoke check)
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup_venv.sh"
py="$root/.venv/bin/python"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 150 + $$ % 50 ))}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(mktemp -d)}"
quick=0; [ "${1:-}" = "--quick" ] && quick=1
log="$root/bench/last_run.log"
: > "$log"
echo "# bench/run_all.sh on $(hostname) ($(nproc) cores, $(uname -m)), $(date -u '+%Y-%m-%d %H:%M UTC'), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "figure | value | limit / alternative | ratio | goal | met"
echo "---|---|---|---|---|---"
status_file=$(mktemp)
echo 0 > "$status_file"
rows() {
for script in "$root"/bench/bench_*.py; do
    name=$(basename "$script")
    args=()
    if [ $quick = 1 ] && [ "$name" = bench_graph.py ]; then args=(--seconds 5 --lockstep-seconds 5); fi
    if [ $quick = 1 ] && [ "$name" = bench_view.py ]; then args=(--seconds 5 --rounds 2); fi
    out=$("$py" "$script" "${args[@]}" 2>>"$log")
    rc=$?
    echo "## $name (exit $rc)" >> "$log"
    echo "$out" >> "$log"
    echo "$out" | awk -F' [|] ' -v s="$name" 'NF >= 4 { printf "%s | %s | %s | %s\n", $1, $2, $3, $4 }'
    [ $rc -eq 0 ] || { echo "$name | FAILED (exit $rc, see bench/last_run.log) | | "; echo 1 > "$status_file"; }
    if [ "$name" = bench_graph.py ] && chrt -f 1 true 2>/dev/null; then
        # the same with the control path (and the bare chain) under SCHED_FIFO: --rt-priority of run_session.sh
        out=$("$py" "$script" "${args[@]}" --rt-priority 20 2>>"$log")
        rc=$?
        echo "## $name --rt-priority 20 (exit $rc)" >> "$log"
        echo "$out" >> "$log"
        echo "$out" | awk -F' [|] ' 'NF >= 4 && $1 !~ /^CPU/ { printf "%s | %s | %s | %s\n", $1, $2, $3, $4 }'
        [ $rc -eq 0 ] || { echo "$name --rt-priority 20 | FAILED (exit $rc, see bench/last_run.log) | | "; echo 1 > "$status_file"; }
    fi
done
}
# the goal of each figure and whether this run meets it: bench/goals.py
rows | "$py" "$root/bench/goals.py" || echo 1 > "$status_file"  # pipefail: a failing table or bench
status=$(cat "$status_file")
rm -f "$status_file"
exit "$status"
