#!/usr/bin/env bash
# Hardware-in-the-loop without the arm: the teleoperation graph of sim.sh with the RS-485
# driver instead of sim_plant. rs485_driver (topside) and arm_emulator (the arm side, backed
# by the dynamics plant) talk the frame protocol over the driver package's link simulator
# (the Bi-Phase Mark line model, with bit errors), which arm_emulator hosts in its own process
# (`simulated_line`): the driver's port is a pty, the arm answers behind the line without a
# second one. joint_states are positions only, so smc_controller runs its velocity observer at
# the driver's cycle rate.
# The driver starts disarmed; this script arms it through ~/arm once telemetry flows.
# --mode position: no smc_controller; the driver sends dls_ik's joint_setpoint as position
# frames and the arm emulator's own position servo follows them.
# The emulated arm is sim.sh's (--actuator, --payload): on the hydraulic arm (the default) effort
# frames go through its torque servo, position frames through its position servo, and a hold
# closes the valves (a hydraulic lock).
# Usage: raptor_bringup_scripts/hil.sh [--mode effort|position] [--baud B] [--ber P] [--cycle-rate HZ]
#        [--separate-line] [sim.sh options: --duration S --out DIR --joystick DEV --profile NAME
#         --separate --params-file F --no-report --no-live-view --live-view-control
#         --vehicle-motion --actuator hydraulic|linear_valve|ideal --payload KG]
#   --baud B        line rate [bit/s] (default 115200)
#   --ber P         half-bit symbol error probability on the line (default 1e-5: about 1 % of
#                   the exchanges lost; 1e-4, a noisy line, loses 10-13 %)
#   --cycle-rate HZ driver poll rate = the loop rate (sim.sh's --rate; default 100)
#   --mode M        effort (default: smc_controller -> effort_cmd -> joint_command frames) or
#                   position (joint_setpoint -> joint_position_command frames, no controller)
#   --separate-line the line as its own process (link_simulator) between two ptys, the
#                   emulator on the arm end's pty, as a bench with a real serial arm end
#   --actuator KIND hydraulic (default), linear_valve, or ideal (a torque source: effort mode only)
#   --payload KG    a point mass at the tool [kg] (default 0, at most 227: the rated maximum lift)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/lib/graph.sh"
source "$here/lib/chain.sh"

baud=115200 ber=1e-5 mode=effort separate_line=0 rest=()
while (($#)); do
  case $1 in
    --baud) baud=${2:?--baud needs a value}; shift 2 ;;
    --ber) ber=${2:?--ber needs a value}; shift 2 ;;
    --mode) mode=${2:?--mode needs effort or position}; shift 2 ;;
    --separate-line) separate_line=1; shift ;;
    --cycle-rate | --rate) rest+=(--rate "${2:?$1 needs a value}"); CHAIN_RATE_OPTION=$1; shift 2 ;;
    -h | --help) sed -n '2,28p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) rest+=("$1"); shift ;;
  esac
done
[[ "$baud" =~ ^[0-9]+$ ]] || graph_die "--baud: '$baud' is not a whole number of bit/s"
[[ "$ber" =~ ^[0-9]*\.?[0-9]+([eE]-?[0-9]+)?$ ]] && awk -v p="$ber" 'BEGIN { exit !(p >= 0 && p < 1) }' \
  || graph_die "--ber: '$ber' is not a probability in [0, 1)"
# The chain composed by default: it leaves the simulated line and arm more of the cores
# (docs/live_graph.md); --separate overrides it.
CHAIN_COMPOSED=1
# Position mode needs the arm's own servo, which a torque source does not have.
[[ $mode == position ]] && CHAIN_DEFAULT_ACTUATOR=hydraulic
chain_parse hil ${rest[@]+"${rest[@]}"}
case $mode in
  effort) ;;
  position)
    [[ "$CHAIN_ACTUATOR" != ideal ]] \
      || graph_die "--mode position: the ideal torque source has no position servo (--actuator hydraulic or linear_valve)"
    [[ "$CHAIN_PROFILE" != excitation ]] \
      || graph_die "--mode position: --profile excitation identifies the model from the effort commands, which position mode does not send (the arm's servo makes its own torques): use --mode effort"
    chain_position_mode ;;
  *) graph_die "--mode: '$mode' is not effort or position" ;;
esac
# The line and the arm stand in for hardware with its own electronics, and the serial I/O passes
# through the kernel's pty work: the teleoperation chain runs at a lower CPU priority than
# these, so that it does not delay the arm's answers past the driver's response_timeout.
CHAIN_NICE=5
# The loop rate (--rate, or config/graph.yaml) is the driver's cycle and the controller's design
# period (chain_loop_params).
# link_timeout 0.5 s (the node's default, for the real arm, is 0.1 s): here the line and the
# arm are Python processes on the same shared cores, and a stall of one of them of a few
# hundred ms is not a link fault (docs/live_graph.md).
# response_timeout: emulated_response of config/graph.yaml, a fraction of the cycle (the node's
# default, 8 ms, is for the real arm): the simulated line and arm answer in wire time plus the
# scheduling of two Python processes (three with --separate-line).
CHAIN_EMULATED_LINE=1
chain_start_front rs485_driver link_timeout 0.5 rs485_driver command_mode "$mode"

# The arm end (and the line) stop after the topside, with the recorder: the driver's last word is
# a disarmed heartbeat the arm still hears, and it never sees its port go away.
if ((separate_line)); then
  graph_start --last --plain link_simulator link_simulator --baud "$baud" --ber "$ber"
  graph_wait_log link_simulator '"port_a"' 20
  ports=$GRAPH_POLLED_LINE
  port_a=$(sed -E 's/.*"port_a": *"([^"]+)".*/\1/' <<<"$ports")
  port_b=$(sed -E 's/.*"port_b": *"([^"]+)".*/\1/' <<<"$ports")
  graph_log "link simulator: topside $port_a, arm $port_b ($baud baud, BER $ber)"
  emulator_params=$(graph_node_params arm_emulator port "$port_b" baud "$baud")
  graph_start --last arm_emulator arm_emulator --ros-args --params-file "$emulator_params"
else
  emulator_params=$(graph_node_params arm_emulator simulated_line true baud "$baud" line_ber "$ber")
  graph_start --last arm_emulator arm_emulator --ros-args --params-file "$emulator_params"
  graph_wait_log arm_emulator 'topside end: /dev/' 30
  port_a=$(sed -E 's/.*topside end: (\/dev\/[^ [:cntrl:]]+).*/\1/' <<<"$GRAPH_POLLED_LINE")
  graph_log "simulated line inside arm_emulator: topside $port_a ($baud baud, BER $ber)"
fi
driver_params=$(graph_node_params rs485_driver port "$port_a" baud "$baud")
graph_start rs485_driver rs485_driver --ros-args --params-file "$driver_params"
graph_wait_topics 30 "$RAPTOR_NS/joint_states:pub"

graph_arm_driver

chain_start_input
chain_run
chain_finish
