#!/usr/bin/env bash
# The example skills of one's own run in process without a subcommand
# (gpmpc-experiment --config FILE): docs/own-skill/reach.toml (base
# "demonstrations", joint space), docs/own-skill/trace.toml (the same in
# 2-D task space) and docs/own-arm/three-link-arm.toml (base
# "joint-waypoints" on an arm file). Each summary has the keys a planar
# configuration's has and describes its configuration; its tracking
# figures against the reference (the demonstrations' mean, the waypoint
# path) are finite and within bounds measured on these runs. A planar
# subcommand refuses such a file (exit 2) and names how to run it.
# Usage: own_skills_in_process.sh BIN_DIR
set -euo pipefail
repo_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="$1"
python="${GPMPC_PYTHON:-/usr/bin/python3}"
[ -x "$python" ] || python=python3

work_dir="$(mktemp -d)"
trap 'rm -rf "$work_dir"' EXIT
fail() { echo "FAIL $*" >&2; exit 1; }

# The plot only where matplotlib is (the summary does not need it).
plot=--no-plot
"$python" -c "import matplotlib" 2> /dev/null && plot=

run() {  # label, configuration file
  "$bin/gpmpc-experiment" --config "$2" --out "$work_dir/$1" $plot > "$work_dir/$1.out" 2> "$work_dir/$1.err" ||
    { cat "$work_dir/$1.err" >&2; fail "$1: gpmpc-experiment --config $2"; }
  grep -q "step .* / " "$work_dir/$1.err" || { cat "$work_dir/$1.err" >&2; fail "$1: no progress lines"; }
  grep -q "RMSE" "$work_dir/$1.err" || { cat "$work_dir/$1.err" >&2; fail "$1: no headline"; }
  [ -s "$work_dir/$1/log.csv" ] || fail "$1: no log.csv"
  if [ -z "$plot" ]; then
    ls "$work_dir/$1"/*.png > /dev/null 2>&1 || fail "$1: no plot"
  fi
}

# check_summary summary.json label base name horizon space bounds(JSON):
# the keys summary_of_own_config.sh asks of an own configuration, the
# configuration's name, base and horizon, every figure finite, and the
# tracking figures within the bounds ({"metric path": bound}).
check_summary() {
  "$python" - "$@" <<'PY' || fail "$2: the summary"
import json, math, sys
path, label, base, name, horizon, space, bounds = sys.argv[1:8]
s = json.load(open(path))
c = s["controller"]
problems = []
for key in ["experiment", "base", "config", "controller", "simulator", "limits", "max_violation", "max_abs_tau",
            "observer", "step_us", "steps", "reference", "fallback_steps", "relaxed_steps"]:
    if key not in s:
        problems.append("no " + key)
for key in ["horizon", "torque_limit_nm", "torque_weight"]:
    if key not in c:
        problems.append("no controller." + key)
if problems:
    sys.exit(label + ": " + ", ".join(problems))
checks = {
    "name": s["experiment"] == name,
    "base": s["base"] == base,
    "horizon": c["horizon"] == int(horizon),
    "limits as a list of name/value": all("name" in l and "value" in l for l in s["limits"]),
    "tracking key of the space": ("rmse_pos_m" if space == "task" else "rmse_rad") in s,
    "torque within its limit": s["max_abs_tau"] <= min(c["torque_limit_nm"]) + 1e-9,
    "no fallback": s["fallback_steps"] == 0,
}
def at(p):
    v = s
    for part in p.split("."):
        v = v[part]
    return v
for p, bound in json.loads(bounds).items():
    v = at(p)
    print("%s: %s = %.6g (bound %g)" % (label, p, v, bound))
    checks[p + " finite"] = math.isfinite(v)
    checks[p + " < %g" % bound] = v < bound
bad = [k for k, ok in checks.items() if not ok]
if bad:
    sys.exit(label + ": wrong " + ", ".join(bad))
PY
  echo "ok $2: the summary describes the configuration; its tracking is within bounds"
}

# The bounds: the figures measured on these runs (in the comments) with
# about 40 % of margin. The controller's model is 10 % heavier than the arm
# and has no offset correction, so a gravity offset of about 10 mrad (or
# 10 mm at the trace's end) stays at rest; the torque bound is below the
# planar arm's 40 N m actuator limit (never clipped).
run reach "$repo_dir/docs/own-skill/reach.toml"
# Measured: rmse q1 0.00842, q2 0.01042 rad; max error 0.01361, 0.02131 rad; max |tau| 21.9 N m.
check_summary "$work_dir/reach/summary.json" reach demonstrations reach 20 joint \
  '{"rmse_rad.all.q1": 0.012, "rmse_rad.all.q2": 0.015, "max_err_rad.all.q1": 0.02,
    "max_err_rad.all.q2": 0.03, "max_abs_tau": 30}'

run trace "$repo_dir/docs/own-skill/trace.toml"
# Measured: rmse 3.94 mm (both outputs), max error y 1.36 mm, z 10.87 mm (at the end); max |tau| 20.9 N m.
check_summary "$work_dir/trace/summary.json" trace demonstrations trace 20 task \
  '{"rmse_pos_m.norm": 0.0055, "max_err_pos_m.y": 0.002, "max_err_pos_m.z": 0.015, "max_abs_tau": 30}'

run three-link "$repo_dir/docs/own-arm/three-link-arm.toml"
# Measured: rmse q1 0.00348, q2 0.0333, q3 0.00653 rad (q2 lags in the loose sweep, noise std 0.3 rad);
# max |tau| 11.4 N m (limits 60, 60, 30 N m).
check_summary "$work_dir/three-link/summary.json" three-link joint-waypoints reach-and-sweep 20 joint \
  '{"rmse_rad.all.q1": 0.005, "rmse_rad.all.q2": 0.047, "rmse_rad.all.q3": 0.0092, "max_abs_tau": 16}'

# A planar subcommand refuses such a file, naming its base and how to run it.
status=0
"$bin/gpmpc-experiment" planar-joint --config "$repo_dir/docs/own-skill/reach.toml" --out "$work_dir/wrong" \
  --no-plot 2> "$work_dir/wrong.err" || status=$?
[ "$status" = 2 ] || { cat "$work_dir/wrong.err" >&2; fail "planar-joint --config reach.toml exited with $status, not 2"; }
grep -qF 'base = "demonstrations"' "$work_dir/wrong.err" && grep -qF 'gpmpc-experiment --config' "$work_dir/wrong.err" ||
  { cat "$work_dir/wrong.err" >&2; fail "the refusal does not name the base and the way to run it"; }
echo "ok a planar subcommand refuses a demonstrations configuration"

# Without a subcommand, the LASA base is refused (exit 2), naming the base
# and its own subcommand; a planar configuration runs as with its base's.
"$python" - > "$work_dir/arc.csv" <<'PY'
import math
print("demo,time_s,x,y")
for d in range(3):
    for k in range(41):
        s = 1.0 - k / 40.0
        print(f"{d},{0.05 * k * (1.0 + 0.1 * d)},{-20.0 * s},{5.0 * math.sin(3.0 * s) + d}")
PY
printf 'config_version = 1\n[skill]\nbase = "lasa-wam4"\n[demonstrations]\nfile = "arc.csv"\n' > "$work_dir/lasa.toml"
status=0
"$bin/gpmpc-experiment" --config "$work_dir/lasa.toml" --out "$work_dir/lasa" --no-plot 2> "$work_dir/lasa.err" || status=$?
[ "$status" = 2 ] || { cat "$work_dir/lasa.err" >&2; fail "--config of a lasa-wam4 file exited with $status, not 2"; }
grep -qF 'base = "lasa-wam4"' "$work_dir/lasa.err" && grep -qF 'gpmpc-experiment lasa --config' "$work_dir/lasa.err" ||
  { cat "$work_dir/lasa.err" >&2; fail "the refusal of lasa-wam4 does not name the base and its subcommand"; }
echo "ok --config refuses the LASA base, naming it"

own_task="$repo_dir/tests/experiment/own-task.toml"
"$bin/gpmpc-experiment" --config "$own_task" --out "$work_dir/task-top" --no-plot 2> /dev/null || fail "--config own-task.toml"
"$bin/gpmpc-experiment" planar-task --config "$own_task" --out "$work_dir/task-sub" --no-plot 2> /dev/null ||
  fail "planar-task --config own-task.toml"
"$python" "$repo_dir/tools/experiment/compare_summaries.py" "$work_dir/task-top/summary.json" \
  "$work_dir/task-sub/summary.json" --abs 0 --rel 0 --require rmse_pos_m > "$work_dir/cmp.txt" ||
  { cat "$work_dir/cmp.txt" >&2; fail "--config of a planar-task file differs from planar-task --config"; }
echo "ok --config of a planar configuration equals its base's subcommand"
