#!/usr/bin/env bash
# deploy/launch-child.sh PIDFILE STARTER_PID COMMAND [ARGS...]
#
# How deploy/start.sh starts each service: write this process's pid to PIDFILE, then exec
# COMMAND (the same pid) only if STARTER_PID is still alive; exit 1 without running it if not.
# start.sh records the pid too, but only after the fork returns; a SIGKILL in between would
# leave a service that nobody knows of.  With the pid written here first, either the file
# exists before start.sh is gone (its watcher reads the files after that) or this script sees
# start.sh gone and does not start the service.
set -u
echo $$ >"$1" || exit 1
kill -0 "$2" 2>/dev/null || { echo "launch-child.sh: the starter (pid $2) is gone; not starting $3" >&2; exit 1; }
shift 2
exec "$@"
