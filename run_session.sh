#!/usr/bin/env bash
# One simulated PI2-AAN training session on the default configuration,
# every node its own process, recorded to an MCAP bag and analysed.
#
#   ./run_session.sh [--profile short|paper] [--seed N] [--plant sim|driver|osl]
#                    [--mode lockstep|realtime] [--out DIR] [--config DIR]
#                    [--rt-priority N]   (SCHED_FIFO N for the control path; 0 = off)
#                    [--view]            (serve the live session view in a browser; prints its URL)
#
# Nodes start with `ros2 run <pkg> <exe>` where a `ros2` command exists (a full ROS 2
# install after `colcon build` and sourcing), else as the console scripts of .venv.
# Every process started here is stopped on exit, on failure of any node and on Ctrl-C.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }
for a in "$@"; do case "$a" in -h|--help) usage; exit 0 ;; esac; done

"$root/scripts/setup_venv.sh"
venv_bin="$root/.venv/bin"
export PATH="$venv_bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 100 + $$ % 100 ))}"  # keep a session off other graphs
[ "$ROS_DOMAIN_ID" -le 232 ] || export ROS_DOMAIN_ID=$(( ROS_DOMAIN_ID % 200 ))
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export HOME="${HOME:-$root}"
# The options checked against the nodes' Config classes, the session's folders made, the overlay
# parameter file written ($logs/session_overrides.yaml: the session's values, given after each
# node's own file) and every node's parameter files checked before any process starts
# (training_session.session_script). It sets profile seed plant mode out logs cfg rt view overlay.
settings="$("$venv_bin/python" -m training_session.session_script prepare --root "$root" "$@")" || exit $?
eval "$settings"
export ROS_LOG_DIR="$logs/ros"

pids=() names=()
missing=()
have_exe() { [ -x "$venv_bin/$2" ] || { command -v ros2 >/dev/null 2>&1 && ros2 pkg executables "$1" 2>/dev/null | grep -qw "$2"; }; }
# start_node PKG EXE PARAMS_FILE [rt]: one process, its config file then the overlay, output to
# $logs/EXE.log; with "rt" and --rt-priority N the node runs under SCHED_FIFO N (gait_common.node_runtime
# reads PI2AAN_RT_PRIORITY before rclpy.init, and refuses with exit 2 where that is not allowed).
start_node() {
    local pkg=$1 exe=$2 params=$3 prio=0
    [ "${4:-}" = rt ] && prio=$rt
    if ! have_exe "$pkg" "$exe"; then missing+=("$pkg/$exe"); return 0; fi
    local args=(--ros-args --params-file "$params" --params-file "$overlay")
    # the session manager's progress (a line per bout; a live status on a terminal) to our stdout
    [ "$exe" = session_manager ] && export PI2AAN_PROGRESS="/proc/$$/fd/1"
    if command -v ros2 >/dev/null 2>&1; then
        PI2AAN_RT_PRIORITY=$prio ros2 run "$pkg" "$exe" "${args[@]}" >"$logs/$exe.log" 2>&1 &
    else
        PI2AAN_RT_PRIORITY=$prio "$venv_bin/$exe" "${args[@]}" >"$logs/$exe.log" 2>&1 &
    fi
    pids+=($!) names+=("$exe")
    echo "run_session: started $pkg/$exe (pid $!)"
}
# Stop the plant, the controllers and the session manager at once (each takes ~1 s to end on a
# loaded machine; stopped early, the manager marks the session partial on /session/state), the
# recorder last so that it has written everything the others published, that mark included.
stop_group() {  # stop_group NAME...: SIGINT to those nodes at once, wait up to 10 s for them to end
    local i n sent=()
    for i in "${!pids[@]}"; do
        for n in "$@"; do [ "${names[$i]}" = "$n" ] && { kill -INT "${pids[$i]}" 2>/dev/null || true; sent+=("${pids[$i]}"); }; done
    done
    for _ in $(seq 200); do
        local up=0
        for i in "${sent[@]}"; do kill -0 "$i" 2>/dev/null && up=1; done
        [ $up = 0 ] && break
        sleep 0.05
    done
}
stop_all() {
    local i
    stop_group orthosis_sim_node board_emulator orthosis_driver osl_driver phase_estimator impedance_controller pi2aan_learner \
        session_manager session_view
    stop_group session_recorder  # it drains its queue first
    for i in "${!pids[@]}"; do kill -KILL "${pids[$i]}" 2>/dev/null || true; done
}
trap 'stop_all' EXIT
interrupted() {
    echo "run_session: interrupted ($1), stopping every node; the session is partial (bag: $out)" >&2
    exit "$2"
}
trap 'interrupted SIGINT 130' INT
trap 'interrupted SIGTERM 143' TERM

