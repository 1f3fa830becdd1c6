#!/usr/bin/env bash
# A sweep over a skill of one's own (tests/sweep/own-skill-reach.toml: the
# base docs/own-skill/reach.toml, two position weights) plans its runs for
# gpmpc-experiment without a subcommand (experiment "config"), with the
# base's demonstration file made absolute, runs both, and each summary
# reports the run's weight and equals the same configuration run by hand.
# A sweep over docs/own-arm/three-link-arm.toml plans its arm file
# absolute the same way.
# Usage: sweep_own_skill.sh BIN_DIR
source "$(dirname "${BASH_SOURCE[0]}")/sweep_test_support.sh" "$@"

sweep="$repo_dir/tests/sweep/own-skill-reach.toml"
"$bin/gpmpc-sweep" plan "$sweep" --out reach > plan.txt || fail "plan of $sweep"
[ "$(wc -l < plan.txt)" -eq 2 ] || { cat plan.txt; fail "the plan prints $(wc -l < plan.txt) command lines, expected 2"; }
grep -q "gpmpc-experiment' --config config.toml" plan.txt || { cat plan.txt; fail "the runs are not gpmpc-experiment --config"; }
demos="$(cd "$repo_dir/docs/own-skill" && pwd)/reach-demos.csv"
for k in 1 2; do
  grep -qF "file = '$demos'" "$(run_folder reach $k)/config.toml" ||
    grep -qF "file = \"$demos\"" "$(run_folder reach $k)/config.toml" ||
    { cat "$(run_folder reach $k)/config.toml"; fail "run $k: the demonstration file is not $demos"; }
done
"$python" - reach/plan.json <<'PY' || fail "plan.json's experiment of the runs"
import json, sys
runs = json.load(open(sys.argv[1]))["runs"]
bad = [r["id"] for r in runs if r["experiment"] != "config"]
sys.exit("experiment not 'config': " + ", ".join(bad) if bad else 0)
PY
echo "ok the sweep over reach.toml plans gpmpc-experiment --config runs with the demonstrations anchored"

"$bin/gpmpc-sweep" run "$sweep" --out reach --jobs 2 > run.log 2>&1 || { cat run.log; fail "the sweep run"; }
grep -q "2 of 2 runs finished" run.log || { cat run.log; fail "not every run finished"; }
for k in 1 2; do
  folder="$(run_folder reach $k)"
  weight=$([ $k = 1 ] && echo 1.0 || echo 4.0)
  "$python" - "$folder/summary.json" "$weight" <<'PY' || fail "run $k: its summary"
import json, math, sys
s = json.load(open(sys.argv[1]))
ok = (s["experiment"] == "reach" and s["base"] == "demonstrations"
      and s["controller"]["position_weight"] == float(sys.argv[2])
      and all(math.isfinite(v) for v in s["rmse_rad"]["all"].values()))
sys.exit(0 if ok else "experiment %s, base %s, position_weight %s" % (
    s["experiment"], s["base"], s["controller"]["position_weight"]))
PY
done
# The weight changes the run.
"$python" "$compare" "$(run_folder reach 1)/summary.json" "$(run_folder reach 2)/summary.json" --abs 0 --rel 0 \
  --require rmse_rad > /dev/null && fail "the two weights gave the same figures"
mkdir by-hand
cp "$(run_folder reach 2)/config.toml" by-hand/config.toml
(cd by-hand && env -u GLIBC_TUNABLES "$bin/gpmpc-experiment" --config config.toml --out . --no-plot > run.log 2>&1) ||
  { cat by-hand/run.log; fail "the run by hand failed"; }
"$python" "$compare" by-hand/summary.json "$(run_folder reach 2)/summary.json" --abs 0 --rel 0 --require rmse_rad \
  > cmp.txt || { cat cmp.txt; fail "the run by hand differs from the sweep's"; }
echo "ok both runs finished; each reports its weight and equals the run by hand"

"$bin/gpmpc-sweep" collect reach --no-plot > collect.log 2>&1 || { cat collect.log; fail "collect"; }
grep -q "| position_weight | status | mean_abs_tau | rmse_rad.all.q1 | rmse_rad.all.q2 |" reach/results.md ||
  { cat reach/results.md; fail "results.md does not head with the mean torque and the whole run's joint RMSE"; }
grep -qE '^\| 4.0 \| ok \| [0-9.]+ \| 0\.0[0-9]+ \|' reach/results.md || { cat reach/results.md; fail "results.md has no row for weight 4"; }
echo "ok collect tables both runs with their whole-run RMSE"

# An arm file relative to the base configuration, planned absolute.
cat > arm-sweep.toml <<TOML
sweep_version = 1
[sweep]
base = "$repo_dir/docs/own-arm/three-link-arm.toml"
[[axis]]
name = "position_weight"
key = "skill.weights.position"
values = [1.0, 2.0]
TOML
"$bin/gpmpc-sweep" plan arm-sweep.toml --out arm > arm-plan.txt || fail "plan of the three-link arm's sweep"
grep -q "gpmpc-experiment' --config config.toml" arm-plan.txt || { cat arm-plan.txt; fail "the arm's runs are not gpmpc-experiment --config"; }
urdf="$(cd "$repo_dir/docs/own-arm" && pwd)/three-link-arm.urdf"
grep -qE "arm = ['\"]$urdf['\"]" "$(run_folder arm 1)/config.toml" ||
  { cat "$(run_folder arm 1)/config.toml"; fail "the arm file is not $urdf"; }
echo "ok the three-link arm's sweep plans its arm file absolute"
