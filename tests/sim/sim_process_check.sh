#!/usr/bin/env bash
# gpmpc-sim as a process, over UDP multicast inside a private network
# namespace (tools/lcm-netns), with sim_command_responder standing in for
# the daemon:
#   1. lockstep: two runs give byte-identical CSV logs, one state per command,
#      each acting from substep 0 (--timing-csv);
#   2. watchdog: in realtime, when the responder stops answering, the damped
#      hold engages within the command timeout plus one period, counted in
#      the sim's own periods from the state that first carried the last
#      command's torque; --timing-csv has a row per state, the answers
#      arriving after their state and acting from substep 1 on, and the
#      summary the latency, delay and wake-up keys;
#   3. lockstep gives up after --max-wait without commands (exit 3), having
#      re-sent its waiting state;
#   4. SIGTERM and SIGINT end a realtime run cleanly, with the summary.
# Steps wait for events (log lines of --verbose, a process's exit), never
# for a fixed time. Every process runs under `timeout`; the script kills
# what it started.
# Usage: sim_process_check.sh GPMPC_SIM SIM_COMMAND_RESPONDER
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
sim="$1"
responder="$2"

# --- 1. lockstep, twice ------------------------------------------------------
run_lockstep() {  # $1: tag
  timeout 60 "$sim" --mode lockstep --lcm-url "$url" --duration 0.5 --max-wait 10 \
    --log-csv "$work_dir/$1.csv" --timing-csv "$work_dir/$1.timing" > "$work_dir/$1.summary" 2> "$work_dir/$1.log" &
  local sim_pid=$!
  pids+=("$sim_pid")
  timeout 60 "$responder" "$url" -1 50 > "$work_dir/$1.responder" &
  local responder_pid=$!
  pids+=("$responder_pid")
  wait "$sim_pid" || fail "lockstep run $1 exited with $? ($(cat "$work_dir/$1.log"))"
  # Gone before the next run, which it would otherwise answer too.
  kill "$responder_pid" 2>/dev/null || true
  wait "$responder_pid" 2>/dev/null || true
}
run_lockstep first
run_lockstep second
rows=$(($(wc -l < "$work_dir/first.csv") - 1))
[ "$rows" -eq 51 ] || fail "lockstep: $rows states logged, expected 51 (0 .. 0.5 s)"
[ "$(summary_value "$work_dir/first.summary" commands_accepted)" = 50 ] ||
  fail "lockstep: commands_accepted is not 50"
awk -F, 'NR > 1 && $3 != 4 { exit 1 }' "$work_dir/first.csv" ||
  fail "lockstep: a state without exactly FLAG_LOCK_STEP"
cmp -s "$work_dir/first.csv" "$work_dir/second.csv" ||
  fail "lockstep: the two runs' logs differ"
awk -F, 'NR == 1 && $0 != "seq,publish_ns,first_answer_ns,applied_substep" { exit 1 }
  NR > 1 && ($1 != NR - 2 || $2 <= 0) { exit 1 }
  NR > 1 && NR < 52 && ($3 < $2 || $4 != 0) { exit 1 }
  END { if (NR != 52) exit 1 }' "$work_dir/first.timing" ||
  fail "lockstep: --timing-csv is not 51 rows of states answered from substep 0"
[ "$(summary_value "$work_dir/first.summary" command_delay_substeps_max)" = 0 ] ||
  fail "lockstep: a command acted after substep 0"
echo "ok lockstep: 51 states, two runs byte-identical, every command from substep 0"

# --- 2. watchdog: the responder stops, the hold engages ----------------------
answers=40
timeout_s=0.05
# The realtime run ends on SIGTERM once the hold is seen; --duration only
# bounds it should that never come.
timeout 90 "$sim" --mode realtime --lcm-url "$url" --duration 60 --command-timeout "$timeout_s" \
  --verbose --log-csv "$work_dir/rt.csv" --timing-csv "$work_dir/rt.timing" \
  > "$work_dir/rt.summary" 2> "$work_dir/rt.log" &
