#!/usr/bin/env bash
# gpmpc-sim with the real gpmpc-daemon over UDP multicast, inside a private
# network namespace (tools/lcm-netns), on the built-in planar-joint skill:
#   1. lockstep closed loop: one accepted command per state, nothing
#      ignored, and two runs give byte-identical CSV logs;
#   2. watchdog: in realtime, stopping the daemon makes the sim's damped
#      hold engage within its command timeout (counted in published states
#      after the last state the daemon answered).
# Every process runs under `timeout`; the script kills what it started.
# Usage: sim_daemon_closed_loop.sh GPMPC_SIM GPMPC_DAEMON
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
sim="$1"
daemon="$2"
stop() {  # pid: SIGTERM, then wait for it; returns its exit status (0 on a clean stop)
  kill -TERM "$1" 2>/dev/null || true
  local status=0
  wait "$1" 2>/dev/null || status=$?
  return "$status"
}

# --- 1. lockstep closed loop, twice -------------------------------------------
run_lockstep() {  # $1: tag
  timeout 90 "$sim" --mode lockstep --lcm-url "$url" --duration 1.0 --max-wait 30 \
    --log-csv "$work_dir/$1.csv" > "$work_dir/$1.summary" 2> "$work_dir/$1.log" &
  local sim_pid=$!
  pids+=("$sim_pid")
  timeout 90 "$daemon" --lockstep --lcm-url "$url" > "$work_dir/$1.daemon" 2>&1 &
  local daemon_pid=$!
  pids+=("$daemon_pid")
  wait "$sim_pid" || fail "lockstep run $1: gpmpc-sim exited with $? ($(cat "$work_dir/$1.log"))"
  stop "$daemon_pid" || fail "lockstep run $1: gpmpc-daemon exited with $? on SIGTERM ($(tail -3 "$work_dir/$1.daemon"))"
}
run_lockstep first
run_lockstep second
[ "$(summary_value "$work_dir/first.summary" commands_accepted)" = 100 ] ||
  fail "lockstep: commands_accepted is not 100"
for cause in decode_failure wrong_joint_count non_finite_torque stale; do
  [ "$(summary_value "$work_dir/first.summary" "ignored_$cause")" = 0 ] ||
    fail "lockstep: commands ignored as $cause"
done
cmp -s "$work_dir/first.csv" "$work_dir/second.csv" ||
  fail "lockstep closed loop: the two runs' logs differ"
echo "ok lockstep closed loop: 100 steps, two runs byte-identical"

# --- 2. watchdog: stop the daemon ----------------------------------------------
# The daemon first, and the simulator once the daemon's start-up (GP
# training, schedules, warm-up; much longer in sanitizer builds) is over
# and its loop runs: the sim's 3 s must cover the daemon answering, then
# the hold after it stops.
timeout 90 "$daemon" --lcm-url "$url" > "$work_dir/rt.daemon" 2>&1 &
daemon_pid=$!
pids+=("$daemon_pid")
wait_for_line "$work_dir/rt.daemon" "status on" 60 || fail "realtime run: gpmpc-daemon did not start"
timeout 90 "$sim" --mode realtime --lcm-url "$url" --duration 3.0 --command-timeout 0.05 \
  --log-csv "$work_dir/rt.csv" > "$work_dir/rt.summary" 2> "$work_dir/rt.log" &
sim_pid=$!
pids+=("$sim_pid")
sleep 1.5
stop "$daemon_pid" || fail "realtime run: gpmpc-daemon exited with $? on SIGTERM ($(tail -3 "$work_dir/rt.daemon"))"
wait "$sim_pid" || fail "realtime run: gpmpc-sim exited with $? ($(cat "$work_dir/rt.log"))"
last_answered=$(summary_value "$work_dir/rt.summary" last_accepted_state_seq)
[ "$last_answered" -ge 1 ] || fail "watchdog: the daemon's commands were never accepted"
awk -F, -v last="$last_answered" 'NR > 2 && $2 <= last && $3 % 2 == 0 { found = 1 }
  END { exit found ? 0 : 1 }' "$work_dir/rt.csv" ||
  fail "watchdog: the daemon never released the start-up hold"
first_hold=$(awk -F, -v last="$last_answered" \
  'NR > 1 && $2 > last && $3 % 2 == 1 { print $2; exit }' "$work_dir/rt.csv")
[ -n "$first_hold" ] || fail "watchdog: no damped hold after the daemon stopped"
# Nominally 7 (the answer is taken in at the next period, then the 50 ms
# timeout must be exceeded); two periods of scheduling slack.
delay_states=$((first_hold - last_answered))
[ "$delay_states" -le 9 ] ||
  fail "watchdog: hold engaged $delay_states states after the last answered state"
awk -F, -v first="$first_hold" 'NR > 1 && $2 >= first && $3 % 2 == 0 { exit 1 }' \
  "$work_dir/rt.csv" || fail "watchdog: the hold did not last until the end"
echo "ok watchdog: daemon stopped, hold engaged $delay_states states after its last answer" \
  "(max_hold_delay_s $(summary_value "$work_dir/rt.summary" max_hold_delay_s))"
