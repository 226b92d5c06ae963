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
profile=short seed=1 plant=sim mode=lockstep out="" cfg="$root/config" rt=0 view=0
usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }
# need OPTION "${2-}" EXPECTED: an option's value, else one line and exit 2 (not "$2: unbound variable")
need() { if [ -z "$2" ] || [[ "$2" == --* ]]; then echo "run_session: $1: missing value; expected $3" >&2; exit 2; fi; }
out_given=0
while [ $# -gt 0 ]; do
    case "$1" in
        --profile) need "$1" "${2-}" "short or paper"; profile="$2"; shift 2 ;;
        --seed) need "$1" "${2-}" "an integer in 0..2147483647"; seed="$2"; shift 2 ;;
        --plant) need "$1" "${2-}" "sim, driver or osl"; plant="$2"; shift 2 ;;
        --mode) need "$1" "${2-}" "lockstep or realtime"; mode="$2"; shift 2 ;;
        --rt-priority) need "$1" "${2-}" "0 (off) or a SCHED_FIFO priority 1..98"; rt="$2"; shift 2 ;;
        --out) need "$1" "${2-}" "the bag directory of a new session"; out="$2"; out_given=1; shift 2 ;;
        --config) need "$1" "${2-}" "a folder of parameter files"
            cfg="$(cd "$2" 2>/dev/null && pwd)" || { echo "run_session: --config: no folder '$2'" >&2; exit 2; }; shift 2 ;;
        --view) view=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) echo "run_session: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    esac
