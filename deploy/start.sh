#!/usr/bin/env bash
# Start the pfoa-soccer stack as separate processes: router, referee, one nav per robot, sim.
#
#   deploy/start.sh [SCENARIO] [--mode lockstep|realtime] [--seed N] [--port P] [--secure]
#
# Each process logs to $RUN_DIR/<name>.log and leaves its pid in $RUN_DIR/<name>.pid;
# deploy/stop.sh stops them (SIGTERM, then SIGKILL after a grace period). start.sh returns once
# every service is up; if it fails or is ended before (any signal), it stops what it started.
# RUN_DIR defaults to ./run (git-ignored). --secure: the secure profile (docs/security.md): a TLS
# router, each service a client with its own certificate, password and ACL rights, credentials in
# $SECURE_DIR (default deploy/secure/generated; created or extended for the scenario's robots).
set -euo pipefail
cd "$(dirname "$0")/.."

scenario=soccer-movers
mode=realtime
seed=0
port=7447
secure=0
while [ $# -gt 0 ]; do
  case "$1" in
    --mode) mode=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --port) port=$2; shift 2 ;;
    --secure) secure=1; shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "start.sh: unknown option $1" >&2; exit 2 ;;
    *) scenario=$1; shift ;;
  esac
done

PFOA=${PFOA:-.venv/bin/pfoa-soccer}
PY=${PY:-.venv/bin/python}
[ -x "$PFOA" ] || { echo "start.sh: $PFOA not found; run 'bash deploy/bootstrap.sh test' once to set up .venv" >&2; exit 1; }
RUN_DIR=${RUN_DIR:-run}
mkdir -p "$RUN_DIR"
field=${FIELD:-field0}
match="${scenario}-s${seed}-$(date +%Y%m%d%H%M%S)"

robots=$("$PY" -c "import sys; from sim.scenarios import load_scenario; print(' '.join(r.id for r in load_scenario(sys.argv[1]).navigated))" "$scenario")

# as_ PRINCIPAL: the Zenoh options of one principal (none outside the secure profile)
if [ "$secure" = 1 ]; then
  endpoint="tls/127.0.0.1:$port"
  SECURE_DIR=${SECURE_DIR:-deploy/secure/generated}
  # shellcheck disable=SC2086  # robots is a list of ids
  "$PY" -c "import sys; from pathlib import Path; from services.secure import ensure_credentials; ensure_credentials(Path(sys.argv[1]), sys.argv[3:], sys.argv[2])" \
    "$SECURE_DIR" "$field" $robots
  conf() { "$PY" -c "import sys; from pathlib import Path; from services.secure import load_profile; print(load_profile(Path(sys.argv[1])).config(sys.argv[2]))" "$SECURE_DIR" "$1"; }
  as_() { echo --config "$(conf "$1")" --zenoh-mode client; }
  router_opts=(--config "$(conf router)")
else
  endpoint="tcp/127.0.0.1:$port"
  as_() { :; }
  router_opts=()
fi

