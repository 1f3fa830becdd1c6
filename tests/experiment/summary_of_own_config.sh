#!/usr/bin/env bash
# A configuration file of one's own (base planar-task; its own name,
# horizon, torque limit and weight, a tighter z limit, a shorter duration)
# run in process (gpmpc-experiment planar-task --config) and through
# gpmpc-sim + gpmpc-daemon over LCM in lock-step (tools/run-over-lcm
# --config, inside a private network namespace): both summaries describe
# that configuration, not the built-in planar-task, and their metrics agree
# to 1e-9. A configuration of another base is refused (exit 2).
# Usage: summary_of_own_config.sh BIN_DIR
set -euo pipefail
repo_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="$1"
python="${GPMPC_PYTHON:-/usr/bin/python3}"
[ -x "$python" ] || python=python3

work_dir="$(mktemp -d)"
trap 'rm -rf "$work_dir"' EXIT
fail() { echo "FAIL $*" >&2; exit 1; }

# Every setting differs from the built-in planar-task's (the file says how).
config="$repo_dir/tests/experiment/own-task.toml"

# The settings the summary must report, as Python on s (the summary).
check_summary() {  # summary.json, label
  "$python" - "$1" "$2" <<'PY' || fail "$2: the summary does not describe the configuration"
import json, sys
s = json.load(open(sys.argv[1]))
c = s["controller"]
limits = {l["name"]: l["value"] for l in s["limits"]}
checks = {
    "name": s["experiment"] == "own-task",
    "horizon 45": c["horizon"] == 45,
    "torque limit 30": c["torque_limit_nm"] == [30.0, 30.0],
    "torque weight 0.01": c["torque_weight"] == [0.01, 0.01],
    "z limit 0.65": limits.get("z_min_m") == 0.65,
    "z violated": s["max_violation"]["z_min_m"] >= 0.15 - 1e-9,
    "torque within 30": s["max_abs_tau"] <= 30.0 + 1e-9,
}
bad = [k for k, ok in checks.items() if not ok]
if bad:
    print(sys.argv[2] + ": wrong " + ", ".join(bad), file=sys.stderr)
    sys.exit(1)
PY
  echo "ok $2: the summary reports the configuration's name, controller and limits"
}

"$bin/gpmpc-experiment" planar-task --config "$config" --out "$work_dir/in-process" --no-plot 2> "$work_dir/in-process.err" ||
  { cat "$work_dir/in-process.err" >&2; fail "in-process run of the configuration"; }
grep -q "warning: .*output z" "$work_dir/in-process.err" || { cat "$work_dir/in-process.err" >&2; fail "no warning of the start below the z limit"; }
check_summary "$work_dir/in-process/summary.json" in-process

"$repo_dir/tools/run-over-lcm" --config "$config" --mode lockstep --out "$work_dir/lockstep" --no-plot --bin "$bin" ||
  fail "lock-step run of the configuration over LCM"
check_summary "$work_dir/lockstep/summary.json" lock-step
"$python" "$repo_dir/tools/experiment/compare_summaries.py" "$work_dir/in-process/summary.json" \
  "$work_dir/lockstep/summary.json" --abs 1e-9 --rel 0 --require max_violation --require rmse_pos_m ||
  fail "lock-step over LCM differs from the in-process run"
echo "ok lock-step over LCM equals the in-process run of the configuration to 1e-9"

status=0
"$bin/gpmpc-experiment" planar-joint --config "$config" --out "$work_dir/wrong" --no-plot 2> "$work_dir/wrong.err" || status=$?
[ "$status" = 2 ] || { cat "$work_dir/wrong.err" >&2; fail "planar-joint --config of a planar-task file exited with $status, not 2"; }
grep -qF 'base = "planar-task"' "$work_dir/wrong.err" || { cat "$work_dir/wrong.err" >&2; fail "the refusal does not name the base"; }
echo "ok a configuration of another base is refused"
