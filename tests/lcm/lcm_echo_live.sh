#!/usr/bin/env bash
# gpmpc-lcm-echo live, over UDP multicast inside a private network
# namespace: the echo listens with --json --count 8; lcm_log_probe
# publishes one round of the four sample messages every 0.1 s until the
# echo has printed its 8 lines and exited (at most 100 rounds); then
# check_lcm_echo.py checks every line field by field. A second echo with
# --channel and --duration shows only that channel and stops on time.
# Usage: lcm_echo_live.sh ECHO LCM_LOG_PROBE CHECKER
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
echo_tool="$1" probe="$2" checker="$3"
count=8

# publish_until_exited PID: a round of samples every 0.1 s while PID runs.
publish_until_exited() {
  local i
  for ((i = 0; i < 100; i++)); do
    kill -0 "$1" 2>/dev/null || return 0
    "$probe" publish "$url" 1 || fail "lcm_log_probe publish failed"
    sleep 0.1
  done
  fail "the echo did not stop after --count $count within 100 rounds"
}

"$echo_tool" --lcm-url "$url" --json --count "$count" --duration 60 >"$work_dir/live.jsonl" 2>"$work_dir/live.err" &
echo_pid=$!
pids+=("$echo_pid")
publish_until_exited "$echo_pid"
wait "$echo_pid" || fail "the echo exited with $?: $(cat "$work_dir/live.err")"
python3 "$checker" live "$work_dir/live.jsonl" "$count" || fail "live output differs (above)"

"$echo_tool" --lcm-url "$url" --channel 'SKILL_.*' --count 2 --duration 30 >"$work_dir/skill.txt" 2>&1 &
echo_pid=$!
pids+=("$echo_pid")
publish_until_exited "$echo_pid"
wait "$echo_pid" || fail "the --channel echo exited with $?"
[ "$(wc -l <"$work_dir/skill.txt")" = 2 ] || fail "--channel SKILL_.* --count 2: $(cat "$work_dir/skill.txt")"
grep -qv '^SKILL_COMMAND skill_command_t utime=1700000000119000 seq=5 request_id=1700000000120000 action=1 skill="reach-right" path="/var/lib/gpmpc/skills/reach-right.gpskill" mac=<zero>$' \
  "$work_dir/skill.txt" && fail "--channel SKILL_.*: unexpected lines: $(cat "$work_dir/skill.txt")"

# --duration alone ends a quiet echo.
"$echo_tool" --lcm-url "$url" --duration 0.5 >"$work_dir/quiet.txt" || fail "a quiet echo exited with $?"
[ ! -s "$work_dir/quiet.txt" ] || fail "a quiet bus printed: $(cat "$work_dir/quiet.txt")"
echo "ok   gpmpc-lcm-echo live: --count, --channel, --duration"