for f in "$RUN_DIR"/*.pid; do
  if [ -f "$f" ] && kill -0 "$(cat "$f")" 2>/dev/null; then
    echo "start.sh: $(basename "$f" .pid) already running (pid $(cat "$f")); run deploy/stop.sh first" >&2
    exit 1
  fi
  rm -f "$f"
done

# Until the stack is up, ending start.sh (any signal, SIGKILL included) or a failure stops what
# it started: a trap for the signals it can catch, a watcher process for the one it cannot.
started=()
abort() {  # message: stop what was started, say why in one line, exit 1
  set +e
  trap - TERM HUP INT
  for pid in "${started[@]}"; do kill -TERM -- "-$pid" 2>/dev/null || kill -TERM "$pid" 2>/dev/null; done
  # one grace period for all of them (5 s), not one each: then SIGKILL to whatever is left
  for _ in $(seq 1 50); do
    running=0
    for pid in "${started[@]}"; do kill -0 "$pid" 2>/dev/null && { running=1; break; }; done
    [ "$running" = 0 ] && break
    sleep 0.1
  done
  for pid in "${started[@]}"; do kill -KILL -- "-$pid" 2>/dev/null || kill -KILL "$pid" 2>/dev/null; done
  rm -f "$RUN_DIR"/*.pid "$RUN_DIR/.starting"
  echo "start.sh: $1" >&2
  exit 1
}
# A signal while launch() has started a service but not yet recorded its pid would leave that
# service unknown to abort(): there the trap only notes the signal, and launch() aborts once the
# pid is recorded.
launching=0
interrupted=0
on_signal() {
  if [ "$launching" = 1 ]; then interrupted=1; else abort "interrupted; stopped what it had started"; fi
}
trap on_signal TERM HUP INT
echo $$ >"$RUN_DIR/.starting"
# shellcheck disable=SC2016  # the watcher's own $1 and $2, expanded by its bash
setsid bash -c 'while kill -0 "$1" 2>/dev/null; do sleep 0.2; done
  [ -f "$2/.starting" ] || exit 0
  for f in "$2"/*.pid; do [ -f "$f" ] && kill -TERM -- "-$(cat "$f")" 2>/dev/null; done
  sleep 3
  for f in "$2"/*.pid; do [ -f "$f" ] && kill -KILL -- "-$(cat "$f")" 2>/dev/null; rm -f "$f"; done
  rm -f "$2/.starting"' watcher $$ "$RUN_DIR" </dev/null >/dev/null 2>&1 &

# launch NAME ARGS...: the service records its own pid before it execs, then checks that
# start.sh is still there (it exits if not), so a SIGKILL between the fork and start.sh's own
# record cannot leave an unknown service: either its pid file was written before start.sh was
# gone (the watcher reads it then) or the service sees start.sh gone and does not start.
launch() {  # name, args...
  local name=$1 pid; shift
  launching=1
  setsid bash deploy/launch-child.sh "$RUN_DIR/$name.pid" "$$" "$PFOA" "$@" \
    >"$RUN_DIR/$name.log" 2>&1 < /dev/null &
  pid=$!
  echo "$pid" >"$RUN_DIR/$name.pid"  # the same pid, written once more (start.sh knows it now)
  started+=("$pid")
  launching=0
  [ "$interrupted" = 0 ] || abort "interrupted; stopped what it had started"
  echo "started $name (pid $pid)"
}

wait_ready() {  # name, seconds: until its log says "ready", or it died
  local name=$1 pid; pid=$(cat "$RUN_DIR/$1.pid")
  for _ in $(seq 1 $(($2 * 10))); do
    grep -q "ready" "$RUN_DIR/$name.log" 2>/dev/null && return 0
    kill -0 "$pid" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}

launch router router --listen "$endpoint" --field "$field" "${router_opts[@]}"
wait_ready router 20 || abort "the router could not listen on $endpoint (port in use?); see $RUN_DIR/router.log"
common=(--connect "$endpoint" --field "$field")
# shellcheck disable=SC2046  # as_ prints separate words, paths without spaces
launch referee referee serve "${common[@]}" --match-id "$match" --scenario "$scenario" --db "$RUN_DIR/referee.sqlite" $(as_ referee)
for r in $robots; do
  # shellcheck disable=SC2046
  launch "nav-$r" nav "${common[@]}" --robot "$r" $(as_ "nav-$r")
done
# shellcheck disable=SC2046
launch sim sim "${common[@]}" --scenario "$scenario" --seed "$seed" --mode "$mode" --match-id "$match" \
  --wait-for "referee/$match" --out "$RUN_DIR/results" --no-progress $(as_ sim)
for r in $robots; do
  wait_ready "nav-$r" 60 || abort "nav-$r did not start; see $RUN_DIR/nav-$r.log"
done
wait_ready sim 60 || abort "the sim did not start; see $RUN_DIR/sim.log"
trap - TERM HUP INT
rm -f "$RUN_DIR/.starting"  # the stack is up: it runs until deploy/stop.sh
echo "match $match on $endpoint; logs in $RUN_DIR/; stop with deploy/stop.sh"
if [ "$secure" = 1 ]; then
  echo "query it: .venv/bin/zenoh --mode client --config $(conf viewer) --connect $endpoint get -s 'soccer/$field/referee/score' --decoder msgpack"
else
  echo "query it: .venv/bin/zenoh --mode client --connect $endpoint --cfg scouting/multicast/enabled:false get -s 'soccer/$field/referee/score' --decoder msgpack"
fi
