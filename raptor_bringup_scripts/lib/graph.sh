# Shared bash library of the graph scripts (sim.sh, hil.sh, record.sh, replay.sh).
# Source it, then:
#   graph_init OUT_DIR            set-up, ROS environment, OUT_DIR/logs, the stop trap
#   graph_start [--last] [--plain] [--optional] [--nice N] NAME EXE [ARGS...]
#                                 start venv entry point EXE as node NAME in $RAPTOR_NS with the
#                                 params files of graph_params (ROS arguments in ARGS go after
#                                 their own --ros-args), log to OUT_DIR/logs/NAME.log;
#                                 --last: stopped after the others; --plain: not a ROS node;
#                                 --nice N: lower CPU priority (nice N), for nodes outside the
#                                 control loop, so that the loop wins when the cores are busy;
#                                 --optional: its death does not stop the graph (live_view): it
#                                 is reported at once (WARNING and its log's tail) and kept in
#                                 GRAPH_OPTIONAL_DEAD for the script to judge at the end
#   graph_wait_topics TIMEOUT TOPIC:pub|sub[:N] ...
#                                 wait until each topic has >= N (default 1) publishers/subscribers
#   graph_run DURATION            watch the nodes for DURATION s (0 = until Ctrl-C)
#   graph_stop_all                stop every node (also done by the EXIT/INT/TERM trap)
#   graph_arm_driver              arm rs485_driver via ~/arm once telemetry is valid (20 s), or die
#
# Environment (all optional; every value is checked before it is used):
#   ROS_DOMAIN_ID                 0..232, kept when set; otherwise sim.sh/hil.sh claim a free id
#                                 in 1..100 and record.sh/replay.sh use the ROS default 0
#                                 (GRAPH_DOMAIN_DEFAULT=free|0 before graph_init selects this).
#                                 One graph per domain on this machine: a local graph holds the
#                                 domain's lock file /tmp/raptor_ros_domain_<id>.lock (the test
#                                 suite's too), a preset id as well as a claimed one. A domain
#                                 held by another graph is refused by sim.sh and hil.sh
#                                 (GRAPH_DOMAIN_ROLE=own) and joined by record.sh and replay.sh
#                                 (GRAPH_DOMAIN_ROLE=join, set before graph_init); a holder that
#                                 is one of the script's ancestors (a test run, a benchmark) lends
#                                 its domain to the scripts it starts. sim.sh and hil.sh also
#                                 refuse a domain whose $RAPTOR_NS actuator topics (effort_cmd,
#                                 valve_cmd, joint_setpoint, joint_trajectory, gripper_cmd) already have
#                                 publishers (graph_check_actuators: a graph started by hand);
#                                 rov.sh takes its host's lock and topside.sh none, each refusing
#                                 a domain where the topics it writes have publishers (tether.sh)
#   ROS_AUTOMATIC_DISCOVERY_RANGE SYSTEM_DEFAULT with FASTRTPS_DEFAULT_PROFILES_FILE
#                                 config/fastdds_localhost.xml (UDPv4 on 127.0.0.1 alone), and
#                                 ROS_STATIC_PEERS, ROS_LOCALHOST_ONLY, FASTDDS_BUILTIN_TRANSPORTS
#                                 unset, whatever the shell holds: a simulated or emulated graph
#                                 (sim.sh, hil.sh) never reaches another host. record.sh and
#                                 replay.sh too, unless given --network inherit
#                                 (GRAPH_NETWORK=inherit: the shell's settings); topside.sh and
#                                 rov.sh set GRAPH_NETWORK=vehicle (lib/tether.sh) before
#                                 graph_init: only the peers they are given.
#   RAPTOR_LOCAL_TRANSPORT        udp (default): the above; shm: ROS_AUTOMATIC_DISCOVERY_RANGE=
#                                 LOCALHOST without the profile (Jazzy's own localhost setting:
#                                 shared memory and UDPv4), for comparisons
#                                 (benchmarks/bench_startup_stalls.py)
#   RAPTOR_NS                     namespace of the nodes, default /raptor
#   RAPTOR_VENV                   virtual environment, default <repo>/.venv
#   RAPTOR_STOP_TIMEOUT           whole seconds between SIGINT and SIGKILL, 1..600, default 5
#   RAPTOR_SKIP_SETUP=1           do not run setup.sh (it is fingerprinted and near-instant anyway)
#   RAPTOR_EXECUTOR               events (default) or single: the nodes' executor
#   RAPTOR_DISCOVERY_WAIT         whole seconds 1..30 (default 2) graph_check_actuators listens for
#                                 another graph's actuator publishers (longer on a loaded machine)
#
# Each node runs in its own session and process group (setsid), so that Ctrl-C reaches only
# the script, which then stops the nodes in order (recorder last); every node also gets
# SIGTERM from the kernel if the script itself dies (setpriv --pdeathsig), so nothing is
# left running even after a SIGKILL of the script.

