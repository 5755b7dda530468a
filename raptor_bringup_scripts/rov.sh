#!/usr/bin/env bash
# The ROV's host of a two-host system: smc_controller and the arm side, sim_plant (default) or
# rs485_driver on a serial port (--plant rs485 --port DEV, armed once telemetry is valid), and
# state_publisher (/tf), mcap_record of the ROV view (joint_states, joint_setpoint, effort_cmd,
# gripper_cmd, /diagnostics, /tf) -> OUT/run.mcap, then raptor_report -> OUT/report. The control loop closes here: the
# setpoints come down the tether from topside.sh, the torques stay on this host. A setpoint
# older than smc_controller's setpoint_timeout (config/tether.yaml) -> the arm holds.
# Runs --duration seconds once up (default 0: until Ctrl-C or SIGTERM, which end the run
# normally: MCAP closed, report written); any node dying is an error.
# Usage: raptor_bringup_scripts/rov.sh [--duration S] [--out DIR] [--params-file F]... [--peer IP]
#   [--plant sim|rs485] [--port DEV] [--baud B] [--cycle-rate HZ] [--no-report]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/lib/graph.sh"
source "$here/lib/chain.sh"
source "$here/lib/tether.sh"

usage() {
  sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'
  cat <<'EOT'
  --duration S      run S seconds once the ROV graph is up (0, the default: until Ctrl-C)
  --out DIR         output directory (default out/rov-<UTC time>): run.mcap, report/, logs/
  --params-file F   extra ROS parameters file for every node (repeatable; overrides tether.yaml)
  --plant P         sim (sim_plant, default) or rs485 (rs485_driver on --port)
  --port DEV        serial device of the arm for --plant rs485 (default /dev/ttyUSB0)
  --baud B          line rate for --plant rs485 (default 115200)
  --cycle-rate HZ   joint_states rate (rs485_driver poll or sim_plant publish) = controller
                    rate (default: loop_rate in raptor_bringup_scripts/config/graph.yaml, the
                    arm's RS-485 cycle; 100..250); the topside's --rate must match it
  --no-report       skip raptor_report at the end
EOT
  tether_usage_common
}

duration=0 out="" plant=sim port=/dev/ttyUSB0 baud=115200 cycle="" report=1 user_params=()
while (($#)); do
  case $1 in
    --duration) duration=${2:?--duration needs seconds}; tether_number "$1" "$duration"; shift 2 ;;
    --out) out=${2:?--out needs a directory}; shift 2 ;;
    --params-file) user_params+=("$(realpath "${2:?--params-file needs a file}")"); shift 2 ;;
    --peer) TETHER_PEER=${2:?--peer needs an address}; shift 2 ;;
    --plant) plant=${2:?--plant needs sim or rs485}; shift 2
      [[ "$plant" == sim || "$plant" == rs485 ]] || graph_die "--plant: '$plant' is not sim or rs485" ;;
    --port) port=${2:?--port needs a device}; shift 2 ;;
    --baud) baud=${2:?--baud needs a value}; tether_number "$1" "$baud"; shift 2 ;;
    --cycle-rate) cycle=${2:?--cycle-rate needs a value}; shift 2 ;;
    --no-report) report=0; shift ;;
    -h | --help) usage; exit 0 ;;
    *) usage >&2; graph_die "unknown option $1" ;;
  esac
done
for f in ${user_params[@]+"${user_params[@]}"}; do [[ -f "$f" ]] || graph_die "--params-file $f: no such file"; done
tether_env rov
graph_init "${out:-$RAPTOR_OUT_BASE/rov-$(date -u +%Y%m%d-%H%M%S)}"
tether_check_writers rov  # one commander per arm, across the tether too

# joint_states at the arm's cycle (the driver's poll rate, or sim_plant's publish rate): the
# controller's design period follows (config/graph.yaml, chain_loop_params). The sim runs at the
# real arm's 100 Hz by default: a 500 Hz Python loop sharing a loaded machine with the topside's
# nodes (two hosts on one machine in the tests) gets a fraction of its rate and the discrete law
# loses stability.
CHAIN_RATE=$cycle CHAIN_RATE_OPTION=--cycle-rate
chain_loop_params
graph_params "$GRAPH_OUT/params.yaml" mcap_record output "$GRAPH_OUT/run.mcap" \
  mcap_record topics "[joint_states, joint_setpoint, effort_cmd, gripper_cmd, /diagnostics, robot_description, /tf, /tf_static]" \
  "${CHAIN_LOOP_PARAMS[@]}"
GRAPH_PARAMS_FILES=("$GRAPH_OUT/params.yaml" "$TETHER_PARAMS" ${user_params[@]+"${user_params[@]}"})
chain_check_loop

graph_start --last --nice 10 mcap_record mcap_record
# Local endpoints only (the recorder subscribes to a topic once it has a publisher): the ROV
# comes up and holds without the topside, which may start before or after it.
if [[ "$plant" == sim ]]; then
  # The loop in one process: controller, simulated arm and /tf (raptor_composed).
  graph_start composed raptor_composed smc_controller sim_plant state_publisher
  graph_wait_topics 60 "$RAPTOR_NS/effort_cmd:pub" "$RAPTOR_NS/joint_setpoint:sub" \
    "$RAPTOR_NS/joint_states:pub" "$RAPTOR_NS/effort_cmd:sub:2"
else
  graph_start smc_controller smc_controller
  graph_start state_publisher state_publisher
  graph_wait_topics 60 "$RAPTOR_NS/effort_cmd:pub" "$RAPTOR_NS/joint_states:sub" "$RAPTOR_NS/joint_setpoint:sub"
  driver_params=$(graph_node_params rs485_driver port "$port" baud "$baud")
  graph_start rs485_driver rs485_driver --ros-args --params-file "$driver_params"
  graph_wait_topics 30 "$RAPTOR_NS/joint_states:pub" "$RAPTOR_NS/effort_cmd:sub:2"
  graph_arm_driver
fi
graph_log "ROV up ($plant): running for $duration s (0 = until Ctrl-C); setpoints expected from the topside"
# The ROV usually runs until it is stopped: Ctrl-C / SIGTERM end the run normally here
# (recorder closed, report written) instead of aborting it.
stop_requested=0
trap 'graph_log "stop requested: finishing the run"; stop_requested=1' INT TERM
start=$SECONDS
# A Ctrl-C reaches the whole process group: a child of this loop (sleep, awk, a command
# substitution) dying of it must not end the script under `set -e` before the recorder is
# closed and the report written.
set +e
while ((!stop_requested)); do
  graph_check_alive
  [[ "$duration" != 0 ]] && awk -v e=$((SECONDS - start)) -v d="$duration" 'BEGIN { exit !(e >= d) }' && break
  sleep 0.2
done
set -e
trap 'graph_log "interrupted (SIGINT): stopping the graph"; exit 130' INT
trap 'graph_log "terminated (SIGTERM): stopping the graph"; exit 143' TERM
CHAIN_REPORT=$report
CHAIN_EXPECT_MOTION=0  # the profile runs on the topside, which checks the motion
chain_finish