# The session manager appends its progress to our stdout (PI2AAN_PROGRESS, start_node): where that is a
# file, write to it in append mode too, or our lines would overwrite its lines.
[ -f "/proc/$$/fd/1" ] && exec >>"/proc/$$/fd/1"
if [ "$plant" = sim ]; then
    start_node orthosis_sim orthosis_sim_node "$cfg/orthosis_sim.yaml" rt
elif [ "$plant" = osl ]; then
    start_node osl_orthosis_driver osl_driver "$cfg/osl_driver.yaml" rt
else
    start_node safe_orthosis_driver board_emulator "$cfg/driver.yaml" rt
    start_node safe_orthosis_driver orthosis_driver "$cfg/driver.yaml" rt
fi
start_node gait_phase phase_estimator "$cfg/gait_phase.yaml" rt
start_node pi2aan_controller impedance_controller "$cfg/pi2aan.yaml" rt
start_node pi2aan_controller pi2aan_learner "$cfg/pi2aan.yaml"
start_node session_bag session_recorder "$cfg/session.yaml"
start_node training_session session_manager "$cfg/session.yaml"
[ $view = 1 ] && start_node session_view session_view "$cfg/view.yaml"  # prints its URL (docs/session_view.md)

if [ ${#missing[@]} -gt 0 ]; then
    echo "run_session: no such executable (not installed): ${missing[*]}"
fi
manager_running=0
for n in "${names[@]}"; do [ "$n" = session_manager ] && manager_running=1; done
if [ $manager_running = 0 ]; then
    echo "run_session: without session_manager there is no session to run; nothing was recorded."
    echo "run_session: install the executables listed above (scripts/setup_venv.sh) and run again."
    exit 0
fi

# Wait for the first process to end: session_manager ending with 0 is the end of the session;
# anything else ending is a failure that stops the rest.
status=0
while :; do
    set +e; wait -n -p done_pid "${pids[@]}"; rc=$?; set -e
    for i in "${!pids[@]}"; do [ "${pids[$i]}" = "$done_pid" ] && who="${names[$i]}"; done
    if [ "$who" = session_view ]; then  # the view is no part of the session: it ends, the session goes on
        echo "run_session: session_view exited with status $rc; the session goes on (log: $logs/session_view.log)"
        for i in "${!pids[@]}"; do [ "${pids[$i]}" = "$done_pid" ] && unset "pids[$i]" "names[$i]"; done
        continue
    fi
    if [ "$who" = session_manager ] && [ $rc -eq 0 ]; then
        echo "run_session: session finished"
        break
    fi
    echo "run_session: node '$who' exited with status $rc; stopping the others (log: $logs/$who.log)" >&2
    tail -n 5 "$logs/$who.log" >&2 || true
    status=1
    break
done
stop_all
trap - EXIT

# A session that did not run its whole protocol is partial: still analysed (the analysis names the
# missing bouts and exits 1), and the script exits 1 (docs/reliability.md).
exec "$venv_bin/python" -m training_session.session_script analyze "$out" "$status"