# Two layouts: the repo (its .venv, set up by setup.sh) or a colcon install tree, where the
# scripts sit in <prefix>/share/raptor_bringup_scripts and the executables in
# <prefix>/lib/<package>/ (found through AMENT_PREFIX_PATH; source install/setup.bash first).
# Either way RAPTOR_ROOT/raptor_bringup_scripts holds the scripts, lib/ and config/.
RAPTOR_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
if [[ -f "$RAPTOR_ROOT/raptor_bringup_scripts/setup.sh" ]]; then RAPTOR_INSTALLED=0; else RAPTOR_INSTALLED=1; fi
RAPTOR_VENV=${RAPTOR_VENV:-$RAPTOR_ROOT/.venv}
RAPTOR_NS=${RAPTOR_NS:-/raptor}
RAPTOR_STOP_TIMEOUT=${RAPTOR_STOP_TIMEOUT:-5}
RAPTOR_DISCOVERY_WAIT=${RAPTOR_DISCOVERY_WAIT:-2}
GRAPH_LIB="$RAPTOR_ROOT/raptor_bringup_scripts/lib"
GRAPH_DOMAIN_DEFAULT=${GRAPH_DOMAIN_DEFAULT:-free}
GRAPH_DOMAIN_ROLE=${GRAPH_DOMAIN_ROLE:-own}
GRAPH_DOMAIN_HOLDER=""  # who holds the domain this script joined (record.sh, replay.sh)
GRAPH_DOMAIN_LOCKED=0   # 1: this script (or an ancestor) holds the domain's lock