sim_pid=$!
pids+=("$sim_pid")
# The first loop cycle holds (no command yet) and --verbose says so; the
# answers start after it, so that they release a hold. (Waiting on the
# start-up line instead would let an answer to state 0 pre-empt the hold.)
wait_for_line "$work_dir/rt.log" "damped hold engaged at seq" 60 ||
  fail "realtime run: gpmpc-sim did not start ($(cat "$work_dir/rt.log"))"
# It exits once it has sent its last answer (RUN_S only bounds it).
timeout 90 "$responder" "$url" "$answers" 60 > "$work_dir/rt.responder" &
responder_pid=$!
pids+=("$responder_pid")
wait "$responder_pid" || fail "responder exited with $?"
answered=$(summary_value "$work_dir/rt.responder" answered)
last_answered=$(awk '$1 == "last_answered_seq:" { print $2 }' "$work_dir/rt.responder")
[ "$answered" = "$answers" ] || fail "watchdog: the responder answered $answered states"
# Then the hold on a state after the last answer, and the sim is stopped.
holds_after() {  # the first hold change logged after state $1 is an engagement
  awk -v last="$1" '/damped hold engaged at seq/ && $NF > last { found = 1 }
    END { exit found ? 0 : 1 }' "$work_dir/rt.log"
}
for ((i = 0; i < 600; i++)); do  # 30 s
  holds_after "$last_answered" && break
  sleep 0.05
