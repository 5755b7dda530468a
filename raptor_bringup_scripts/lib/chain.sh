# The part of the teleoperation graph that sim.sh and hil.sh share: options, the
# recorder, robot_description_publisher, smc_controller, dls_ik, joy_to_twist, the
# joystick (joy_script or joy_reader), and the end of a run (stop, report, summary).
# Source after graph.sh. Order of a script:
#   chain_parse KIND "$@"; chain_start_front; <start the plant side>; chain_start_input;
#   graph_run "$CHAIN_DURATION"; chain_finish

CHAIN_DURATION=""
CHAIN_OUT=""
CHAIN_JOYSTICK=""
CHAIN_PROFILE=thesis
CHAIN_REPORT=1
CHAIN_USER_PARAMS=()

chain_usage() {
  cat <<EOF
usage: $(basename "$0") [--duration SECONDS] [--out DIR] [--joystick /dev/input/jsN] [--profile NAME]
                        [--params-file FILE]... [--no-report]

  --duration S      run S seconds after the joystick starts (0: until Ctrl-C);
                    default 15 with the scripted joystick (the thesis profile lasts ~11 s), 0 with --joystick
  --out DIR         output directory (default out/$1-<UTC time> in the repo): run.mcap, report/, logs/, params.yaml
  --joystick DEV    a real gamepad through joy_reader instead of the scripted joy_script
  --profile NAME    joy_script profile: thesis (default), square, tool_roll, or a YAML path
  --params-file F   extra ROS parameters file for every node (keys /raptor/<node>; repeatable)
  --no-report       skip raptor_report at the end
EOF
}

chain_parse() {
  local kind=$1
  shift
  while (($#)); do
    case $1 in
      --duration) CHAIN_DURATION=${2:?--duration needs a value}; shift 2 ;;
      --out) CHAIN_OUT=${2:?--out needs a value}; shift 2 ;;
      --joystick) CHAIN_JOYSTICK=${2:?--joystick needs a device}; shift 2 ;;
      --profile) CHAIN_PROFILE=${2:?--profile needs a name}; shift 2 ;;
      --params-file) CHAIN_USER_PARAMS+=("$(realpath "${2:?--params-file needs a file}")"); shift 2 ;;
      --no-report) CHAIN_REPORT=0; shift ;;
      -h | --help) chain_usage "$kind"; exit 0 ;;
      *) chain_usage "$kind" >&2; graph_die "unknown option $1" ;;
    esac
  done
  [[ "$CHAIN_DURATION" =~ ^[0-9]*\.?[0-9]*$ ]] || graph_die "--duration: '$CHAIN_DURATION' is not a number of seconds"
  if [[ -z "$CHAIN_DURATION" ]]; then
    if [[ -n "$CHAIN_JOYSTICK" ]]; then CHAIN_DURATION=0; else CHAIN_DURATION=15; fi
  fi
  CHAIN_OUT=${CHAIN_OUT:-$RAPTOR_ROOT/out/$kind-$(date -u +%Y%m%d-%H%M%S)}
  local f
  for f in "${CHAIN_USER_PARAMS[@]}"; do [[ -f "$f" ]] || graph_die "--params-file $f: no such file"; done
}

# Recorder first (it is stopped last), then everything that waits for joint_states.
# Arguments: extra NODE PARAM VALUE triplets for OUT/params.yaml (one node's together).
chain_start_front() {
  graph_init "$CHAIN_OUT"
  local joy_node=(joy_script profile "'$CHAIN_PROFILE'" joy_script output joy joy_script wait_for_subscribers 2)
  [[ -n "$CHAIN_JOYSTICK" ]] && joy_node=(joy_reader device "'$CHAIN_JOYSTICK'")
  # The controller's gains tolerate 20 ms between a joint state and its torque: separate
  # processes on shared cores (raptor_control/README.md, loop_delay).
  graph_params "$GRAPH_OUT/params.yaml" mcap_record output "'$GRAPH_OUT/run.mcap'" "${joy_node[@]}" \
    smc_controller loop_delay 0.02 "$@"
  GRAPH_PARAMS_FILES+=("${CHAIN_USER_PARAMS[@]}")
  graph_start --last --nice 10 mcap_record mcap_record
  graph_start robot_description_publisher robot_description_publisher
  graph_start smc_controller smc_controller
  graph_start dls_ik dls_ik
  graph_start joy_to_twist joy_to_twist
  graph_wait_topics 60 "$RAPTOR_NS/effort_cmd:pub" "$RAPTOR_NS/joint_setpoint:pub" \
    "$RAPTOR_NS/twist_cmd:pub" "$RAPTOR_NS/joint_states:sub:2" "$RAPTOR_NS/robot_description:pub"
}

# After the plant side is up: wait until the recorder holds the loop's topics and the chain
# carries data (dls_ik has joint_states and a matched twist publisher, smc_controller commands),
# then the joystick: on a loaded machine discovery can take seconds, and a profile started
# earlier would be lost in part.
chain_start_input() {
  graph_wait_topics 30 "$RAPTOR_NS/joint_states:sub:3" "$RAPTOR_NS/effort_cmd:sub:2" \
    "$RAPTOR_NS/joint_setpoint:sub:2" "$RAPTOR_NS/twist_cmd:sub:2" \
    diag:dls_ik:joint_states:1 diag:dls_ik:twist_publishers:1 diag:smc_controller:commands:1
  if [[ -n "$CHAIN_JOYSTICK" ]]; then
    graph_start joy_reader joy_reader
  else
    graph_start joy_script joy_script
  fi
  if [[ "$CHAIN_DURATION" == 0 ]]; then
    graph_log "graph up: running until Ctrl-C"
  else
    graph_log "graph up: running for $CHAIN_DURATION s (Ctrl-C stops earlier)"
  fi
}

# Stop every node (recorder last), report on the MCAP, print where things are and a summary.
chain_finish() {
  graph_stop_all
  local mcap="$GRAPH_OUT/run.mcap"
  [[ -s "$mcap" ]] || graph_die "the recorder wrote no $mcap (see $GRAPH_OUT/logs/mcap_record.log)"
  echo "MCAP:   $mcap"
  if ((CHAIN_REPORT)); then
    local summary
    summary=$("$(graph_bin raptor_report)" "$mcap" --out "$GRAPH_OUT/report" 2> >(tee "$GRAPH_OUT/logs/raptor_report.err" >&2)) \
      || graph_die "raptor_report failed on $mcap"
    echo "report: $GRAPH_OUT/report (metrics.json and PNGs)"
    echo "logs:   $GRAPH_OUT/logs"
    grep -v '^report written' <<<"$summary"
  else
    echo "logs:   $GRAPH_OUT/logs"
  fi
}
