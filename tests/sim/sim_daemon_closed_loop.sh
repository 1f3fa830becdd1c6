#!/usr/bin/env bash
# gpmpc-sim with the real gpmpc-daemon over UDP multicast, inside a private
# network namespace (tools/lcm-netns), on the built-in planar-joint skill:
#   1. lockstep closed loop: one accepted command per state, nothing
#      ignored, and two runs give byte-identical CSV logs;
#   2. watchdog: in realtime, stopping the daemon makes the sim's damped
#      hold engage within its command timeout (counted in published states
#      after the last state the daemon answered).
# With ENGINE (rk4, the default, or ode) the sim runs on that plant
# (--engine), and its summary must say so.
# Steps wait for events (the daemon's statuses, log lines of the sim's
# --verbose, a process's exit), never for a fixed time. Every process runs
# under `timeout`; the script kills what it started.
# Usage: sim_daemon_closed_loop.sh GPMPC_SIM GPMPC_DAEMON DAEMON_STATUS_PROBE [ENGINE]
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
sim="$1"
daemon="$2"
probe="$3"
engine="${4:-rk4}"
stop() {  # pid: SIGTERM, then wait for it; returns its exit status (0 on a clean stop)
  kill -TERM "$1" 2>/dev/null || true
  local status=0
  wait "$1" 2>/dev/null || status=$?
  return "$status"
}

# --- 1. lockstep closed loop, twice -------------------------------------------
run_lockstep() {  # $1: tag
  timeout 90 "$sim" --mode lockstep --engine "$engine" --lcm-url "$url" --duration 1.0 --max-wait 30 \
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
[ "$(summary_value "$work_dir/first.summary" plant)" = "$engine" ] ||
  fail "lockstep: the sim's summary does not say plant: $engine"
[ "$(summary_value "$work_dir/first.summary" commands_accepted)" = 100 ] ||
  fail "lockstep: commands_accepted is not 100"
for cause in decode_failure wrong_joint_count non_finite_torque stale; do
  [ "$(summary_value "$work_dir/first.summary" "ignored_$cause")" = 0 ] ||
    fail "lockstep: commands ignored as $cause"
done
cmp -s "$work_dir/first.csv" "$work_dir/second.csv" ||
  fail "lockstep closed loop: the two runs' logs differ"
echo "ok lockstep closed loop ($engine plant): 100 steps, two runs byte-identical"

# --- 2. watchdog: stop the daemon ----------------------------------------------
# The daemon's statuses ("step_count mode state_seq skill_time_s flags" per
# line) show when it is up and when it has run the skill on the sim's
# states for a while; then it is stopped, and the sim once its hold is on.
status="$work_dir/status.txt"
timeout 150 "$probe" "$url" CONTROLLER_STATUS "$status" 120 &
pids+=("$!")
timeout 90 "$daemon" --lcm-url "$url" > "$work_dir/rt.daemon" 2>&1 &
daemon_pid=$!
pids+=("$daemon_pid")
# Waiting for state (mode 1): start-up (GP training, schedules, warm-up;
# much longer in sanitizer builds) is over, and the probe hears it.
wait_for_status "$status" 60 '$2 == 1' || fail "realtime run: no status from gpmpc-daemon ($(tail -3 "$work_dir/rt.daemon"))"
# The sim ends on SIGTERM once its hold is seen; --duration only bounds it
# should that never come.
timeout 90 "$sim" --mode realtime --engine "$engine" --lcm-url "$url" --duration 60 --command-timeout 0.05 \
  --verbose --log-csv "$work_dir/rt.csv" > "$work_dir/rt.summary" 2> "$work_dir/rt.log" &
sim_pid=$!
pids+=("$sim_pid")
# Running the skill (mode 2) for 0.3 s of skill time: some 30 states answered.
wait_for_status "$status" 60 '$2 == 2 && $4 >= 0.3' || fail "realtime run: the daemon never ran the skill for 0.3 s"
stop "$daemon_pid" || fail "realtime run: gpmpc-daemon exited with $? on SIGTERM ($(tail -3 "$work_dir/rt.daemon"))"
# No command comes after the daemon's exit, so the first hold the sim logs
# from now on, or one it is already in, is the one after the last answer.
holding() {  # the sim's last logged hold change is an engagement
  awk '/damped hold engaged at seq/ { on = 1 } /hold released at seq/ { on = 0 }
    END { exit on ? 0 : 1 }' "$work_dir/rt.log"
}
for ((i = 0; i < 600; i++)); do  # 30 s
  holding && break
  sleep 0.05
done
holding || fail "watchdog: the sim logged no damped hold after the daemon stopped"
stop "$sim_pid" || fail "realtime run: gpmpc-sim exited with $? ($(cat "$work_dir/rt.log"))"
[ "$(summary_value "$work_dir/rt.summary" stopped_by)" = SIGTERM ] ||
  fail "realtime run: gpmpc-sim did not end on the SIGTERM"
last_answered=$(summary_value "$work_dir/rt.summary" last_accepted_state_seq)
[ "$last_answered" -ge 1 ] || fail "watchdog: the daemon's commands were never accepted"
awk -F, -v last="$last_answered" 'NR > 2 && $2 <= last && $3 % 2 == 0 { found = 1 }
  END { exit found ? 0 : 1 }' "$work_dir/rt.csv" ||
  fail "watchdog: the daemon never released the start-up hold"
first_hold=$(awk -F, -v last="$last_answered" \
  'NR > 1 && $2 > last && $3 % 2 == 1 { print $2; exit }' "$work_dir/rt.csv")
[ -n "$first_hold" ] || fail "watchdog: no damped hold after the daemon stopped"
# A bound in the sim's own periods, not in time: the answer to state k is
# taken in by the cycle publishing k + 3 at the latest (K = 3 recent
# states, older answers are ignored), and the hold comes at the latest
# timeout/period + 1 = 6 cycles after that, however late each cycle woke
# (a late one re-anchors the release points later, never earlier).
delay_states=$((first_hold - last_answered))
[ "$delay_states" -le 9 ] ||
  fail "watchdog: hold engaged $delay_states states after the last answered state"
awk -F, -v first="$first_hold" 'NR > 1 && $2 >= first && $3 % 2 == 0 { exit 1 }' \
  "$work_dir/rt.csv" || fail "watchdog: the hold did not last until the end"
echo "ok watchdog: daemon stopped, hold engaged $delay_states states after its last answer" \
  "(max_hold_delay_s $(summary_value "$work_dir/rt.summary" max_hold_delay_s))"
