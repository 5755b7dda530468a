#!/usr/bin/env bash
# Play an MCAP (ours, rosbag2's or rosbags'; one file or a split bag directory) back onto its
# topics with mcap_replay: recorded timing and QoS; pause/resume/toggle as std_srvs services on /raptor/mcap_replay/*.
# Joins the graph of ROS_DOMAIN_ID (default 0). Returns when playback ends (or Ctrl-C).
# Usage: raptor_bringup_scripts/replay.sh FILE [--rate R] [--loop] [--topics T...]
#        [--exclude-topics T...] [--start-offset S] [--delay S] [--clock [HZ]] [--start-paused]
#        [--out DIR (logs, default out/replay-<UTC time>)] [--network inherit]
# Discovery stays on this machine (a replayed effort_cmd never reaches a real arm) unless
# --network inherit keeps the shell's ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
GRAPH_DOMAIN_DEFAULT=0
source "$here/lib/graph.sh"

usage() { sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; }
(($#)) || { usage >&2; exit 2; }
case $1 in -h | --help) usage; exit 0 ;; esac
file=$(realpath "$1") || graph_die "no such file: $1"
[[ -f "$file" || -f "$file/metadata.yaml" ]] || graph_die "no such file or bag directory: $1"
shift
out="" passed=()
while (($#)); do
  case $1 in
    --out) out=${2:?--out needs a directory}; shift 2 ;;
    --network) graph_network_option "${2:-}"; shift 2 ;;
    *) passed+=("$1"); shift ;;
  esac
done
out=${out:-$RAPTOR_OUT_BASE/replay-$(date -u +%Y%m%d-%H%M%S)}
graph_init "$out"
graph_start mcap_replay mcap_replay "$file" "${passed[@]}"
graph_log "playing $file (logs: $GRAPH_OUT/logs/mcap_replay.log)"
rc=0
graph_wait_exit mcap_replay || rc=$?
tail -n 3 "$GRAPH_OUT/logs/mcap_replay.log" >&2
((rc == 0)) || graph_die "mcap_replay exited with code $rc"
