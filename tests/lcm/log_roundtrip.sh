#!/usr/bin/env bash
# An lcm-logger recording of every message type decodes with the generated
# C++ types: lcm-logger records while lcm_log_probe publishes each type over
# UDP multicast, then lcm_log_probe reads the log back with lcm::LogFile.
# Synchronised on the log's contents, not on time: a start marker is
# re-sent until the log holds one (the logger listens), the samples follow,
# then an end marker, and the logger is stopped once the log holds that too
# (loopback keeps the order, so everything before it is recorded).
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
fail() { echo "FAIL $*" >&2; exit 1; }
log="$work_dir/run.lcmlog"

# mark_until_logged NAME: sends marker NAME until the log holds it; at most
# 200 tries, each a process start and 50 ms (over 10 s: generous for a
# loaded machine; a logger flushing every 10 ms shows it within one or two).
mark_until_logged() {
  local i
  for ((i = 0; i < 200; i++)); do
    "$probe" mark "$url" "$1" || fail "lcm_log_probe mark $1 failed"
    grep -qaF "LOG_PROBE_MARK_$1" "$log" 2>/dev/null && return 0
    sleep 0.05
  done
  fail "the marker $1 never reached the log"
}

lcm-logger --quiet --lcm-url="$url" --flush-interval=10 "$log" &
logger_pid=$!
mark_until_logged START
"$probe" publish "$url" "$rounds"
mark_until_logged END
kill -INT "$logger_pid"
logger_status=0
wait "$logger_pid" || logger_status=$?
logger_pid=""
# Stopped by SIGINT, lcm-logger closes its file and exits 0.
[ "$logger_status" = 0 ] || fail "lcm-logger exited with $logger_status"

"$probe" check "$log" "$rounds"
