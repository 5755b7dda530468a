# The part of the teleoperation graph that sim.sh and hil.sh share: options, the
# recorder, base_wrench, robot_description_publisher, state_publisher, trajectory_controller
# (the one writer of joint_setpoint and gripper_cmd), smc_controller, dls_ik, pose_mover,
# joy_to_twist, the joystick (joy_script or joy_reader), vehicle_motion (--vehicle-motion), and
# the end of a run (stop, report, summary).
# Source after graph.sh. Order of a script:
#   chain_parse KIND "$@"; chain_start_front; <start the plant side>; chain_start_input;
#   chain_run; chain_finish
# A run fails (exit 1, the reason in the summary) when a node dies, the scripted profile does
# not start or not run to its end, the tool moves less than half of what the profile commands,
# or a loop node runs below 80 % of its nominal rate for more than 1 s (raptor_report --check).
# live_view (the Foxglove WebSocket bridge, unless --no-live-view) is an optional node: its
# death does not stop the graph, but it fails the run at the end (chain_finish).

CHAIN_DURATION=""
CHAIN_RATE=""  # --rate [Hz]; empty: loop_rate of config/graph.yaml
CHAIN_RATE_OPTION=--rate  # the script's option that set CHAIN_RATE (named in its error)
CHAIN_GRAPH="$RAPTOR_ROOT/raptor_bringup_scripts/config/graph.yaml"  # the graph-wide quantities
CHAIN_EMULATED_LINE=0  # 1 (hil.sh): rs485_driver's response_timeout for the simulated line
CHAIN_LOOP_PARAMS=()   # the loop nodes' parameters (NODE KEY VALUE), from chain_loop_params
# 1: the chain's nodes in one process (raptor_composed); 0: one process each. sim.sh's default
# is 0 (beside a CPU hog one process cannot hold the loop's rate: docs/live_graph.md), hil.sh's 1.
CHAIN_COMPOSED=0
CHAIN_NICE=0  # CPU priority (nice) of the chain's nodes
CHAIN_EXPECT_MOTION=1  # the report checks that the tool followed the scripted profile
# [rad] a joint whose RMS tracking error is above this fails the run (when the loops kept their
# rate): a working arm tracks within 2-8 mrad here, an unstable or blocked one by tenths of a rad
CHAIN_MAX_TRACKING_RMS=0.03
CHAIN_PROFILE_BOUND=60  # [s] longest wait for the profile to start, and to end after --duration
# The teleoperation chain's nodes (composed, sim.sh adds sim_plant to them; the joystick starts last).
CHAIN_NODES=(robot_description_publisher state_publisher trajectory_controller smc_controller dls_ik pose_mover joy_to_twist)
CHAIN_OUT=""
CHAIN_JOYSTICK=""
CHAIN_PROFILE=thesis
CHAIN_PROFILE_GIVEN=0
CHAIN_REPORT=1
CHAIN_USER_PARAMS=()
# --profile excitation: joint space, excitation_player sends its trajectory to
# trajectory_controller's follow_joint_trajectory action (no joy_to_twist, no dls_ik), and
# raptor_identify runs on the recording after the report. A goal the controller refuses (its
# path check: limits, keep-out) ends excitation_player with exit 1 and the reason, and the run
# with it (graph_report_death).
CHAIN_EXCITATION=0
# --profile actuator_identification: actuator_player drives the valves itself (valve_cmd; no
# controller, no teleop chain), and raptor_identify --actuators runs on the recording.
CHAIN_ACTUATOR_ID=0
CHAIN_LIVE_VIEW=1          # start live_view (--no-live-view: not)
CHAIN_LIVE_VIEW_CONTROL=0  # --live-view-control: clients may publish twist_cmd/joy and set parameters
CHAIN_LIVE_VIEW_URL=""
# 0: smc_controller turns joint_setpoint into effort_cmd; 1 (hil.sh --mode position): no controller,
# the driver sends joint_setpoint to the arm's own servo (chain_position_mode).
CHAIN_POSITION_MODE=0
# The simulated arm's actuator (--actuator) and the payload at its tool (--payload), given to the
# plant (sim_plant, or arm_emulator in hil.sh), with the controller model that goes with the
# actuator (smc_controller model_file, raptor_control.controller_models; '' = raptor.yaml):
# CHAIN_ACTUATOR_PARAMS, NODE KEY VALUE triplets.
CHAIN_DEFAULT_ACTUATOR=hydraulic
CHAIN_ACTUATOR=""
CHAIN_ACTUATORS=" hydraulic linear_valve ideal "
CHAIN_PAYLOAD=0.0
CHAIN_MAX_PAYLOAD=227  # [kg] the arm's rated maximum lift (the plant nodes refuse more)
CHAIN_PLANT_NODE=""
CHAIN_ACTUATOR_PARAMS=()
CHAIN_ACTUATOR_GIVEN=0
# --vehicle-motion: vehicle_motion heaves the vehicle (world -> base_link) and dls_ik stabilises
# the tool; the scripted joystick plays config/vehicle_hold.yaml unless --profile is given.
CHAIN_VEHICLE_MOTION=0

