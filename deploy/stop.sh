#!/usr/bin/env bash
# Stop what deploy/start.sh started: SIGTERM to every service at once (each one's process group),
# then SIGKILL to any still running GRACE seconds later (default 5): it returns within GRACE.
set -uo pipefail
cd "$(dirname "$0")/.."
RUN_DIR=${RUN_DIR:-run}
GRACE=${GRACE:-5}
[ -d "$RUN_DIR" ] || { echo "stop.sh: nothing to stop ($RUN_DIR missing)"; exit 0; }

declare -A pids=()
for f in "$RUN_DIR"/*.pid; do
  [ -f "$f" ] || continue
  pid=$(cat "$f")
  name=$(basename "$f" .pid)
  if [[ "$pid" =~ ^[0-9]+$ ]] && kill -0 "$pid" 2>/dev/null; then
    pids[$name]=$pid
    kill -TERM -- "-$pid" 2>/dev/null || kill -TERM "$pid" 2>/dev/null
  fi
  rm -f "$f"
done
rm -f "$RUN_DIR/.starting"
[ ${#pids[@]} -gt 0 ] || { echo "stop.sh: nothing running"; exit 0; }

deadline=$((SECONDS + GRACE))
while [ $SECONDS -lt $deadline ]; do
  running=0
  for name in "${!pids[@]}"; do kill -0 "${pids[$name]}" 2>/dev/null && running=1; done
  [ $running = 0 ] && break
  sleep 0.1
done
for name in $(printf '%s\n' "${!pids[@]}" | sort); do
  pid=${pids[$name]}
  if kill -0 "$pid" 2>/dev/null; then
    echo "stop.sh: $name (pid $pid) ignored SIGTERM; killing"
    kill -KILL -- "-$pid" 2>/dev/null || kill -KILL "$pid" 2>/dev/null
  else
    echo "stopped $name"
  fi
done
