#!/usr/bin/env bash
# The main job: the whole teleoperation graph on the simulated arm, in namespace /raptor.
#   robot_description_publisher, joy_script (profile thesis, as Joy messages so that
#   joy_to_twist runs too) or joy_reader (--joystick), joy_to_twist, dls_ik,
#   smc_controller, sim_plant (real time, 1 kHz integration, 500 Hz joint_states),
#   mcap_record (every topic) -> OUT/run.mcap, then raptor_report -> OUT/report.
# Runs for --duration seconds or until Ctrl-C; any node dying stops the run with an error.
# Usage: raptor_bringup_scripts/sim.sh [--duration S] [--out DIR] [--joystick /dev/input/jsN]
#        [--profile NAME] [--params-file FILE]... [--no-report]   (--help for details)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/lib/graph.sh"
source "$here/lib/chain.sh"

chain_parse sim "$@"
# A stall of the shared cores must not drop the simulated arm: the plant keeps the last command
# for 0.25 s (default 0.1 s) before it zeroes the effort.
chain_start_front sim_plant watchdog_timeout 0.25
graph_start sim_plant sim_plant
chain_start_input
graph_run "$CHAIN_DURATION"
chain_finish