chain_usage() {
  cat <<EOF
usage: $(basename "$0") [--duration SECONDS] [--out DIR] [--joystick /dev/input/jsN] [--profile NAME]
                        [--rate HZ] [--composed | --separate] [--params-file FILE]... [--no-report]
                        [--no-live-view | --live-view-control] [--actuator KIND] [--payload KG]

  --duration S      run S seconds from the moment the scripted profile starts publishing, and
                    at least until it has ended (0: until Ctrl-C); default 15 with the scripted
                    joystick (the thesis profile lasts ~11 s), 0 with --joystick; with
                    --profile actuator_identification the bound of the whole profile (default
                    1800, more than 0)
  --rate HZ         the state/command loop rate: joint_states, effort_cmd and joint_setpoint
                    (default: loop_rate in raptor_bringup_scripts/config/graph.yaml, the
                    arm's RS-485 cycle; 100..250), given to every loop node in its unit
  --composed        the chain's nodes (and sim.sh's sim_plant) in one process, raptor_composed
                    (hil.sh's default); the recorder and the RS-485 nodes keep their own processes
  --separate        every node in its own process (sim.sh's default)
  --out DIR         output directory (default out/$1-<UTC time> in the repo): run.mcap, report/, logs/, params.yaml
  --joystick DEV    a real gamepad through joy_reader instead of the scripted joy_script
  --profile NAME    joy_script profile: thesis (default), square, tool_roll, or a YAML path;
                    excitation: the identification trajectory in joint space (excitation_player,
                    3 periods of raptor_dynamics/config/excitation.yaml, ~30 s; bypasses dls_ik),
                    then raptor_identify on the recording -> OUT/report/identified.yaml and .png;
                    actuator_identification: the hydraulics experiments joint by joint at two
                    poses on raw valve commands (actuator_player; --actuator hydraulic; hil.sh:
                    valve_command frames; about 10 min; with --joystick, its deadman aborts), then
                    raptor_identify --actuators -> OUT/report/identified_hydraulics.yaml, .json
                    and plots
  --params-file F   extra ROS parameters file for every node (keys /raptor/<node>; repeatable)
  --no-report       no plots at the end (the run's checks and metrics.json still run)
  --no-live-view    do not start live_view, the Foxglove WebSocket bridge (by default it serves
                    the graph on ws://127.0.0.1:8765, or the next free port: printed in the log
                    and the summary; its parameters, e.g. host, in a --params-file as /raptor/live_view)
  --live-view-control  let Foxglove clients publish twist_cmd and joy and set the nodes'
                    parameters through live_view (off by default: they only watch)
  --actuator KIND   the simulated arm's actuators: hydraulic (default: valves, chamber pressures,
                    supply and relief, the arm's own torque and position servos), linear_valve
                    (the earlier static valve law) or ideal (a torque source: the thesis'
                    experiments); the controller model that goes with it is picked too
  --payload KG      a point mass at the tool [kg] (default 0; at most $CHAIN_MAX_PAYLOAD, the arm's rated
                    maximum lift; 91 kg is its rating at full reach)
  --vehicle-motion  the vehicle heaves 0.1 m at 0.2 Hz (vehicle_motion: world -> base_link on /tf,
                    vehicle_odometry; amplitudes and roll/pitch in a --params-file as
                    /raptor/vehicle_motion) and dls_ik holds the tool still in the world
                    (stabilise); the arm starts at the ready pose; default profile
                    raptor_bringup_scripts/config/vehicle_hold.yaml (0.2 m sideways, then 20 s
                    of hold); the report compares the tool's
                    world motion with the tool fixed on the vehicle. Only frames move: the
                    simulated arm's base is fixed (no vehicle accelerations on the arm)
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
      --profile) CHAIN_PROFILE=${2:?--profile needs a name}; CHAIN_PROFILE_GIVEN=1; shift 2 ;;
      --rate) CHAIN_RATE=${2:?--rate needs a value}; shift 2 ;;
      --composed) CHAIN_COMPOSED=1; shift ;;
      --separate) CHAIN_COMPOSED=0; shift ;;
      --params-file) CHAIN_USER_PARAMS+=("$(realpath "${2:?--params-file needs a file}")"); shift 2 ;;
      --no-report) CHAIN_REPORT=0; shift ;;
      --no-live-view) CHAIN_LIVE_VIEW=0; shift ;;
      --live-view-control) CHAIN_LIVE_VIEW_CONTROL=1; shift ;;
      --actuator) CHAIN_ACTUATOR=${2:?--actuator needs ideal, linear_valve or hydraulic}; CHAIN_ACTUATOR_GIVEN=1; shift 2 ;;
      --payload) CHAIN_PAYLOAD=${2:?--payload needs a mass in kg}; CHAIN_ACTUATOR_GIVEN=1; shift 2 ;;
      --vehicle-motion) CHAIN_VEHICLE_MOTION=1; shift ;;
      -h | --help) chain_usage "$kind"; exit 0 ;;
      *) chain_usage "$kind" >&2; graph_die "unknown option $1" ;;
    esac
  done
  [[ "$CHAIN_DURATION" =~ ^[0-9]+\.?[0-9]*$|^\.[0-9]+$|^$ ]] \
    || graph_die "--duration: '$CHAIN_DURATION' is not a number of seconds"
  if ((CHAIN_VEHICLE_MOTION)); then
    [[ "$CHAIN_PROFILE" == excitation ]] && graph_die "--vehicle-motion needs dls_ik: not with --profile excitation"
    ((CHAIN_PROFILE_GIVEN)) || CHAIN_PROFILE="$RAPTOR_ROOT/raptor_bringup_scripts/config/vehicle_hold.yaml"
  fi
  if [[ -z "$CHAIN_JOYSTICK" && "$CHAIN_PROFILE" != */* && "$CHAIN_PROFILE" != *.yaml ]]; then
    local known=" thesis square tool_roll excitation actuator_identification "
    [[ "$known" == *" $CHAIN_PROFILE "* ]] || graph_die "--profile: '$CHAIN_PROFILE' is not one of thesis, square, tool_roll, excitation, actuator_identification or a YAML path"
  elif [[ -z "$CHAIN_JOYSTICK" && ! -f "$CHAIN_PROFILE" ]]; then
    graph_die "--profile $CHAIN_PROFILE: no such file"
  fi
  if [[ -z "$CHAIN_JOYSTICK" && "$CHAIN_PROFILE" == excitation ]]; then
    CHAIN_EXCITATION=1
    CHAIN_EXPECT_MOTION=0  # no tool path is commanded: the joints follow the trajectory
    CHAIN_NODES=(robot_description_publisher state_publisher trajectory_controller smc_controller)
  fi
  if [[ "$CHAIN_PROFILE" == actuator_identification ]]; then  # --joystick: its deadman aborts
    CHAIN_ACTUATOR_ID=1
    CHAIN_EXPECT_MOTION=0  # no tool path: the valves are driven joint by joint
    CHAIN_NODES=(robot_description_publisher state_publisher)
    # --duration bounds the whole profile (it ends by itself)
    CHAIN_DURATION=${CHAIN_DURATION:-1800}
    awk -v d="$CHAIN_DURATION" 'BEGIN { exit !(d > 0) }' \
      || graph_die "--duration $CHAIN_DURATION: --profile actuator_identification ends by itself and --duration bounds it (default 1800 s): give a positive number of seconds"
  fi
  if [[ -z "$CHAIN_DURATION" ]]; then
    if [[ -n "$CHAIN_JOYSTICK" ]]; then CHAIN_DURATION=0; elif ((CHAIN_EXCITATION)); then CHAIN_DURATION=30; else CHAIN_DURATION=15; fi
  fi
  CHAIN_OUT=${CHAIN_OUT:-$RAPTOR_OUT_BASE/$kind-$(date -u +%Y%m%d-%H%M%S)}
  local f
  for f in "${CHAIN_USER_PARAMS[@]}"; do [[ -f "$f" ]] || graph_die "--params-file $f: no such file"; done
  ((CHAIN_LIVE_VIEW || !CHAIN_LIVE_VIEW_CONTROL)) || graph_die "--live-view-control and --no-live-view contradict each other"
  chain_actuator "$kind"
  if ((CHAIN_ACTUATOR_ID)); then
    [[ "$CHAIN_ACTUATOR" == hydraulic ]] || graph_die "--profile actuator_identification: needs --actuator hydraulic (it drives the valves)"
  fi
}

# Check --actuator and --payload for the plant of KIND (sim, hil; topside.sh has none: the arm is
# rov.sh's).
chain_actuator() {
  CHAIN_PLANT_NODE=sim_plant
  [[ $1 == hil ]] && CHAIN_PLANT_NODE=arm_emulator
  if [[ $1 != sim && $1 != hil ]]; then
    ((!CHAIN_ACTUATOR_GIVEN)) || graph_die "--actuator, --payload: $1 has no arm (it is rov.sh's sim_plant: --params-file)"
    CHAIN_PLANT_NODE=""
    return 0
  fi
  CHAIN_ACTUATOR=${CHAIN_ACTUATOR:-$CHAIN_DEFAULT_ACTUATOR}
  [[ "$CHAIN_ACTUATORS" == *" $CHAIN_ACTUATOR "* ]] \
    || graph_die "--actuator: '$CHAIN_ACTUATOR' is not hydraulic, linear_valve or ideal"
  [[ "$CHAIN_PAYLOAD" =~ ^[0-9]+\.?[0-9]*$|^\.[0-9]+$ ]] \
    && awk -v m="$CHAIN_PAYLOAD" -v max="$CHAIN_MAX_PAYLOAD" 'BEGIN { exit !(m <= max) }' \
    || graph_die "--payload: '$CHAIN_PAYLOAD' is not a mass in 0..$CHAIN_MAX_PAYLOAD kg (the arm's rated maximum lift)"
  [[ "$CHAIN_PAYLOAD" == *.* ]] || CHAIN_PAYLOAD="$CHAIN_PAYLOAD.0"  # a ROS double parameter
}

# CHAIN_ACTUATOR_PARAMS: the plant's actuator and payload, and the controller model that goes with
# the actuator, told the payload (after graph_init: the venv is set up).
chain_actuator_params() {
  local plant=$CHAIN_PLANT_NODE model
  [[ -n "$plant" ]] || return 0
  CHAIN_ACTUATOR_PARAMS=("$plant" actuator "$CHAIN_ACTUATOR" "$plant" payload "$CHAIN_PAYLOAD"
    smc_controller payload "$CHAIN_PAYLOAD")
  model=$("$(graph_python)" -c 'import sys
from raptor_control.controller_models import controller_model_file
print(controller_model_file(sys.argv[1]))' "$CHAIN_ACTUATOR") \
    || graph_die "no controller model for --actuator $CHAIN_ACTUATOR"
  [[ -z "$model" ]] || CHAIN_ACTUATOR_PARAMS+=(smc_controller model_file "$model")
  graph_log "the arm: $CHAIN_ACTUATOR actuators, payload $CHAIN_PAYLOAD kg; controller model ${model:-raptor.yaml}"
}

# live_view's parameters (NODE KEY VALUE triplets for graph_params).
chain_live_view_params() {
  ((CHAIN_LIVE_VIEW)) || return 0
  echo live_view port 8765
  ((CHAIN_LIVE_VIEW_CONTROL)) && echo live_view client_publish true live_view parameters write
  return 0
}

# Start live_view (optional, niced: outside the loop), unless --no-live-view.
chain_live_view_start() {
  ((CHAIN_LIVE_VIEW)) || return 0
  graph_start --optional --nice 10 live_view live_view
}

# Wait (bounded) for live_view's address in its log, and say it; a live_view that does not
# come up is reported (graph_check_optional), not waited for.
chain_live_view_url() {
  ((CHAIN_LIVE_VIEW)) || return 0
  if graph_poll_log live_view 'live view: ws://' 30; then
    CHAIN_LIVE_VIEW_URL=$(grep -o 'ws://[^ ]*' <<<"$GRAPH_POLLED_LINE")
    graph_log "live view: $CHAIN_LIVE_VIEW_URL (Foxglove: Open connection > Foxglove WebSocket; layout raptor_bringup_scripts/config/foxglove_layout.json)"
  else
    graph_check_optional
    graph_log "WARNING: live_view did not report its address within 30 s (see $GRAPH_OUT/logs/live_view.log)"
  fi
}

# The summary's live-view line (none from a script that never starts live_view: rov.sh).
chain_live_view_summary() {
  local dead
  if ((!CHAIN_LIVE_VIEW)); then echo "live view: off (--no-live-view)"; return 0; fi
  graph_pid live_view >/dev/null || return 0
  for dead in ${GRAPH_OPTIONAL_DEAD[@]+"${GRAPH_OPTIONAL_DEAD[@]}"}; do
    if [[ "$dead" == "live_view "* ]]; then
      echo "live view: ${CHAIN_LIVE_VIEW_URL:-(no address)} DIED (exit ${dead#live_view }; see $GRAPH_OUT/logs/live_view.log)"
      return 0
    fi
  done
  echo "live view: ${CHAIN_LIVE_VIEW_URL:-(no address reported; see $GRAPH_OUT/logs/live_view.log)}"
}

# Position mode: the chain without smc_controller and without effort_cmd.
chain_position_mode() {
  ((CHAIN_ACTUATOR_ID)) && graph_die "--mode position: --profile actuator_identification sends raw valve commands (run it in effort mode)"
  CHAIN_POSITION_MODE=1
  CHAIN_NODES=(robot_description_publisher state_publisher trajectory_controller dls_ik pose_mover joy_to_twist)
}

# graph_wait_topics entries for effort_cmd: its publisher and N subscribers (none in position mode).
chain_effort_waits() {
  ((CHAIN_POSITION_MODE)) || echo "$RAPTOR_NS/effort_cmd:pub $RAPTOR_NS/effort_cmd:sub:$1"
}

# CHAIN_LOOP_PARAMS: config/graph.yaml (the loop rate, or --rate) as every loop node's own
# parameter in its unit, and the loop delay (raptor_bringup_scripts.graph_config; after
# graph_init: the venv is set up). Dies on a rate outside 100..250 Hz.
chain_loop_params() {
  local args=(params --graph "$CHAIN_GRAPH") out
  [[ -n "$CHAIN_RATE" ]] && args+=(--rate "$CHAIN_RATE" "--rate-option=$CHAIN_RATE_OPTION")
  ((CHAIN_EMULATED_LINE)) && args+=(--emulated-line)
  out=$("$(graph_python)" -m raptor_bringup_scripts.graph_config "${args[@]}") || graph_die "the loop rate: see above"
  read -ra CHAIN_LOOP_PARAMS <<<"$out"
}

# Die when the run's parameter files (GRAPH_PARAMS_FILES, the user's last) set loop rates that
# disagree (a --params-file that sets one loop node's rate).
chain_check_loop() {
  local rc=0
  "$(graph_python)" -m raptor_bringup_scripts.graph_config check "${GRAPH_PARAMS_FILES[@]}" || rc=$?
  ((rc != 1)) || graph_die "the loop nodes would run at different rates: set the rate with --rate or in config/graph.yaml"
  ((rc == 0)) || graph_die "a loop parameter in the parameters files is refused (above)"
}

# --vehicle-motion's parameters (NODE KEY VALUE triplets for graph_params): dls_ik stabilises,
# and the arm starts at raptor_ik's `ready` pose (clear of the singular stretched start and of
# the tool tray below, with room to follow a 0.1 m heave either way).
chain_vehicle_params() {
  ((CHAIN_VEHICLE_MOTION)) || return 0
  local ready='[0.0,0.2,-0.9,0.7,-1.5707963267948966,0.0]'
  echo dls_ik stabilise true sim_plant initial_configuration "$ready" \
    arm_emulator initial_configuration "$ready"
}

# Recorder first (it is stopped last), then everything that waits for joint_states.
# Arguments: extra NODE PARAM VALUE triplets for OUT/params.yaml (one node's together).
# Composed, the chain's nodes start later, in one process, with the joystick
# (chain_start_input); the recorder stays its own niced process.
chain_start_front() {
  graph_init "$CHAIN_OUT"
  graph_check_actuators  # one graph per domain: nobody else commands this namespace's arm
  chain_actuator_params
  chain_loop_params
  local joy_node=(joy_script profile "$CHAIN_PROFILE" joy_script output joy joy_script wait_for_subscribers 2)
  [[ -n "$CHAIN_JOYSTICK" ]] && joy_node=(joy_reader device "$CHAIN_JOYSTICK")
  ((CHAIN_EXCITATION)) && joy_node=()  # excitation_player: its defaults
  # plant + recorder; a --joystick's joy_reader beside it (the deadman)
  ((CHAIN_ACTUATOR_ID)) && joy_node=(actuator_player wait_for_subscribers 2 sim_plant pressures_every 1 \
    ${CHAIN_JOYSTICK:+joy_reader device "$CHAIN_JOYSTICK"})
  # The loop nodes' rates and the controller's loop delay: config/graph.yaml (chain_loop_params).
  # shellcheck disable=SC2046
  graph_params "$GRAPH_OUT/params.yaml" mcap_record output "$GRAPH_OUT/run.mcap" "${joy_node[@]}" \
    "${CHAIN_LOOP_PARAMS[@]}" $(chain_live_view_params) \
    $(chain_vehicle_params) "${CHAIN_ACTUATOR_PARAMS[@]}" "$@"
  GRAPH_PARAMS_FILES+=(${CHAIN_USER_PARAMS[@]+"${CHAIN_USER_PARAMS[@]}"})
  chain_check_loop
  graph_start --last --nice 10 mcap_record mcap_record
  # The arm's load on the vehicle: outside the loop's processes (composed, its cost would land in
  # the loop's one process, the bottleneck on 2 cores: raptor_dynamics/README.md, base_wrench).
  graph_start --nice 10 base_wrench base_wrench
  chain_live_view_start
  ((CHAIN_COMPOSED)) && return 0
  local n
  for n in "${CHAIN_NODES[@]}"; do graph_start --nice "$CHAIN_NICE" "$n" "$n"; done
  if ((CHAIN_ACTUATOR_ID)); then
    graph_wait_topics 60 "$RAPTOR_NS/robot_description:pub"
    return 0
  fi
  if ((CHAIN_EXCITATION)); then
    # shellcheck disable=SC2046
    graph_wait_topics 60 $( ((CHAIN_POSITION_MODE)) || echo "$RAPTOR_NS/effort_cmd:pub") "$RAPTOR_NS/joint_states:sub:2" "$RAPTOR_NS/robot_description:pub"
    return 0
  fi
  # shellcheck disable=SC2046
  graph_wait_topics 60 $( ((CHAIN_POSITION_MODE)) || echo "$RAPTOR_NS/effort_cmd:pub") "$RAPTOR_NS/joint_setpoint:pub" \
    "$RAPTOR_NS/twist_cmd:pub" "$RAPTOR_NS/joint_states:sub:2" "$RAPTOR_NS/robot_description:pub"
}

# sim.sh's plant: sim_plant as its own process (separate), or part of the composed process.
chain_start_plant() {
  ((CHAIN_COMPOSED)) || graph_start sim_plant sim_plant
}

# After the plant side is up: wait until every loop topic has its publishers and subscribers
# (the recorder's among them), then the joystick: on a loaded machine discovery can take
# seconds, and a profile started earlier would be lost in part. joy_script itself waits for
# its joy subscribers (joy_to_twist, the recorder) and then its start delay.
chain_start_input() {
  local input=joy_script
  [[ -n "$CHAIN_JOYSTICK" ]] && input=joy_reader
  ((CHAIN_EXCITATION)) && input=excitation_player
  ((CHAIN_ACTUATOR_ID)) && input=actuator_player
  if ((CHAIN_COMPOSED)); then
    local plant=()
    [[ "$(basename "$0")" == sim.sh ]] && plant=(sim_plant)
    ((CHAIN_ACTUATOR_ID)) && [[ -n "$CHAIN_JOYSTICK" ]] && plant+=(joy_reader)  # the deadman
    graph_start --nice "$CHAIN_NICE" composed raptor_composed "${CHAIN_NODES[@]}" \
      ${plant[@]+"${plant[@]}"} "$input"
  fi
  if ((CHAIN_ACTUATOR_ID)); then
    graph_wait_topics 60 "$RAPTOR_NS/joint_states:pub" "$RAPTOR_NS/valve_cmd:sub:1"  # the recorder subscribes once the player publishes
    if [[ -n "$CHAIN_JOYSTICK" ]] && ! ((CHAIN_COMPOSED)); then
      graph_start joy_reader joy_reader
      graph_wait_topics 30 "$RAPTOR_NS/joy:pub"
    fi
    ((CHAIN_COMPOSED)) || graph_start --nice "$CHAIN_NICE" "$input" "$input"
    return 0
  fi
  if ((CHAIN_EXCITATION)); then
    # shellcheck disable=SC2046
    # trajectory_controller up (its joint_trajectory subscription); excitation_player waits for
    # its follow_joint_trajectory action server before it sends.
    graph_wait_topics 60 "$RAPTOR_NS/joint_states:pub" $(chain_effort_waits 2) \
      "$RAPTOR_NS/joint_states:sub:3" "$RAPTOR_NS/joint_trajectory:sub:1"
    ((CHAIN_COMPOSED)) || graph_start --nice "$CHAIN_NICE" "$input" "$input"
    return 0
  fi
  # shellcheck disable=SC2046
  graph_wait_topics 60 "$RAPTOR_NS/joint_states:pub" $(chain_effort_waits 2) \
    "$RAPTOR_NS/joint_setpoint:pub" "$RAPTOR_NS/twist_cmd:pub" \
    "$RAPTOR_NS/joint_states:sub:3" \
    "$RAPTOR_NS/joint_setpoint:sub:2" "$RAPTOR_NS/twist_cmd:sub:2"
  chain_live_view_url
  chain_wait_commanded
  # Its own process in both layouts: the vehicle starts to move once the arm is commanded.
  ((CHAIN_VEHICLE_MOTION)) && graph_start --nice "$CHAIN_NICE" vehicle_motion vehicle_motion
  ((CHAIN_COMPOSED)) || graph_start --nice "$CHAIN_NICE" "$input" "$input"
}

# Wait (bounded) until the actuator node has applied its first command. The graph probe sees
# both ends of a topic before the two ends have matched each other: on a loaded machine the
# controller's effort_cmd reached sim_plant 3 s after the probe saw both, and a vehicle heaving
# meanwhile had dls_ik move setpoints the arm did not follow.
chain_wait_commanded() {
  local node=sim_plant
  [[ "$(basename "$0")" == hil.sh ]] && node=rs485_driver
  [[ "$node" == sim_plant ]] && ((CHAIN_COMPOSED)) && node=composed
  graph_poll_log "$node" 'first (effort_cmd|joint_setpoint) accepted' 30 \
    || graph_die "$node applied no command within 30 s of the graph coming up (see $GRAPH_OUT/logs/$node.log)"
}

# The log that holds joy_script's lines (its own, or the composed process's).
chain_input_log() {
  if ((CHAIN_COMPOSED)); then echo composed; elif ((CHAIN_EXCITATION)); then echo excitation_player
  elif ((CHAIN_ACTUATOR_ID)); then echo actuator_player; else echo joy_script; fi
}

# Run the graph: with the scripted profile, wait (bounded) for it to start publishing, run
# --duration s from then, and wait (bounded) for the profile to end; with a gamepad, run
# --duration s (0: until Ctrl-C). Dies when a node dies or the profile does not end.
chain_run() {
  if [[ -n "$CHAIN_JOYSTICK" ]] && ! ((CHAIN_ACTUATOR_ID)); then
    if [[ "$CHAIN_DURATION" == 0 ]]; then graph_log "graph up: running until Ctrl-C"
    else graph_log "graph up: running for $CHAIN_DURATION s (Ctrl-C stops earlier)"; fi
    graph_run "$CHAIN_DURATION"
    return 0
  fi
  local log started='profile .* started'
  log=$(chain_input_log)
  # actuator_player refuses a program at its start (keep-out, another command's writer) with an
  # "aborted: <reason>" line and no "started": the run ends at once with that reason
  ((CHAIN_ACTUATOR_ID)) && started='profile actuator_identification (started|aborted)'
  graph_poll_log "$log" "$started" "$CHAIN_PROFILE_BOUND" \
    || graph_die "the scripted profile did not start publishing within $CHAIN_PROFILE_BOUND s"
  if ((CHAIN_ACTUATOR_ID)); then
    chain_die_if_aborted "$log"
    graph_log "profile $CHAIN_PROFILE started: $GRAPH_POLLED_LINE"
    graph_poll_log "$log" 'profile actuator_identification (finished|aborted)' "$CHAIN_DURATION" \
      || graph_die "the actuator experiments did not end within --duration $CHAIN_DURATION s"
    chain_die_if_aborted "$log"
    graph_log "profile $CHAIN_PROFILE finished"
    return 0
  fi
  graph_log "profile $CHAIN_PROFILE started: running for $CHAIN_DURATION s (Ctrl-C stops earlier)"
  graph_run "$CHAIN_DURATION"
  if ! grep -q -E 'profile .* finished' "$GRAPH_OUT/logs/$log.log"; then
    graph_log "waiting up to $CHAIN_PROFILE_BOUND s for the profile to end"
    graph_poll_log "$log" 'profile .* finished' "$CHAIN_PROFILE_BOUND" \
      || graph_die "the profile did not run to its end within $CHAIN_PROFILE_BOUND s after --duration"
  fi
  graph_log "profile $CHAIN_PROFILE finished"
}

# chain_die_if_aborted LOG: die with actuator_player's "profile actuator_identification aborted:
# <reason>" line when LOG (a node's log name) has one.
chain_die_if_aborted() {
  local line
  line=$(grep -m1 -o 'profile actuator_identification aborted.*' "$GRAPH_OUT/logs/$1.log") || return 0
  graph_die "$line"
}

# chain_identify MCAP OUT_YAML TEXT SUMMARY_REGEX [raptor_identify options]: raptor_identify
# into OUT/report (plots unless --no-report), its table in OUT/report/TEXT, the line matching
# SUMMARY_REGEX said; returns 1 (its error on stderr) when it fails.
chain_identify() {
  local mcap=$1 out=$GRAPH_OUT/report/$2 text=$GRAPH_OUT/report/$3 regex=$4
  shift 4
  local ident=("$@" --out "$out")
  ((CHAIN_REPORT)) || ident+=(--no-plot)
  if "$(graph_bin raptor_identify)" "$mcap" "${ident[@]}" >"$text" 2>"$GRAPH_OUT/logs/raptor_identify.err"; then
    echo "identified: $out ($(grep -E "$regex" "$text" | cut -c1-300))"
  else
    cat "$GRAPH_OUT/logs/raptor_identify.err" >&2
    return 1
  fi
}

# Stop every node (recorder last), report on the MCAP (plots unless --no-report), print where
# things are and a summary; exit 1 with the reasons when the run's checks failed or live_view died.
chain_finish() {
  graph_check_optional
  graph_stop_all
  local mcap="$GRAPH_OUT/run.mcap" recording recording_failed=0
  recording=$(graph_recording_summary) || recording_failed=1
  if [[ ! -s "$mcap" ]]; then
    echo "$recording"
    graph_die "the recorder wrote no $mcap (see $GRAPH_OUT/logs/mcap_record.log)"
  fi
  echo "MCAP:   $mcap"
  local checks=(--check --max-tracking-rms "$CHAIN_MAX_TRACKING_RMS") summary rc=0
  [[ -z "$CHAIN_JOYSTICK" ]] && ((CHAIN_EXPECT_MOTION)) && checks+=(--expect-motion 0.5)
  ((CHAIN_REPORT)) || checks+=(--no-plots)
  summary=$("$(graph_bin raptor_report)" "$mcap" --out "$GRAPH_OUT/report" "${checks[@]}" \
    2> >(tee "$GRAPH_OUT/logs/raptor_report.err" >&2)) || rc=$?
  if ((rc != 0 && rc != 3)); then
    ((recording_failed)) && echo "$recording"
    graph_die "raptor_report failed on $mcap (exit $rc)$( ((recording_failed)) && echo ': the recording failed')"
  fi
  echo "report: $GRAPH_OUT/report (metrics.json$( ((CHAIN_REPORT)) && echo ' and PNGs'))"
  # Identification from the run just recorded (its own errors: too short, poor excitation,
  # missing experiments).
  if ((CHAIN_EXCITATION)); then
    chain_identify "$mcap" identified.yaml identification.txt '^validation torque' || rc=1
  fi
  if ((CHAIN_ACTUATOR_ID)); then
    chain_identify "$mcap" identified_hydraulics.yaml actuator_identification.txt '^not identified' \
      --actuators || rc=1
  fi
  echo "$recording"
  echo "logs:   $GRAPH_OUT/logs"
  echo "graph:  $(graph_isolation)"
  chain_live_view_summary
  grep -v '^report written' <<<"$summary"
  local live_dead
  live_dead=$(chain_live_view_summary | grep -c DIED || true)
  ((live_dead == 0)) || echo "FAILED: live_view died during the run (the graph went on without it)"
  ((recording_failed == 0)) || echo "FAILED: the recording failed: the MCAP holds only what was written before"
  ((rc == 0)) || graph_die "the run did not do its job (FAILED lines above)"
  ((recording_failed == 0)) || graph_die "the recording failed (see $GRAPH_OUT/logs/mcap_record.log)"
  ((live_dead == 0)) || graph_die "live_view died during the run (see $GRAPH_OUT/logs/live_view.log)"
}