done
case "$profile" in short|paper) ;; *) echo "run_session: --profile must be short or paper, not '$profile'" >&2; exit 2 ;; esac
case "$plant" in sim|driver|osl) ;; *) echo "run_session: --plant must be sim, driver or osl, not '$plant'" >&2; exit 2 ;; esac
case "$mode" in lockstep|realtime) ;; *) echo "run_session: --mode must be lockstep or realtime, not '$mode'" >&2; exit 2 ;; esac
{ [[ "$rt" =~ ^[0-9]{1,3}$ ]] && [ $((10#$rt)) -le 98 ]; } || { echo "run_session: --rt-priority must be 0 (off) or a SCHED_FIFO priority 1..98, not '$rt'" >&2; exit 2; }
rt=$((10#$rt))  # "007" -> 7, as the nodes read it
# The simulator's seed is a 31-bit integer (orthosis_sim.config); a bigger one must not become 0.
{ [[ "$seed" =~ ^[0-9]+$ ]] && [ ${#seed} -le 10 ] && [ $((10#$seed)) -le 2147483647 ]; } || {
    echo "run_session: --seed must be a non-negative integer up to 2147483647, not '$seed'" >&2; exit 2; }
seed=$((10#$seed))  # "007" -> 7: the bag's name and the nodes agree
if [ "$plant" != sim ] && [ "$mode" = lockstep ]; then
    # A board, an actuator (or their stand-ins) run on the wall clock: there is no lock-step with hardware.
    echo "run_session: --plant $plant runs in real time; using --mode realtime"
    mode=realtime
fi

"$root/scripts/setup_venv.sh"
venv_bin="$root/.venv/bin"
export PATH="$venv_bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 100 + $$ % 100 ))}"  # keep a session off other graphs
[ "$ROS_DOMAIN_ID" -le 232 ] || export ROS_DOMAIN_ID=$(( ROS_DOMAIN_ID % 200 ))
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export HOME="${HOME:-$root}"
name="session-$(date +%Y%m%d-%H%M%S)-$profile-seed$seed"
taken() { [ -e "$1" ] || [ -e "$1.logs" ] || [ -e "$1.results" ]; }
if [ $out_given = 1 ]; then
    out="${out%/}"
    for p in "$out" "$out.logs" "$out.results"; do
        if [ -e "$p" ]; then
            echo "run_session: --out $out: $p exists (an earlier session); expected a new name, nothing of an earlier session is overwritten" >&2
            exit 2
        fi
    done
else
    out="$root/bags/$name"
    n=2; while taken "$out"; do out="$root/bags/$name-$n"; n=$((n + 1)); done  # two sessions in one second
fi
if ! mkdir -p "$(dirname "$out")" 2>/dev/null || ! mkdir "$out.logs" 2>/dev/null; then
    echo "run_session: --out $out: cannot create it here; expected a writable folder for the session" >&2
    exit 2
fi
out="$(cd "$(dirname "$out")" && pwd)/$(basename "$out")"
logs="$out.logs"
export ROS_LOG_DIR="$logs/ros"
use_sim_time=false; [ "$mode" = lockstep ] && use_sim_time=true
lockstep=false; [ "$mode" = lockstep ] && lockstep=true
# Session-specific values go in an overlay parameter file given after each node's own file:
# rcl lets a node's section in a later file win, whereas `-p name:=value` sits under /** and
# loses to the node's own section of config/*.yaml.
overlay="$logs/session_overrides.yaml"
cat > "$overlay" <<YAML
orthosis_sim:
  ros__parameters:
    lockstep: $lockstep
    seed: $seed
    wait_for_plan: true
    min_subscribers: 5      # phase_estimator, impedance_controller, pi2aan_learner, session_manager, session_recorder
    followers: session_recorder   # lock-step: never more than max_follower_lag_s ahead of the bag
phase_estimator:             # acts on sample stamps only: no /clock callback per sample (DESIGN.md, Time)
  ros__parameters: {use_sim_time: false}
impedance_controller:
  ros__parameters: {use_sim_time: false, wait_for_policy: $lockstep}
pi2aan_learner:
  ros__parameters: {use_sim_time: $use_sim_time, seed: $seed}
session_recorder:
  ros__parameters: {use_sim_time: $use_sim_time, output_dir: "$(dirname "$out")", session_name: "$(basename "$out")"}
session_manager:             # ends the session once the recorder has the last sample
  ros__parameters: {use_sim_time: $use_sim_time, profile: $profile, followers: session_recorder}
orthosis_driver:
  ros__parameters: {use_sim_time: false}
board_emulator:
  ros__parameters: {seed: $seed, follow_plan: true}
session_view:                # draws beta_l, beta_u, M and mu as the learner reads them
  ros__parameters: {learner_params: "$cfg/pi2aan.yaml,$overlay"}
osl_driver:                  # --plant osl: the simulated actuator's person follows the plan
  ros__parameters: {use_sim_time: false, seed: $seed, follow_plan: true}
YAML

# Preflight: every parameter file of every node (and the overlay) read and checked before any
# process starts (gait_common.params): missing, malformed, wrong shape, unknown or misspelt keys,
# values out of range, and the controller's tau_max against the plant's torque limit.
check=() others=()
for n in orthosis_sim orthosis_driver board_emulator osl_driver; do others+=(--other-node "$n"); done
[ $view = 1 ] || others+=(--other-node session_view)  # its overlay section, for a session without --view
preflight() { check+=(--node "$1" "$2" "$3,$overlay"); }
if [ "$plant" = sim ]; then
    preflight orthosis_sim orthosis_sim.sim_node "$cfg/orthosis_sim.yaml"
elif [ "$plant" = osl ]; then
    preflight osl_driver osl_orthosis_driver.osl_node "$cfg/osl_driver.yaml"
else
    preflight board_emulator safe_orthosis_driver.emulator_main "$cfg/driver.yaml"
    preflight orthosis_driver safe_orthosis_driver.driver_node "$cfg/driver.yaml"
fi
preflight phase_estimator gait_phase.phase_estimator_node "$cfg/gait_phase.yaml"
preflight impedance_controller pi2aan_controller.impedance_node "$cfg/pi2aan.yaml"
preflight pi2aan_learner pi2aan_controller.learner_node "$cfg/pi2aan.yaml"
preflight session_recorder session_bag.recorder_node "$cfg/session.yaml"
preflight session_manager training_session.session_manager_node "$cfg/session.yaml"
[ $view = 1 ] && preflight session_view session_view.view_node "$cfg/view.yaml"
if ! "$venv_bin/python" -m gait_common.params --prog run_session "${check[@]}" "${others[@]}" \
        --at-most impedance_controller.tau_max_nm orthosis_sim.torque_limit_nm \
        --at-most impedance_controller.tau_max_nm orthosis_driver.torque_limit_nm \
        --at-most impedance_controller.tau_max_nm osl_driver.torque_limit_nm; then
    rm -rf "$logs"  # made above, for this session only: nothing was started
    exit 2
fi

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
if have_exe session_analysis pi2aan-analyze; then
    if [ $status -ne 0 ] && [ ! -d "$out" ]; then
        echo "run_session: partial session: no bag was written ($out)" >&2
        exit $status
    fi
    set +e; pi2aan-analyze "$out" --out "$out.results"; arc=$?; set -e
    echo "run_session: bag: $out"
    [ $arc -le 1 ] && echo "run_session: results: $out.results (report.md, summary.json, figures)"
    if [ $status -ne 0 ] || [ $arc -eq 1 ]; then
        echo "run_session: partial session: the bag does not hold the whole protocol (see above); exit 1" >&2
        exit 1
    fi
    if [ $arc -ne 0 ]; then
        echo "run_session: $out: the analysis failed (see above); exit 1" >&2
        exit 1
    fi
else
    echo "run_session: bag: $out; no analysis (pi2aan-analyze is not installed)"
    exit $status
fi
