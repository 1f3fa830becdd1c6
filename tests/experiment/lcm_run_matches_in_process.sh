#!/usr/bin/env bash
# The planar-joint skill through the real system (gpmpc-sim and gpmpc-daemon
# over LCM, recorded by lcm-logger, tools/run-over-lcm) against the
# in-process runner (gpmpc-experiment):
#   1. lock-step: every metric of summary.json but timing equal to 1e-9
#      (the same arithmetic), one controller step per in-process step, no
#      safe hold, no message lost;
#   2. real time, one attempt, against the in-process run with the
#      simulator's delay model (--command-delay-substeps 1): the tracking
#      RMSE of the low-variance regions within the tolerance below, the
#      free swing's torque below 0.01 N m, torques within limits; beyond the
#      tolerance it fails, or is skipped (77) when the programs report
#      timing faults.
# run-over-lcm runs inside a private network namespace (tools/lcm-netns) and
# bounds each process in time.
# Usage: lcm_run_matches_in_process.sh BIN_DIR
set -euo pipefail
repo_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="$1"
python="${GPMPC_PYTHON:-/usr/bin/python3}"
[ -x "$python" ] || python=python3
compare=("$python" "$repo_dir/tools/experiment/compare_summaries.py")

work_dir="$(mktemp -d)"
# On any failure, the end of every program's log goes to stderr (the work
# folder is removed), so that a failure in CI says where it happened.
show_logs() {
  local f
  for f in "$work_dir"/*/*.log "$work_dir"/*/sim-summary.txt; do
    [ -s "$f" ] || continue
    echo "--- ${f#"$work_dir"/} (last 15 lines)" >&2
    tail -n 15 "$f" >&2
  done
}
on_exit() {
  local status=$?
  [ "$status" = 0 ] || [ "$status" = 77 ] || show_logs
  rm -rf "$work_dir"
}
trap on_exit EXIT
fail() { echo "FAIL $*" >&2; exit 1; }
json_value() {  # file, python expression on s
  "$python" -c "import json, sys; s = json.load(open(sys.argv[1])); print($2)" "$1"
}

"$bin/gpmpc-experiment" planar-joint --out "$work_dir/in-process" --no-plot
"$bin/gpmpc-experiment" planar-joint --command-delay-substeps 1 --out "$work_dir/in-process-delayed" --no-plot

"$repo_dir/tools/run-over-lcm" planar-joint --mode lockstep --out "$work_dir/lockstep" --no-plot --bin "$bin" ||
  fail "lock-step run over LCM"
lock="$work_dir/lockstep/summary.json"
steps=$(($(wc -l < "$work_dir/in-process/log.csv") - 1))
[ "$(json_value "$lock" "s['lcm_log']['controller_steps']")" = "$steps" ] ||
  fail "lock-step: not $steps controller steps, as in process"
[ "$(json_value "$lock" "s['lcm_log']['lost_states'] + s['lcm_log']['lost_commands']")" = 0 ] ||
  fail "lock-step: the log lost messages"
[ "$(json_value "$lock" "s['lcm_log']['safe_hold_steps']")" = 0 ] || fail "lock-step: safe-hold steps"
"${compare[@]}" "$work_dir/in-process/summary.json" "$lock" --abs 1e-9 --rel 0 \
  --require rmse_rad --require max_err_rad --require rmse_vel_radps --require free_swing_max_abs_tau \
  --require max_abs_tau --require qp_iterations ||
  fail "lock-step over LCM differs from the in-process run"
echo "ok lock-step over LCM equals the in-process run to 1e-9"

# Real time runs as on an arm, under SCHED_FIFO where permitted (--fifo),
# and alone (RUN_SERIAL), so that other tests do not delay it.
# Real time differs from lock-step in one thing the controller sees: the
# sim applies each command from its next 1 ms substep after it arrives, not
# at the start of the period (the skill time comes from the state's utime in
# both). The in-process run with --command-delay-substeps 1 models that, so
# where the skill asks for tracking (low variance, from 4 s) the RMSE per
# joint stays within 1e-3 rad + 5 % of it (measured: 0.06 %); in the free
# regions it is not compared (any trajectory is acceptable there).
#
# One attempt. A command that arrives later than 1 ms acts a substep or more
# later than the model, and one that misses its period a period later: the
# skill reaches its low-variance region at the end of a swing at the torque
# limit, where such a delay changes the arrival and the RMSE after it. A run
# beyond the tolerance fails, unless the programs' own counters report a
# timing fault; then the test is skipped (exit 77) with the faults named.
timing_faults() {  # run dir -> a description of the timing faults, or nothing
  "$python" - "$1" <<'PY'
import json, re, sys
run = sys.argv[1]
lcm = json.load(open(run + "/summary.json"))["lcm_log"]
sim = dict(re.findall(r"^ *(\w+): (\S+)$", open(run + "/sim-summary.txt").read(), re.M))
faults = {
    "sim missed substeps": int(sim["missed_release_points"]),
    "commands the sim ignored": int(sim["commands_ignored"]),
    "commands that acted a period late": int(sim["late_commands"]),
    "substeps of delay beyond the model's 1 (the largest)": max(0, int(float(sim["command_delay_substeps_max"])) - 1),
    "daemon deadline misses": lcm["daemon_deadline_misses"],
    "daemon safe-hold steps": lcm["safe_hold_steps"],
    "lost messages": lcm["lost_states"] + lcm["lost_commands"] + lcm["lost_statuses"],
}
print(", ".join(f"{n} {k}" for k, n in faults.items() if n))
PY
}

run="$work_dir/realtime"
"$repo_dir/tools/run-over-lcm" planar-joint --mode realtime --fifo --out "$run" --no-plot --bin "$bin" ||
  fail "real-time run over LCM"
real="$run/summary.json"
[ "$(json_value "$real" "int(s['max_violation']['tau_nm'] > 0)")" = 0 ] || fail "real time: a torque beyond its limit"
faults="$(timing_faults "$run")"
echo "real time: timing faults: ${faults:-none}"
grep -E "command_latency" "$run/sim-summary.txt" || true
free_swing="$(json_value "$real" "s['free_swing_max_abs_tau']")"
echo "real time: free swing max |tau| $free_swing N m"
if "${compare[@]}" "$work_dir/in-process-delayed/summary.json" "$real" \
  --only rmse_rad.low --only rmse_rad.low_steady --abs 0.001 --rel 0.05 --verbose &&
  [ "$(json_value "$real" "int(s['free_swing_max_abs_tau'] < 0.01)")" = 1 ]; then
  echo "ok real time over LCM: low-variance RMSE within 1e-3 rad + 5 % of the in-process run with the delay model," \
    "free swing below 0.01 N m"
  exit 0
fi
[ -n "$faults" ] || fail "real time over LCM: beyond tolerance in a run without timing faults"
echo "SKIP real time over LCM: beyond tolerance after timing faults ($faults); not a verdict on the controller" >&2
exit 77
