# Shared part of topside.sh and rov.sh (two hosts joined by a tether). Source after graph.sh.
#   TETHER_PEER=IP; tether_env rov|topside
#                                 DDS across hosts: discovery range SUBNET unless set, the peer
#                                 added to ROS_STATIC_PEERS, Fast DDS over UDPv4 unless set;
#                                 rov: the domain's lock on this machine, as sim.sh's;
#                                 ROS_DOMAIN_ID must be set (both hosts give the same)
#   tether_check_writers rov|topside
#                                 after graph_init: die when the topics this side writes already
#                                 have publishers (another ROV commanding the arm: effort_cmd,
#                                 valve_cmd; another topside: joint_setpoint, gripper_cmd)
#   tether_usage_common           help text of the options and environment both scripts share
#   tether_number OPTION VALUE    die unless VALUE is a non-negative decimal number
#   TETHER_PARAMS                 the tether tuning (config/tether.yaml), given to every node

TETHER_PEER=""
TETHER_PARAMS="$RAPTOR_ROOT/raptor_bringup_scripts/config/tether.yaml"

tether_usage_common() {
  cat <<'EOT'
  --peer IP         the other host's address, added to ROS_STATIC_PEERS (unicast discovery,
                    for links that do not pass multicast); without it: multicast on the subnet
  Environment: ROS_DOMAIN_ID, required, the same on both hosts; ROS_AUTOMATIC_DISCOVERY_RANGE defaults
  to SUBNET here (set LOCALHOST to run both scripts on one machine);
  FASTDDS_BUILTIN_TRANSPORTS defaults to UDPv4.
EOT
}

tether_env() {
  # Two hosts meet in one domain: an id claimed here would differ from the other host's.
  [[ -n "${ROS_DOMAIN_ID:-}" ]] || graph_die "ROS_DOMAIN_ID is not set: $(basename "$0") and the other host's script meet in one domain; export the same id on both hosts (e.g. export ROS_DOMAIN_ID=42)"
  GRAPH_NETWORK=vehicle
  [[ "$1" == rov ]] && GRAPH_DOMAIN_LOCK_NETWORK=1  # one arm, one ROV graph on its host
  export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-SUBNET}
  export FASTDDS_BUILTIN_TRANSPORTS=${FASTDDS_BUILTIN_TRANSPORTS:-UDPv4}
  if [[ -n "$TETHER_PEER" ]]; then
    [[ "$TETHER_PEER" =~ ^[0-9A-Za-z.:-]+$ ]] || graph_die "--peer: '$TETHER_PEER' is not a host address"
    export ROS_STATIC_PEERS="${ROS_STATIC_PEERS:+$ROS_STATIC_PEERS;}$TETHER_PEER"
  fi
}

tether_check_writers() {
  case $1 in
    rov) graph_check_actuators effort_cmd,valve_cmd ;;
    topside) graph_check_actuators joint_setpoint,gripper_cmd ;;
  esac
}

tether_number() {
  [[ "$2" =~ ^[0-9]+\.?[0-9]*$|^\.[0-9]+$ ]] || graph_die "$1: '$2' is not a non-negative number"
}
