#!/usr/bin/env bash
# An lcm-logger recording of every message type decodes with the generated
# C++ types: lcm-logger records while lcm_log_probe publishes each type over
# UDP multicast, then lcm_log_probe reads the log back with lcm::LogFile.
# Runs itself inside a private network namespace (tools/lcm-netns).
# Usage: log_roundtrip.sh LCM_LOG_PROBE
set -euo pipefail
repo_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
if [ "${GPMPC_IN_LCM_NETNS:-0}" != 1 ]; then
  exec "$repo_dir/tools/lcm-netns" "$0" "$@"
fi
probe="$1"
rounds=10
url="udpm://239.255.76.67:7667?ttl=0"

work_dir="$(mktemp -d)"
logger_pid=""
cleanup() {
  if [ -n "$logger_pid" ]; then kill "$logger_pid" 2>/dev/null || true; fi
  rm -rf "$work_dir"
}
trap cleanup EXIT
log="$work_dir/run.lcmlog"

lcm-logger --quiet --lcm-url="$url" --flush-interval=10 "$log" &
logger_pid=$!
# lcm-logger creates the file, then subscribes: give it a moment after that.
for _ in $(seq 100); do
  [ -e "$log" ] && break
  sleep 0.05
done
[ -e "$log" ] || { echo "FAIL lcm-logger did not start" >&2; exit 1; }
sleep 0.5

"$probe" publish "$url" "$rounds"
sleep 0.3
kill -INT "$logger_pid"
logger_status=0
wait "$logger_pid" || logger_status=$?
logger_pid=""
# Stopped by SIGINT, lcm-logger closes its file and exits 0.
[ "$logger_status" = 0 ] || { echo "FAIL lcm-logger exited with $logger_status" >&2; exit 1; }

"$probe" check "$log" "$rounds"
