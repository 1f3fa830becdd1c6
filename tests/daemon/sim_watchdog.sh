#!/usr/bin/env bash
# Daemon and simulator in lock-step, as separate processes over LCM UDP
# multicast (run inside tools/lcm-netns): kill the simulator mid-run, check
# that the daemon reports safe hold within 3 of its steps of the last state
# it accepted, start a new simulator and check that the skill resumes where
# its clock stopped. Bounded in time; every child is killed on exit.
#
# Usage: sim_watchdog.sh DAEMON SIM PROBE
set -euo pipefail
daemon_bin=$1 sim_bin=$2 probe_bin=$3
url="udpm://239.255.76.67:7667?ttl=0"
work=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
status=$work/status.txt

# wait_for SECONDS AWK_CONDITION: until a status line satisfies it.
wait_for() {
  local deadline=$((SECONDS + $1))
  while ((SECONDS < deadline)); do
    if [ -s "$status" ] && awk "$2 { found = 1 } END { exit !found }" "$status"; then return 0; fi
    sleep 0.05
  done
  echo "timed out waiting for: $2" >&2
  tail -5 "$status" >&2 || true
  return 1
}

"$probe_bin" "$url" CONTROLLER_STATUS "$status" 60 &
pids+=($!)
"$daemon_bin" --lockstep --lcm-url "$url" >"$work/daemon.log" 2>&1 &
daemon_pid=$!
pids+=($daemon_pid)
"$sim_bin" --mode lockstep --lcm-url "$url" --max-wait 30 >"$work/sim1.log" 2>&1 &
sim_pid=$!
pids+=($sim_pid)

wait_for 30 '$2 == 2 && $4 > 0.5'
kill -KILL "$sim_pid"
wait_for 10 '$2 == 4'

# The first hold, and the step at which the state it holds on was first used.
read -r hold_step held_seq held_time hold_flags < <(awk '$2 == 4 { print $1, $3, $4, $5; exit }' "$status")
used_step=$(awk -v s="$held_seq" '$3 == s && ($2 == 2 || $2 == 3) { print $1; exit }' "$status")
echo "state $held_seq used at step $used_step, safe hold at step $hold_step, skill time $held_time"
if ((hold_step - used_step > 3)); then
  echo "FAIL: safe hold $((hold_step - used_step)) steps after the last state" >&2
  exit 1
fi
# FLAG_STATE_TIMEOUT (controller_status_t) = 8.
if (((hold_flags & 8) == 0)); then
  echo "FAIL: safe hold without FLAG_STATE_TIMEOUT" >&2
  exit 1
fi

"$sim_bin" --mode lockstep --lcm-url "$url" --max-wait 30 >"$work/sim2.log" 2>&1 &
pids+=($!)
# Resumed: running again, on the new simulator's states (seq from 0), with
# the skill clock continuing from where it stopped.
wait_for 30 "\$1 > $hold_step && (\$2 == 2 || \$2 == 3) && \$3 < $held_seq"
read -r resume_step resume_time < <(awk -v k="$hold_step" '$1 > k && ($2 == 2 || $2 == 3) { print $1, $4; exit }' "$status")
echo "resumed at step $resume_step, skill time $resume_time"
if ! awk -v a="$resume_time" -v b="$held_time" 'BEGIN { exit !(a >= b - 1e-9 && a < b + 0.5) }'; then
  echo "FAIL: skill time $resume_time after resuming, $held_time at the hold" >&2
  exit 1
fi

kill -INT "$daemon_pid"
for _ in $(seq 100); do kill -0 "$daemon_pid" 2>/dev/null || break; sleep 0.05; done
if kill -0 "$daemon_pid" 2>/dev/null; then
  echo "FAIL: the daemon did not stop on SIGINT" >&2
  exit 1
fi
# Stopped by SIGINT, it exits 0 (daemon/README.md).
daemon_status=0
wait "$daemon_pid" || daemon_status=$?
if ((daemon_status != 0)); then
  echo "FAIL: the daemon exited with $daemon_status after SIGINT, not 0" >&2
  cat "$work/daemon.log" >&2
  exit 1
fi
grep -q "watchdog trips 1" "$work/daemon.log" || { echo "FAIL: summary" >&2; cat "$work/daemon.log" >&2; exit 1; }
echo "PASS"