done
holds_after "$last_answered" || fail "watchdog: no damped hold after the commands stopped"
kill -TERM "$sim_pid"
wait "$sim_pid" || fail "realtime run exited with $? ($(cat "$work_dir/rt.log"))"
accepted=$(summary_value "$work_dir/rt.summary" commands_accepted)
last_accepted=$(summary_value "$work_dir/rt.summary" last_accepted_state_seq)
# Most answers come within the K = 3 recent states (a timing condition on
# the responder: this test runs alone, RUN_SERIAL, and asks for half).
[ "$accepted" -ge $((answers / 2)) ] || fail "watchdog: only $accepted commands accepted"
# The row whose torque is the last accepted command's, computed as the
# responder does from the state it answered: the state of the cycle that
# took that command in (columns t_s, seq, flags, q1, q2, qd1, qd2, tau1, tau2).
taken_in=$(awk -F, -v k="$last_accepted" '
  NR > 1 && $2 == k { t1 = 20 * (0.5 - $4) - 3 * $6; t2 = 20 * (0.5 - $5) - 3 * $7; have = 1; next }
  function near(a, b) { return (a - b < 1e-9 && b - a < 1e-9) }
  have && $2 > k && $3 % 2 == 0 && near($8, t1) && near($9, t2) { print $2; exit }' "$work_dir/rt.csv")
[ -n "$taken_in" ] || fail "watchdog: no state carries the torque of the command for state $last_accepted"
first_hold=$(awk -F, -v j="$taken_in" 'NR > 1 && $2 > j && $3 % 2 == 1 { print $2; exit }' "$work_dir/rt.csv")
[ -n "$first_hold" ] || fail "watchdog: no damped hold after the commands stopped"
# The hold comes at the first cycle more than the timeout after the
# command was taken in. Every release point is at least a period after the
# previous cycle's wake-up (late cycles re-anchor later, never earlier), so
# the cycle timeout/period + 1 after the taking-in one is past the timeout
# however late each woke: a bound in the sim's own periods, not in time.
max_delay=$(awk -v t="$timeout_s" 'BEGIN { printf "%d", t / 0.01 + 0.5 + 1 }')
delay_states=$((first_hold - taken_in))
[ "$delay_states" -le "$max_delay" ] ||
  fail "watchdog: hold engaged $delay_states periods after the last command was taken in (state $taken_in), over $max_delay"
# Released while the commands came: a state without the hold flag exists
# between the start and the last answer.
awk -F, -v last="$last_accepted" 'NR > 2 && $2 <= last && $3 % 2 == 0 { found = 1 }
  END { exit found ? 0 : 1 }' "$work_dir/rt.csv" ||
  fail "watchdog: the hold never released while commands came"
[ "$(summary_value "$work_dir/rt.summary" hold_engagements)" -ge 2 ] ||
  fail "watchdog: expected a hold at the start and one when the commands stopped"
[ "$(summary_value "$work_dir/rt.summary" stopped_by)" = SIGTERM ] ||
  fail "watchdog: the realtime run did not end on the SIGTERM"
# Per-state timing: one row per state, in order, 10 ms apart or more; an
# answer arrives after its state and acts from substep 1 or later.
published=$(summary_value "$work_dir/rt.summary" states_published)
awk -F, -v n="$published" 'NR > 1 && $1 != NR - 2 { exit 1 }
  NR > 2 && $2 - previous < 9000000 { exit 1 }
  NR > 1 { previous = $2 }
  NR > 1 && $3 >= 0 && ($3 < $2 || ($4 >= 0 && $4 < 1)) { exit 1 }
  NR > 1 && $4 >= 0 { applied++ }
  END { if (NR - 1 != n || applied < 1) exit 1 }' "$work_dir/rt.timing" ||
  fail "realtime: --timing-csv rows disagree with the states published ($published) or the delay model"
for key in command_latency_p50_us command_latency_p99_us command_latency_max_us command_delay_substeps_p50 \
  command_delay_substeps_max wake_lateness_p50_us wake_lateness_p99_us wake_lateness_max_us; do
  value=$(summary_value "$work_dir/rt.summary" "$key")
  [[ "$value" =~ ^[0-9.]+$ ]] || fail "realtime: summary $key is '$value'"
done
[ "$(summary_value "$work_dir/rt.summary" command_delay_substeps_p50)" -ge 1 ] ||
  fail "realtime: a command acted in the substep it arrived in"
[ "$(summary_value "$work_dir/rt.summary" timing_rows_dropped)" = 0 ] || fail "realtime: timing rows dropped"
echo "ok realtime timing: command latency p50 $(summary_value "$work_dir/rt.summary" command_latency_p50_us) us," \
  "delay p50 $(summary_value "$work_dir/rt.summary" command_delay_substeps_p50) substeps," \
  "wake lateness p99 $(summary_value "$work_dir/rt.summary" wake_lateness_p99_us) us"
echo "ok watchdog: hold engaged $delay_states periods after the last command was taken in" \
  "(bound $max_delay; max_hold_delay_s $(summary_value "$work_dir/rt.summary" max_hold_delay_s))"

# --- 3. lockstep without commands gives up -----------------------------------
set +e
# 1 s leaves room for the re-sends (every 20 ms) on a loaded machine.
timeout 30 "$sim" --mode lockstep --lcm-url "$url" --max-wait 1 \
  > "$work_dir/wait.summary" 2> "$work_dir/wait.log"
rc=$?
set -e
[ "$rc" -eq 3 ] || fail "lockstep --max-wait: exit code $rc, expected 3"
[ "$(summary_value "$work_dir/wait.summary" states_published)" = 1 ] ||
  fail "lockstep --max-wait: more than the initial state published"
[ "$(summary_value "$work_dir/wait.summary" states_republished)" -ge 3 ] ||
  fail "lockstep --max-wait: the waiting state was not re-sent"
echo "ok lockstep gives up after --max-wait"

# --- 4. clean exit on a signal -----------------------------------------------
for signal in TERM INT; do
  timeout 30 "$sim" --mode realtime --lcm-url "$url" --verbose > "$work_dir/sig.summary" \
    2> "$work_dir/sig.log" &
  sim_pid=$!
  pids+=("$sim_pid")
  # The first cycle's hold line comes from the loop, so the handlers are in
  # place (the start-up line comes before they are).
  wait_for_line "$work_dir/sig.log" "damped hold engaged" 20 || fail "SIG$signal: gpmpc-sim did not start"
  kill -s "$signal" "$sim_pid"
  set +e
  wait "$sim_pid"
  rc=$?
  set -e
  [ "$rc" -eq 0 ] || fail "SIG$signal: exit code $rc"
  [ "$(summary_value "$work_dir/sig.summary" stopped_by)" = "SIG$signal" ] ||
    fail "SIG$signal: no summary naming the signal"
done
echo "ok SIGTERM and SIGINT end the run with its summary"