# The environment the scripts read, checked before any of it is used (a value never reaches
# bash arithmetic, a path or a node unchecked).
graph_check_env() {
  local bad=""
  [[ "$RAPTOR_STOP_TIMEOUT" =~ ^[0-9]{1,3}$ ]] && ((10#$RAPTOR_STOP_TIMEOUT >= 1 && 10#$RAPTOR_STOP_TIMEOUT <= 600)) \
    || bad="RAPTOR_STOP_TIMEOUT: '$RAPTOR_STOP_TIMEOUT' is not a whole number of seconds in 1..600"
  [[ "$RAPTOR_DISCOVERY_WAIT" =~ ^[0-9]{1,2}$ ]] && ((10#$RAPTOR_DISCOVERY_WAIT >= 1 && 10#$RAPTOR_DISCOVERY_WAIT <= 30)) \
    || bad="RAPTOR_DISCOVERY_WAIT: '$RAPTOR_DISCOVERY_WAIT' is not a whole number of seconds in 1..30"
  [[ "$RAPTOR_NS" =~ ^(/[A-Za-z_][A-Za-z0-9_]*)+$ ]] \
    || bad="RAPTOR_NS: '$RAPTOR_NS' is not a ROS namespace (/name[/name...]: letters, digits, _)"
  [[ -z "${ROS_DOMAIN_ID:-}" || ( "$ROS_DOMAIN_ID" =~ ^[0-9]{1,3}$ && 10#$ROS_DOMAIN_ID -le 232 ) ]] \
    || bad="ROS_DOMAIN_ID: '$ROS_DOMAIN_ID' is not a domain id in 0..232"
  [[ "$GRAPH_DOMAIN_DEFAULT" == free || "$GRAPH_DOMAIN_DEFAULT" =~ ^[0-9]{1,3}$ ]] \
    || bad="GRAPH_DOMAIN_DEFAULT: '$GRAPH_DOMAIN_DEFAULT' is not free or a domain id"
  [[ "$GRAPH_DOMAIN_ROLE" == own || "$GRAPH_DOMAIN_ROLE" == join ]] \
    || bad="GRAPH_DOMAIN_ROLE: '$GRAPH_DOMAIN_ROLE' is not own or join"
  [[ "${RAPTOR_SKIP_SETUP:-0}" == 0 || "${RAPTOR_SKIP_SETUP:-0}" == 1 ]] \
    || bad="RAPTOR_SKIP_SETUP: '${RAPTOR_SKIP_SETUP:-}' is not 0 or 1"
  [[ "${RAPTOR_EXECUTOR:-events}" == events || "${RAPTOR_EXECUTOR:-events}" == single ]] \
    || bad="RAPTOR_EXECUTOR: '${RAPTOR_EXECUTOR:-}' is not events or single"
  [[ "${RAPTOR_LOCAL_TRANSPORT:-udp}" == udp || "${RAPTOR_LOCAL_TRANSPORT:-udp}" == shm ]] \
    || bad="RAPTOR_LOCAL_TRANSPORT: '${RAPTOR_LOCAL_TRANSPORT:-}' is not udp or shm"
  [[ "$RAPTOR_VENV" != *$'\n'* ]] || bad="RAPTOR_VENV: a path with a newline"
  if [[ -n "$bad" ]]; then
    echo "[$(basename "$0") $(date +%H:%M:%S)] ERROR: $bad" >&2
    exit 1
  fi
  RAPTOR_STOP_TIMEOUT=$((10#$RAPTOR_STOP_TIMEOUT))
}
graph_check_env
# A graph on this machine only runs Fast DDS over UDPv4 on 127.0.0.1 alone (the profile says why),
# selected with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: with LOCALHOST, Jazzy's rmw_fastrtps
# adds the shared-memory transport to whatever the profile says.
GRAPH_LOCALHOST_PROFILE="$RAPTOR_ROOT/raptor_bringup_scripts/config/fastdds_localhost.xml"
# Output directories: beside the repo, or in the working directory of an installed script.
if ((RAPTOR_INSTALLED)); then RAPTOR_OUT_BASE=$PWD/out; else RAPTOR_OUT_BASE=$RAPTOR_ROOT/out; fi
GRAPH_OUT=""
GRAPH_NAMES=()
GRAPH_PIDS=()
GRAPH_LAST=()
# The nodes that apply commands and measure the arm: stopped after their commanders (the
# controller then sees no stale joint_states; the arm holds on its own watchdog), before the
# last tier.
GRAPH_ACTUATOR_NODES=" sim_plant rs485_driver "
GRAPH_OPTIONAL=()
GRAPH_OPTIONAL_DEAD=()  # "name exit-code" of each optional node that died
GRAPH_PARAMS_FILES=()
GRAPH_STOPPED=0
GRAPH_PROBE_PID=""
GRAPH_POLLED_LINE=""

graph_log() { echo "[$(basename "$0") $(date +%H:%M:%S)] $*" >&2; }

graph_die() {
  graph_log "ERROR: $*"
  exit 1
}

# graph_lock_domain ID [lent]: hold /tmp/raptor_ros_domain_<ID>.lock (the files conftest.py and
# process_group.claim_domain_id lock) for the life of this script and its nodes, its first line
# saying who holds it. True when this script holds it now, or, with `lent`, when its holder is
# an ancestor of this script (a test run or a benchmark lends its domain to the scripts it
# starts); otherwise false, with the holder's line in GRAPH_DOMAIN_HOLDER.
graph_lock_domain() {
  local id=$1 file="/tmp/raptor_ros_domain_$1.lock" fd holder pid
  exec {fd}<>"$file" || graph_die "cannot open $file"
  if flock -n "$fd"; then
    echo "$(basename "$0") pid $$ ($(date '+%Y-%m-%d %H:%M:%S'))" >"$file"
    GRAPH_DOMAIN_LOCKED=1
    return 0
  fi
  exec {fd}>&-
  holder=$(head -n 1 "$file" 2>/dev/null || true)
  for pid in $(graph_lock_openers "$file"); do
    if [[ "${2:-}" == lent ]] && graph_is_ancestor "$pid"; then
      GRAPH_DOMAIN_LOCKED=1
      return 0
    fi
    [[ -n "$holder" ]] || holder="pid $pid: $(tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null | cut -c 1-100)"
  done
  GRAPH_DOMAIN_HOLDER=${holder:-an unknown process}
  return 1
}

# graph_lock_openers FILE: the pids that hold FILE open, lowest first (the lock's holder is one of
# them: a script and the nodes it started, which inherit its descriptor, or a test run).
graph_lock_openers() {
  find /proc/[0-9]*/fd -maxdepth 1 -lname "$1" 2>/dev/null | cut -d/ -f3 | sort -n -u
}

# graph_is_ancestor PID: true when PID is this shell or one of its ancestors.
graph_is_ancestor() {
  local pid=$$ ppid
  while ((pid > 1)); do
    [[ "$pid" == "$1" ]] && return 0
    ppid=$(awk '/^PPid:/ { print $2 }' "/proc/$pid/status" 2>/dev/null) || return 1
    [[ -n "$ppid" ]] || return 1
    pid=$ppid
  done
  return 1
}

# Free ROS domain id: the first of 1..100 (in random order) whose lock graph_lock_domain gets.
graph_claim_domain() {
  local id
  for id in $(shuf -i 1-100); do
    if graph_lock_domain "$id"; then
      export ROS_DOMAIN_ID=$id
      return 0
    fi
  done
  graph_die "no free ROS_DOMAIN_ID in 1..100 (set ROS_DOMAIN_ID yourself)"
}

# graph_domain: one graph per domain on this machine (see ROS_DOMAIN_ID above). A graph that
# reaches other hosts (GRAPH_NETWORK inherit or vehicle) takes no lock, its domain spans hosts,
# unless it holds the arm of this machine (GRAPH_DOMAIN_LOCK_NETWORK=1: rov.sh).
graph_domain() {
  ((GRAPH_DOMAIN_LOCKED)) && return 0
  [[ "${GRAPH_NETWORK:-local}" == local || "${GRAPH_DOMAIN_LOCK_NETWORK:-0}" == 1 ]] || return 0
  graph_lock_domain "$ROS_DOMAIN_ID" lent && return 0
  if [[ "$GRAPH_DOMAIN_ROLE" == own ]]; then
    graph_die "ROS_DOMAIN_ID=$ROS_DOMAIN_ID is in use by another graph on this machine ($GRAPH_DOMAIN_HOLDER, lock /tmp/raptor_ros_domain_$ROS_DOMAIN_ID.lock): two graphs in one domain merge into one, and its arm would take commands from both. Unset ROS_DOMAIN_ID (a free id is claimed) or stop the other graph"
  fi
  graph_log "ROS_DOMAIN_ID=$ROS_DOMAIN_ID belongs to another graph ($GRAPH_DOMAIN_HOLDER): joining it"
}

# graph_check_actuators [TOPIC,...]: die, naming them, when the actuator topics of $RAPTOR_NS
# (all of them, or those given) already have publishers (another graph in this domain, started
# by hand or from another machine). The probe listens RAPTOR_DISCOVERY_WAIT s for discovery.
graph_check_actuators() {
  local out topics=()
  [[ -n "${1:-}" ]] && topics=(--topics "$1")
  out=$("$(graph_python)" "$GRAPH_LIB/graph_probe_node.py" actuators --namespace "$RAPTOR_NS" \
    --settle "$RAPTOR_DISCOVERY_WAIT" ${topics[@]+"${topics[@]}"} 2>&1) \
    || graph_die "refusing to start: $out (ROS_DOMAIN_ID=$ROS_DOMAIN_ID; another graph in this domain would merge with this one and command its arm too: stop it, or use another ROS_DOMAIN_ID)"
}

graph_env() {
  if [[ "${GRAPH_NETWORK:-local}" == local ]]; then
    if [[ -n "${ROS_STATIC_PEERS:-}" || -n "${FASTDDS_BUILTIN_TRANSPORTS:-}" ]] ||
      ! graph_localhost_range "${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}" "${FASTRTPS_DEFAULT_PROFILES_FILE:-}"; then
      graph_log "this graph stays on this machine: ignoring ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" \
        "ROS_STATIC_PEERS=${ROS_STATIC_PEERS:-} FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-}" \
        "FASTDDS_BUILTIN_TRANSPORTS=${FASTDDS_BUILTIN_TRANSPORTS:-}"
    fi
    unset ROS_STATIC_PEERS ROS_LOCALHOST_ONLY FASTDDS_BUILTIN_TRANSPORTS
    case ${RAPTOR_LOCAL_TRANSPORT:-udp} in
      udp) export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT FASTRTPS_DEFAULT_PROFILES_FILE=$GRAPH_LOCALHOST_PROFILE ;;
      shm) export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; unset FASTRTPS_DEFAULT_PROFILES_FILE ;;
      *) graph_die "RAPTOR_LOCAL_TRANSPORT: '$RAPTOR_LOCAL_TRANSPORT' is not udp or shm" ;;
    esac
  else
    export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
  fi
  if [[ -z "${ROS_DOMAIN_ID:-}" ]]; then
    if [[ "$GRAPH_DOMAIN_DEFAULT" == free ]]; then graph_claim_domain; else export ROS_DOMAIN_ID=$GRAPH_DOMAIN_DEFAULT; fi
  fi
  export ROS_DOMAIN_ID=$((10#$ROS_DOMAIN_ID))
  export PYTHONUNBUFFERED=1 RCUTILS_LOGGING_BUFFERED_STREAM=0
  export RCUTILS_COLORIZED_OUTPUT=${RCUTILS_COLORIZED_OUTPUT:-0}
}

# graph_localhost_range RANGE PROFILES_FILE: true for a shell already set for this machine only
# (the ROS default LOCALHOST, or what graph_env itself sets), when ignoring it needs no word.
graph_localhost_range() {
  [[ "$1" == LOCALHOST && -z "$2" ]] || [[ "$1" == SYSTEM_DEFAULT && "$2" == "$GRAPH_LOCALHOST_PROFILE" ]]
}

# graph_network_option VALUE: record.sh's and replay.sh's --network (local: this machine only;
# inherit: the shell's ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS).
graph_network_option() {
  case $1 in
    local | inherit) GRAPH_NETWORK=$1 ;;
    *) graph_die "--network: '$1' is not local or inherit" ;;
  esac
}

# graph_isolation: one line that says which graph this is and how far its discovery reaches.
graph_isolation() {
  if [[ "$ROS_AUTOMATIC_DISCOVERY_RANGE" == SYSTEM_DEFAULT && "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" == "$GRAPH_LOCALHOST_PROFILE" ]]; then
    echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery on this machine only (UDPv4 on 127.0.0.1 alone: $GRAPH_LOCALHOST_PROFILE)"
  elif [[ "$ROS_AUTOMATIC_DISCOVERY_RANGE" == LOCALHOST && -z "${ROS_STATIC_PEERS:-}" ]]; then
    echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery on this machine only (LOCALHOST, no static peers)"
  else
    echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery beyond this machine" \
      "(ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_STATIC_PEERS=${ROS_STATIC_PEERS:-})"
  fi
}

# graph_setup: run setup.sh, its steps shown as they happen (a first set-up takes minutes); the
# line of an up-to-date tree is left out.
GRAPH_SETUP_SH="$RAPTOR_ROOT/raptor_bringup_scripts/setup.sh"
graph_setup() {
  [[ "${RAPTOR_SKIP_SETUP:-0}" == 1 ]] && return 0
  ((RAPTOR_INSTALLED)) && return 0  # colcon built and installed everything
  # (the scripts run with pipefail: a failing setup.sh fails the pipeline)
  if ! bash "$GRAPH_SETUP_SH" 2>&1 | { grep --line-buffered -v '^setup.sh: up to date' >&2 || true; }; then
    graph_die "raptor_bringup_scripts/setup.sh failed (output above)"
  fi
}

# A shell started with SIGINT ignored (a background job of a non-interactive shell: `cmd &` in a
# script) cannot trap it: say so at once, and how to stop the run instead.
graph_warn_ignored_sigint() {
  local ignored
  ignored=$(awk '/^SigIgn:/ { print $2 }' "/proc/$$/status" 2>/dev/null) || return 0
  [[ -n "$ignored" ]] && (((16#$ignored >> 1) & 1)) || return 0
  graph_log "WARNING: this shell was started with SIGINT ignored (a background job of a script?), so Ctrl-C and SIGINT cannot stop it: stop it with SIGTERM (kill $$)"
}

graph_init() {
  GRAPH_OUT=$1
  mkdir -p "$GRAPH_OUT/logs"
  GRAPH_OUT=$(cd "$GRAPH_OUT" && pwd)
  graph_warn_ignored_sigint
  trap graph_on_exit EXIT
  trap 'graph_log "interrupted (SIGINT): stopping the graph"; exit 130' INT
  trap 'graph_log "terminated (SIGTERM): stopping the graph"; exit 143' TERM
  graph_setup
  graph_env
  graph_domain
  graph_log "$(graph_isolation); namespace $RAPTOR_NS, logs in $GRAPH_OUT/logs"
  graph_log "(to join this graph from another shell: export ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
  if ((RAPTOR_INSTALLED)); then graph_log "nodes from the install tree (${AMENT_PREFIX_PATH:-AMENT_PREFIX_PATH unset: source install/setup.bash})"
  else graph_log "nodes from $RAPTOR_VENV"; fi
}

graph_bin() {
  if ((RAPTOR_INSTALLED)); then
    local prefix exe
    local IFS=:
    for prefix in ${AMENT_PREFIX_PATH:-}; do
      for exe in "$prefix"/lib/*/"$1"; do
        [[ -x "$exe" && -f "$exe" ]] && { echo "$exe"; return 0; }
      done
    done
    graph_die "$1 not found under lib/*/ of AMENT_PREFIX_PATH (source the install tree's setup.bash)"
  fi
  local exe="$RAPTOR_VENV/bin/$1"
  [[ -x "$exe" ]] || graph_die "$exe not found: run raptor_bringup_scripts/setup.sh"
  echo "$exe"
}

# The Python of the nodes: the repo's venv, or the one on PATH for an install tree.
graph_python() {
  if ((RAPTOR_INSTALLED)); then command -v python3; else echo "$RAPTOR_VENV/bin/python"; fi
}

graph_start() {
  local last=0 plain=0 nice=0 optional=0
  while [[ "$1" == --* ]]; do
    case $1 in
      --last) last=1 ;;
      --plain) plain=1 ;;
      --optional) optional=1 ;;
      --nice) nice=${2:?graph_start --nice needs a value}; shift ;;
      *) graph_die "graph_start: unknown option $1" ;;
    esac
    shift
  done
  local name=$1 exe
  exe=$(graph_bin "$2")
  shift 2
  local ros=(--ros-args -r "__ns:=$RAPTOR_NS")
  local f
  for f in "${GRAPH_PARAMS_FILES[@]}"; do ros+=(--params-file "$f"); done
  ros+=(--)
  ((plain)) && ros=()
  local log="$GRAPH_OUT/logs/$name.log"
  echo "\$ $exe ${ros[*]} $*" >"$log"
  setsid setpriv --pdeathsig TERM -- nice -n "$nice" "$exe" "${ros[@]}" "$@" >>"$log" 2>&1 </dev/null &
  ((nice == 0)) || graph_autogroup_nice "$!" "$nice"
  GRAPH_NAMES+=("$name")
  GRAPH_PIDS+=("$!")
  ((last)) && GRAPH_LAST+=("$name")
  ((optional)) && GRAPH_OPTIONAL+=("$name")
  graph_log "started $name (pid $!)"
}

# graph_autogroup_nice PID N: give PID's session the CPU priority N as well. Every node runs in
# its own session (setsid), and with the kernel's autogroup scheduling (sched_autogroup_enabled,
# on by default in Debian) a process's nice only orders it inside its session's group: between
# sessions, each group's own nice counts. Waits (at most 1 s) until PID leads its own session,
# so that the script's group is never touched; a kernel without autogroup has nothing to set.
graph_autogroup_nice() {
  local pid=$1 nice=$2 stat rest sid i
  [[ -w "/proc/$pid/autogroup" ]] || return 0
  for i in $(seq 100); do
    stat=$(<"/proc/$pid/stat") 2>/dev/null || return 0
    rest=${stat##*) }
    read -r _ _ _ sid _ <<<"$rest"
    if [[ "$sid" == "$pid" ]]; then
      echo "$nice" >"/proc/$pid/autogroup" 2>/dev/null || graph_log "could not set the autogroup nice of pid $pid to $nice"
      return 0
    fi
    sleep 0.01
  done
}

graph_optional() { [[ " ${GRAPH_OPTIONAL[*]} " == *" $1 "* ]]; }

graph_pid() {
  local i
  for i in "${!GRAPH_NAMES[@]}"; do
    [[ "${GRAPH_NAMES[$i]}" == "$1" ]] && { echo "${GRAPH_PIDS[$i]}"; return 0; }
  done
  return 1
}

graph_alive() {
  kill -0 "$1" 2>/dev/null && [[ "$(awk '{print $3}' "/proc/$1/stat" 2>/dev/null)" != Z ]]
}

# The first node (not --optional) that is no longer running, as "name pid"; nothing when all run.
graph_dead_node() {
  local i
  for i in "${!GRAPH_PIDS[@]}"; do
    graph_optional "${GRAPH_NAMES[$i]}" && continue
    if ! graph_alive "${GRAPH_PIDS[$i]}"; then
      echo "${GRAPH_NAMES[$i]} ${GRAPH_PIDS[$i]}"
      return 0
    fi
  done
}

# A node's death: its exit code, its log's tail, and its last ERROR (or FATAL) line as the reason
# (a node that ends itself on purpose logs why: excitation_player's refused goal).
graph_report_death() {
  local name=$1 pid=$2 rc=0 reason
  wait "$pid" 2>/dev/null || rc=$?
  graph_log "node '$name' (pid $pid) died with exit code $rc; last lines of $GRAPH_OUT/logs/$name.log:"
  tail -n 25 "$GRAPH_OUT/logs/$name.log" | sed 's/^/    | /' >&2
  reason=$({ grep -E '^\[(ERROR|FATAL)\]' "$GRAPH_OUT/logs/$name.log" 2>/dev/null || true; } | tail -n 1 | sed -E 's/^\[[A-Z]+\] \[[0-9.]+\] \[[^]]*\]: //')
  graph_die "node '$name' died${reason:+: $reason}"
}

# Optional nodes that died since the last look: a WARNING with their log's tail, once each,
# and GRAPH_OPTIONAL_DEAD; the graph goes on. (In a subshell it does nothing: the main shell
# keeps the record.)
graph_check_optional() {
  ((BASH_SUBSHELL == 0)) || return 0
  local i name pid rc
  for i in "${!GRAPH_PIDS[@]}"; do
    name=${GRAPH_NAMES[$i]} pid=${GRAPH_PIDS[$i]}
    graph_optional "$name" || continue
    [[ " ${GRAPH_OPTIONAL_DEAD[*]+${GRAPH_OPTIONAL_DEAD[*]}} " == *" $name "* ]] && continue
    graph_alive "$pid" && continue
    rc=0
    wait "$pid" 2>/dev/null || rc=$?
    GRAPH_OPTIONAL_DEAD+=("$name $rc")
    graph_log "WARNING: node '$name' (pid $pid) died with exit code $rc; the graph goes on without it, and the run will fail at its end. Last lines of $GRAPH_OUT/logs/$name.log:"
    tail -n 25 "$GRAPH_OUT/logs/$name.log" | sed 's/^/    | /' >&2
  done
  return 0
}

graph_check_alive() {
  local dead
  graph_check_optional
  dead=$(graph_dead_node)
  [[ -z "$dead" ]] || graph_report_death $dead
}

# Wait until each TOPIC:pub[:N] / TOPIC:sub[:N] has N endpoints; fail if a node dies meanwhile.
# A probe that crashes (killed by a signal: rclpy has been seen to segfault in discovery) is
# reported and started again for the time that is left.
graph_wait_topics() {
  local timeout=$1
  shift
  local end=$((SECONDS + ${timeout%.*})) rc left
  while :; do
    left=$((end - SECONDS))
    ((left > 0)) || left=1
    setpriv --pdeathsig TERM -- "$(graph_python)" "$GRAPH_LIB/graph_probe_node.py" wait \
      --timeout "$left" "$@" >>"$GRAPH_OUT/logs/graph_probe.log" 2>&1 &
    local probe=$!
    GRAPH_PROBE_PID=$probe  # stopped by graph_on_exit if a node dies while we wait
    while graph_alive "$probe"; do
      graph_check_alive
      sleep 0.2
    done
    GRAPH_PROBE_PID=""
    rc=0
    wait "$probe" || rc=$?
    ((rc == 0)) && return 0
    graph_check_alive
    if ((rc > 128 && SECONDS < end)); then
      graph_log "WARNING: the graph probe crashed (signal $((rc - 128))); probing again (log: $GRAPH_OUT/logs/graph_probe.log)"
      echo "graph probe crashed: signal $((rc - 128))" >>"$GRAPH_OUT/logs/probe_crashes.log"
      continue
    fi
    tail -n 5 "$GRAPH_OUT/logs/graph_probe.log" >&2
    graph_die "the graph did not come up within $timeout s"
  done
}

# graph_wait_exit NAME: wait until node NAME exits by itself (watching the others); its exit code.
graph_wait_exit() {
  local pid rc=0 i
  pid=$(graph_pid "$1")
  while graph_alive "$pid"; do
    graph_check_optional
    for i in "${!GRAPH_PIDS[@]}"; do
      graph_optional "${GRAPH_NAMES[$i]}" && continue
      [[ "${GRAPH_PIDS[$i]}" == "$pid" ]] || graph_alive "${GRAPH_PIDS[$i]}" || graph_report_death "${GRAPH_NAMES[$i]}" "${GRAPH_PIDS[$i]}"
    done
    sleep 0.2
  done
  wait "$pid" || rc=$?
  return "$rc"
}

# Watch the nodes for DURATION seconds (0 or empty: until Ctrl-C / SIGTERM).
graph_run() {
  local duration=${1:-0} start now
  start=$(date +%s.%N)
  while :; do
    graph_check_alive
    graph_watch_recorder
    if [[ "$duration" != 0 ]]; then
      now=$(date +%s.%N)
      awk -v s="$start" -v n="$now" -v d="$duration" 'BEGIN { exit !(n - s >= d) }' && return 0
    fi
    sleep 0.2
  done
}

# graph_recording_failure: the recorder's failure (its ERROR line's text, or its exit line's
# "WRITING FAILED: ..."), or nothing while it records. The recorder is the node mcap_record.
graph_recording_failure() {
  local log="$GRAPH_OUT/logs/mcap_record.log" line
  [[ -f "$log" ]] || return 0
  line=$(grep -m1 -E '\]: writing .* failed: |WRITING FAILED: ' "$log" 2>/dev/null) || return 0
  if [[ "$line" == *'WRITING FAILED: '* ]]; then
    echo "${line##*WRITING FAILED: }"
  else
    line=${line#*]: writing }
    echo "${line%%; recording stopped*}"
  fi
}

# graph_watch_recorder: say once, on the console, that the recorder failed (a full disk): the
# graph goes on, and the run is FAILED at its end (graph_recording_summary).
GRAPH_RECORDER_FAILED=""
graph_watch_recorder() {
  [[ -z "$GRAPH_RECORDER_FAILED" ]] || return 0
  GRAPH_RECORDER_FAILED=$(graph_recording_failure)
  [[ -z "$GRAPH_RECORDER_FAILED" ]] ||
    graph_log "ERROR: the recorder failed: $GRAPH_RECORDER_FAILED (the graph goes on; the run will be FAILED; see $GRAPH_OUT/logs/mcap_record.log)"
}

# graph_recording_summary: the summary line of the recording once the recorder stopped:
# "recording: FAILED (...)" with its counts, or "recording: N messages" ; returns 1 when it failed.
graph_recording_summary() {
  local failure counts
  failure=$(graph_recording_failure)
  counts=$(grep -m1 -oE 'received [0-9]+, written [0-9]+, dropped [0-9]+' "$GRAPH_OUT/logs/mcap_record.log" 2>/dev/null) || counts=""
  if [[ -n "$failure" ]]; then
    echo "recording: FAILED ($failure)${counts:+: $counts}"
    return 1
  fi
  echo "recording: ${counts:-no counts (see $GRAPH_OUT/logs/mcap_record.log)}"
}

# graph_stop_pids TIMEOUT PID...: SIGINT their process groups, wait TIMEOUT s, SIGKILL what is left.
graph_stop_pids() {
  local timeout=$1 pid waited=0
  shift
  for pid in "$@"; do kill -INT -- "-$pid" 2>/dev/null || kill -INT "$pid" 2>/dev/null || true; done
  while ((waited < timeout * 10)); do
    local alive=0
    for pid in "$@"; do graph_alive "$pid" && alive=1; done
    ((alive)) || break
    sleep 0.1
    waited=$((waited + 1))
  done
  for pid in "$@"; do
    if graph_alive "$pid"; then
      graph_log "pid $pid still running $timeout s after SIGINT: SIGKILL"
    fi
    kill -KILL -- "-$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
}

graph_stop_all() {
  ((GRAPH_STOPPED)) && return 0
  GRAPH_STOPPED=1
  ((${#GRAPH_PIDS[@]})) || return 0
  local first=() actuators=() last=() i
  for i in "${!GRAPH_NAMES[@]}"; do
    if [[ " ${GRAPH_LAST[*]} " == *" ${GRAPH_NAMES[$i]} "* ]]; then
      last+=("${GRAPH_PIDS[$i]}")
    elif [[ "$GRAPH_ACTUATOR_NODES" == *" ${GRAPH_NAMES[$i]} "* ]]; then
      actuators+=("${GRAPH_PIDS[$i]}")
    else
      first+=("${GRAPH_PIDS[$i]}")
    fi
  done
  graph_log "stopping ${#first[@]} node(s), then ${#actuators[@]} actuator node(s), then ${#last[@]} last"
  # The last tier (the recorder) may have a file to finish: three times the time.
  ((${#first[@]})) && graph_stop_pids "$RAPTOR_STOP_TIMEOUT" "${first[@]}"
  ((${#actuators[@]})) && graph_stop_pids "$RAPTOR_STOP_TIMEOUT" "${actuators[@]}"
  ((${#last[@]})) && graph_stop_pids "$((3 * RAPTOR_STOP_TIMEOUT))" "${last[@]}"
  graph_log "all nodes stopped"
}

graph_on_exit() {
  local rc=$?
  trap - INT TERM
  [[ -n "$GRAPH_PROBE_PID" ]] && kill "$GRAPH_PROBE_PID" 2>/dev/null
  graph_stop_all
  exit "$rc"
}

# Write a ROS parameters file for nodes in $RAPTOR_NS: graph_params FILE NODE KEY VALUE [NODE KEY VALUE ...]
# (lib/params_yaml.py: numbers, booleans and [lists] typed, anything else a string, never YAML syntax)
graph_params() {
  local file=$1
  shift
  "$(graph_python)" "$GRAPH_LIB/params_yaml.py" "$file" "$RAPTOR_NS" "$@" || graph_die "could not write $file"
  GRAPH_PARAMS_FILES=("$file" ${GRAPH_PARAMS_FILES[@]+"${GRAPH_PARAMS_FILES[@]}"})
}

# graph_node_params NODE KEY VALUE [KEY VALUE ...]: write NODE's parameters (in $RAPTOR_NS) to
# OUT/params_NODE.yaml the way graph_params does (values typed, never read as YAML syntax: a
# path with '#' or ': ' stays whole) and print the file's path, for
# `graph_start NAME EXE --ros-args --params-file "$file"` (instead of -p KEY:=VALUE, which rcl
# reads as YAML).
graph_node_params() {
  local node=$1 file="$GRAPH_OUT/params_$1.yaml" triplets=()
  shift
  while (($# >= 2)); do triplets+=("$node" "$1" "$2"); shift 2; done
  "$(graph_python)" "$GRAPH_LIB/params_yaml.py" "$file" "$RAPTOR_NS" "${triplets[@]}" || graph_die "could not write $file"
  echo "$file"
}

# graph_arm_driver: arm rs485_driver through its ~/arm service once telemetry is valid (the
# driver refuses before); retry every second for up to 20 s, fail if it never accepts.
graph_arm_driver() {
  local _
  for _ in $(seq 20); do
    if "$(graph_python)" "$GRAPH_LIB/graph_probe_node.py" setbool --timeout 5 \
        "$RAPTOR_NS/rs485_driver/arm" true >>"$GRAPH_OUT/logs/arm_call.log" 2>&1; then
      graph_log "driver armed: $(tail -n 1 "$GRAPH_OUT/logs/arm_call.log")"
      return 0
    fi
    graph_check_alive
    sleep 1
  done
  graph_die "rs485_driver refused to arm for 20 s (see $GRAPH_OUT/logs/arm_call.log, rs485_driver.log)"
}

# graph_poll_log NAME REGEX TIMEOUT: wait until NAME's log has a line matching REGEX, left in
# GRAPH_POLLED_LINE; return 1 after TIMEOUT s (a fraction rounds up to the 0.2 s poll; dies when
# a node dies meanwhile). Call it in the script's own shell, never inside $(...): a death found
# in a subshell would end only the subshell.
graph_poll_log() {
  local name=$1 regex=$2 timeout=$3 waited=0 line polls
  polls=$(awk -v t="$timeout" 'BEGIN { n = t * 5; printf "%d", (n > int(n)) ? int(n) + 1 : n }')
  while ((waited < polls)); do
    line=$(grep -m1 -E "$regex" "$GRAPH_OUT/logs/$name.log" || true)
    [[ -n "$line" ]] && { GRAPH_POLLED_LINE=$line; return 0; }
    graph_check_alive
    graph_watch_recorder
    sleep 0.2
    waited=$((waited + 1))
  done
  return 1
}

# graph_wait_log NAME REGEX TIMEOUT: graph_poll_log, dying on the timeout.
graph_wait_log() {
  graph_poll_log "$@" || graph_die "no line matching '$2' in $GRAPH_OUT/logs/$1.log within $3 s"
}
