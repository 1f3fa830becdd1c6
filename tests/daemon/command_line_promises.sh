#!/usr/bin/env bash
# What daemon/README.md, sim/README.md and config/README.md promise of the
# two programs' command lines, observed on the processes (inside a private
# network namespace, tools/lcm-netns):
#   1. gpmpc-daemon --print-config prints TOML that loads again as the same
#      configuration (every built-in and config/planar-*.toml), with the
#      documented [run] defaults;
#   2. --lcm-url and the channel options override a file's [run] section,
#      and only those keys: in --print-config (daemon), in --verbose
#      (sim), and in use: a lock-step closed loop runs on the overriding
#      URL and channels while the file names others;
#   3. --stats-json, after that bounded run and after a short real-time
#      one, holds the documented keys with values that fit the run;
#   4. an LCM URL that cannot be set up (bad address, unknown provider)
#      ends either program at start-up with exit code 1 and a message
#      naming it.
# Steps wait for events (statuses, a process's exit), never for a fixed
# time; every process runs under `timeout`; the script kills what it started.
# Usage: command_line_promises.sh GPMPC_DAEMON GPMPC_SIM DAEMON_STATUS_PROBE
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
daemon="$1"
sim="$2"
probe="$3"
config_dir="$repo_dir/config"

# run_key FILE KEY: the value of KEY in the [run] table of a printed TOML.
run_key() {
  awk -v key="$2" '/^\[/ { in_run = ($0 == "[run]") }
    in_run && $1 == key && $2 == "=" { sub(/^[^=]*= */, ""); sub(/ *#.*$/, ""); print; exit }' "$1"
}
# same_numbers A B: whether two printed numbers are equal (3 and 3.0).
same_numbers() { awk -v a="$1" -v b="$2" 'BEGIN { exit (a + 0 == b + 0) ? 0 : 1 }'; }

# --- 1. --print-config round trip ---------------------------------------------
# The first line names the source; everything after it must come back.
round_trip() {  # tag, then the daemon's configuration options
  local tag="$1"
  shift
  timeout 60 "$daemon" "$@" --print-config > "$work_dir/$tag.toml" 2> "$work_dir/$tag.err" ||
    fail "print-config $tag: exit code $? ($(cat "$work_dir/$tag.err"))"
  grep -q '^\[run\]' "$work_dir/$tag.toml" || fail "print-config $tag: no [run] table"
  timeout 60 "$daemon" --config "$work_dir/$tag.toml" --print-config > "$work_dir/$tag.again.toml" \
    2> "$work_dir/$tag.again.err" || fail "print-config $tag: the printed file does not load ($(cat "$work_dir/$tag.again.err"))"
  head -1 "$work_dir/$tag.again.toml" | grep -qF "(source: $work_dir/$tag.toml)" ||
    fail "print-config $tag: the reprint does not name its source"
  cmp -s <(tail -n +2 "$work_dir/$tag.toml") <(tail -n +2 "$work_dir/$tag.again.toml") || {
    diff <(tail -n +2 "$work_dir/$tag.toml") <(tail -n +2 "$work_dir/$tag.again.toml") >&2 || true
    fail "print-config $tag: loaded again, it prints differently"
  }
}
for builtin in planar-joint planar-task planar-task-vel100; do
  round_trip "builtin-$builtin" --builtin "$builtin"
done
for file in "$config_dir"/planar-*.toml; do
  round_trip "file-$(basename "$file" .toml)" --config "$file"
done
# The defaults of config/README.md's [run] table.
printed="$work_dir/builtin-planar-joint.toml"
[ "$(run_key "$printed" lcm_url)" = '"udpm://239.255.76.67:7667?ttl=0"' ] ||
  fail "print-config: default lcm_url is $(run_key "$printed" lcm_url)"
for pair in state_channel:ARM_STATE command_channel:ARM_COMMAND status_channel:CONTROLLER_STATUS; do
  [ "$(run_key "$printed" "${pair%%:*}")" = "\"${pair#*:}\"" ] ||
    fail "print-config: default ${pair%%:*} is $(run_key "$printed" "${pair%%:*}")"
done
for pair in command_timeout_s:0.05 state_timeout_periods:3 hold_damping_nms:2.0 max_abs_position_rad:100 \
  max_abs_velocity_radps:100 max_time_jump_s:1.0; do
  same_numbers "$(run_key "$printed" "${pair%%:*}")" "${pair#*:}" ||
    fail "print-config: default ${pair%%:*} is $(run_key "$printed" "${pair%%:*}"), expected ${pair#*:}"
done
echo "ok --print-config loads again as itself (3 built-ins, $(ls "$config_dir"/planar-*.toml | wc -l) files)," \
  "[run] with the documented defaults"

# --- 2. [run] overridden on the command line ------------------------------------
# A file whose [run] names another URL (port 7668) and other channels than
# the ones the programs are then told to use.
run_file="$work_dir/run-section.toml"
cat > "$run_file" <<'EOF'
config_version = 1
[skill]
base = "planar-joint"
[run]
lcm_url = "udpm://239.255.76.67:7668?ttl=0"
state_channel = "FILE_STATE"
command_channel = "FILE_COMMAND"
status_channel = "FILE_STATUS"
command_timeout_s = 0.08
hold_damping_nms = 3.0
EOF
overrides=(--lcm-url "$url" --state-channel CLI_STATE --command-channel CLI_COMMAND)

timeout 60 "$daemon" --config "$run_file" --print-config > "$work_dir/file-run.toml" ||
  fail "print-config of the [run] file: exit code $?"
[ "$(run_key "$work_dir/file-run.toml" lcm_url)" = '"udpm://239.255.76.67:7668?ttl=0"' ] &&
  [ "$(run_key "$work_dir/file-run.toml" state_channel)" = '"FILE_STATE"' ] &&
  [ "$(run_key "$work_dir/file-run.toml" status_channel)" = '"FILE_STATUS"' ] ||
  fail "print-config: the file's [run] values do not show"
timeout 60 "$daemon" --config "$run_file" "${overrides[@]}" --status-channel CLI_STATUS --print-config \
  > "$work_dir/cli-run.toml" || fail "print-config with overrides: exit code $?"
for pair in "lcm_url:\"$url\"" 'state_channel:"CLI_STATE"' 'command_channel:"CLI_COMMAND"' \
  'status_channel:"CLI_STATUS"'; do
  [ "$(run_key "$work_dir/cli-run.toml" "${pair%%:*}")" = "${pair#*:}" ] ||
    fail "print-config: --${pair%%:*} did not override [run] (${pair%%:*} = $(run_key "$work_dir/cli-run.toml" "${pair%%:*}"))"
done
# The keys without an option keep the file's values.
same_numbers "$(run_key "$work_dir/cli-run.toml" command_timeout_s)" 0.08 &&
  same_numbers "$(run_key "$work_dir/cli-run.toml" hold_damping_nms)" 3.0 ||
  fail "print-config: an override changed [run] keys it does not name"
# What it printed is the effective configuration: it loads as itself.
timeout 60 "$daemon" --config "$work_dir/cli-run.toml" --print-config > "$work_dir/cli-run.again.toml" ||
  fail "print-config with overrides: the printed file does not load"
cmp -s <(tail -n +2 "$work_dir/cli-run.toml") <(tail -n +2 "$work_dir/cli-run.again.toml") ||
  fail "print-config with overrides: loaded again, it prints differently"

# gpmpc-sim reads the same [run] (--verbose logs it); options override it.
# Lock-step with a short --max-wait: it gives up (exit 3) after its log.
sim_settings() {  # tag, then options
  local tag="$1" status=0
  shift
  timeout 30 "$sim" --config "$run_file" --mode lockstep --max-wait 0.2 --verbose "$@" \
    > "$work_dir/sim-$tag.summary" 2> "$work_dir/sim-$tag.log" || status=$?
  [ "$status" = 3 ] || fail "gpmpc-sim $tag: exit code $status, expected 3 ($(cat "$work_dir/sim-$tag.log"))"
}
sim_settings file
grep -qF "lcm udpm://239.255.76.67:7668?ttl=0; states on FILE_STATE, commands on FILE_COMMAND" "$work_dir/sim-file.log" &&
  grep -qF "command timeout 0.08 s, hold damping 3 N·m·s/rad" "$work_dir/sim-file.log" ||
  fail "gpmpc-sim does not take its settings from the file's [run] ($(cat "$work_dir/sim-file.log"))"
sim_settings cli "${overrides[@]}" --command-timeout 0.05 --hold-damping 2.5
grep -qF "lcm $url; states on CLI_STATE, commands on CLI_COMMAND" "$work_dir/sim-cli.log" &&
  grep -qF "command timeout 0.05 s, hold damping 2.5 N·m·s/rad" "$work_dir/sim-cli.log" ||
  fail "gpmpc-sim's options do not override the file's [run] ($(cat "$work_dir/sim-cli.log"))"

# In use: both programs on the file, told the URL and channels on the
# command line. Were the file's used instead, the sim would hear no
# command and give up (exit 3), and the probe no status.
status="$work_dir/status.txt"
timeout 90 "$probe" "$url" CLI_STATUS "$status" 80 &
pids+=("$!")
timeout 90 "$sim" --config "$run_file" --mode lockstep "${overrides[@]}" --duration 0.5 --max-wait 30 \
  > "$work_dir/loop.summary" 2> "$work_dir/loop.log" &
sim_pid=$!
pids+=("$sim_pid")
timeout 90 "$daemon" --config "$run_file" --lockstep "${overrides[@]}" --status-channel CLI_STATUS \
  --stats-json "$work_dir/lockstep-stats.json" > "$work_dir/loop.daemon" 2>&1 &
daemon_pid=$!
pids+=("$daemon_pid")
wait "$sim_pid" || fail "closed loop on the overrides: gpmpc-sim exited with $? ($(tail -3 "$work_dir/loop.log"))"
[ "$(summary_value "$work_dir/loop.summary" commands_accepted)" = 50 ] ||
  fail "closed loop on the overrides: commands_accepted is not 50"
# The daemon's step on the sim's last state (seq 50), heard on CLI_STATUS.
wait_for_status "$status" 30 '$3 == 50' || fail "closed loop on the overrides: no status on CLI_STATUS for state 50"
kill -TERM "$daemon_pid"
wait "$daemon_pid" || fail "closed loop on the overrides: gpmpc-daemon exited with $? on SIGTERM"
echo "ok [run] overridden by the options, and only the keys they name: printed, logged, and used"

# --- 3. --stats-json -------------------------------------------------------------
# The documented keys (daemon/README.md), with values that fit the run.
check_stats() {  # file, mode, then python conditions on s (the JSON), one per argument
  python3 - "$@" <<'EOF'
import json, sys
path, mode, conditions = sys.argv[1], sys.argv[2], sys.argv[3:]
s = json.load(open(path))
counters = ["steps", "controller_steps", "hold_steps", "commands", "statuses", "overruns", "deadline_misses",
            "missed_release_points", "late_answers", "superseded_states", "timing_rows_dropped",
            "qp_not_optimal", "repetitions", "watchdog_trips", "sessions", "states_republished",
            "republished_answers", "log_records_dropped"]
distributions = ["wake_lateness_us", "compute_us", "decode_us", "step_us", "encode_us", "publish_us"]
causes = ["non_finite", "joint_count", "seq_stale", "seq_duplicate", "seq_replayed", "time_jump", "decode_failure"]
missing = [k for k in ["mode", "trigger", "realtime_scheduling", "period_s", "skill_time_s",
                       "states_rejected"] + distributions + counters if k not in s]
missing += ["states_rejected." + c for c in causes if c not in s.get("states_rejected", {})]
for name in distributions:
    d = s.get(name, {})
    if d.get("count", 0) > 0:
        missing += ["%s.%s" % (name, k) for k in ("p50", "p99", "max", "mean") if k not in d]
if missing:
    sys.exit("%s: missing keys: %s" % (path, ", ".join(missing)))
bad = [k for k in counters if not (isinstance(s[k], int) and s[k] >= 0)]
bad += ["states_rejected." + c for c in causes if not (isinstance(s["states_rejected"][c], int)
                                                        and s["states_rejected"][c] >= 0)]
for name in distributions:
    d = s[name]
    if d["count"] > 0 and not (0 <= d["p50"] <= d["p99"] <= d["max"] and 0 <= d["mean"] <= d["max"]):
        bad.append("%s: p50 %s, p99 %s, max %s, mean %s" % (name, d["p50"], d["p99"], d["max"], d["mean"]))
if s["mode"] != mode:
    bad.append("mode %s, expected %s" % (s["mode"], mode))
if s["period_s"] != 0.01:
    bad.append("period_s %s" % s["period_s"])
if s["steps"] < s["controller_steps"] + s["hold_steps"]:
    bad.append("steps %d fewer than controller %d + hold %d" % (s["steps"], s["controller_steps"], s["hold_steps"]))
bad += [c for c in conditions if not eval(c, {}, {"s": s})]
if bad:
    sys.exit("%s: %s\n%s" % (path, "; ".join(bad), json.dumps(s, indent=1)))
EOF
}
# Lock-step, on states 0 .. 50: one controller step each, skill time from
# the last state's utime, wake-up lateness only for the watchdog's timed
# wake-ups (one per step without a state), nothing rejected, no deadline.
# Stopped after the sim, it may have tripped its watchdog once and held
# since: a command and a compute time per controller or hold step, the
# parts per controller step, a status per step.
check_stats "$work_dir/lockstep-stats.json" lockstep \
  's["controller_steps"] == 51' 's["commands"] == s["controller_steps"] + s["hold_steps"]' \
  's["compute_us"]["count"] == s["commands"]' 's["statuses"] == s["steps"]' \
  's["decode_us"]["count"] == s["controller_steps"]' 's["step_us"]["count"] == s["commands"]' \
  's["watchdog_trips"] <= 1' '(s["hold_steps"] > 0) == (s["watchdog_trips"] == 1)' \
  'abs(s["skill_time_s"] - 0.5) < 1e-9' 's["trigger"] == "state"' \
  's["wake_lateness_us"]["count"] == s["steps"] - s["controller_steps"]' '"note" in s["wake_lateness_us"]' \
  's["deadline_misses"] == 0' 's["wake_lateness_us"].get("max", 0) < 1e6' \
  's["sessions"] == 1' 'sum(s["states_rejected"].values()) == 0' 's["qp_not_optimal"] == 0' \
  's["repetitions"] == 0' 's["realtime_scheduling"] is False' ||
  fail "--stats-json after the lock-step run"

# Real time, no simulator: the daemon waits for a state, stepping every
# period; stopped once 20 of its statuses are heard. Every step was a
# timed wake-up; nothing was computed, no state came.
status="$work_dir/rt-status.txt"
timeout 90 "$probe" "$url" CONTROLLER_STATUS "$status" 80 &
pids+=("$!")
timeout 90 "$daemon" --lcm-url "$url" --stats-json "$work_dir/realtime-stats.json" > "$work_dir/rt.daemon" 2>&1 &
daemon_pid=$!
pids+=("$daemon_pid")
wait_for_status "$status" 60 'NR >= 20' || fail "real-time run: fewer than 20 statuses heard ($(tail -3 "$work_dir/rt.daemon"))"
kill -TERM "$daemon_pid"
wait "$daemon_pid" || fail "real-time run: gpmpc-daemon exited with $? on SIGTERM"
check_stats "$work_dir/realtime-stats.json" realtime \
  's["steps"] >= 20' 's["wake_lateness_us"]["count"] == s["steps"]' 's["controller_steps"] == 0' \
  's["compute_us"]["count"] == 0' 's["commands"] == 0' 's["statuses"] == s["steps"]' 's["sessions"] == 0' \
  's["skill_time_s"] == 0' 'sum(s["states_rejected"].values()) == 0' 's["wake_lateness_us"]["max"] < 1e6' ||
  fail "--stats-json after the real-time run"
echo "ok --stats-json: the documented keys, values that fit a lock-step and a real-time run"

# run_with_lcm_url PROGRAM URL: gpmpc-PROGRAM (daemon or sim) --lcm-url URL;
# its output in bad.out and bad.err, its exit code in $status.
run_with_lcm_url() {
  local binary=$daemon
  [ "$1" = sim ] && binary=$sim
  status=0
  timeout 60 "$binary" --lcm-url "$2" > "$work_dir/bad.out" 2> "$work_dir/bad.err" || status=$?
}

# --- 4. LCM that cannot start: exit code 1 ---------------------------------------
bad_url='udpm://300.1.1.1:7667'
for program in daemon sim; do
  run_with_lcm_url "$program" "$bad_url"
  [ "$status" = 1 ] || fail "gpmpc-$program --lcm-url $bad_url: exit code $status, expected 1"
  # LCM's own reason is on stderr (the address).
  grep -qF 'Bad multicast IP address "300.1.1.1"' "$work_dir/bad.err" ||
    fail "gpmpc-$program --lcm-url $bad_url: no reason on stderr ($(cat "$work_dir/bad.err"))"
  # The program's own error names the URL (the daemon logs it on
  # stdout, the sim on stderr), and no loop started.
  cat "$work_dir/bad.out" "$work_dir/bad.err" | grep -F "$bad_url" | grep -qF "[error]" ||
    fail "gpmpc-$program --lcm-url $bad_url: no error naming the URL"
  if grep -qE 'status on|realtime mode|lockstep mode' "$work_dir/bad.out" "$work_dir/bad.err"; then
    fail "gpmpc-$program --lcm-url $bad_url: went on after the LCM failure"
  fi
done
echo "ok an LCM URL that cannot be set up: both programs exit 1 at start-up, naming it"

# --- 5. A transport the arm is not driven over: exit code 2 ----------------------
# Only udpm:// and memq:// serve control; file:// (which would write a log
# file in place of the bus) and unknown providers are refused before LCM.
for bad_url in 'nosuchprovider://x' "file://$work_dir/overwritten.log?mode=w"; do
  for program in daemon sim; do
    run_with_lcm_url "$program" "$bad_url"
    [ "$status" = 2 ] || fail "gpmpc-$program --lcm-url $bad_url: exit code $status, expected 2"
    cat "$work_dir/bad.out" "$work_dir/bad.err" | grep -F "[error]" | grep -F -- "--lcm-url" |
      grep -qF "expected a udpm:// or memq:// URL" || fail "gpmpc-$program --lcm-url $bad_url: no error saying why"
    [ ! -e "$work_dir/overwritten.log" ] || fail "gpmpc-$program --lcm-url $bad_url: wrote the log file"
  done
done
echo "ok a transport other than udpm:// or memq://: both programs exit 2 before opening it"
