#!/usr/bin/env bash
# One combination of a sweep names a demonstration file that is not there:
# the plan warns about it and keeps it, the run fails (tried twice), the
# others complete, and gpmpc-sweep run (exit 1) and collect both report it
# with the experiment's own error.
# Usage: sweep_failing_run.sh BIN_DIR
source "$(dirname "${BASH_SOURCE[0]}")/sweep_test_support.sh" "$@"

# Three demos of a small arc in the dataset's units, ending at the goal.
"$python" - > arc.csv <<'PY'
import math
print("demo,time_s,x,y")
for d in range(3):
    for k in range(41):
        s = 1.0 - k / 40.0
        print(f"{d},{0.05 * k * (1.0 + 0.1 * d)},{-20.0 * s},{5.0 * math.sin(3.0 * s) + d}")
PY
cp arc.csv arc-copy.csv
cat > base.toml <<'TOML'
config_version = 1
[skill]
base = "lasa-wam4"
[demonstrations]
file = "arc.csv"
lasa_run = "zero-torque-cost"
TOML
cat > files.toml <<'TOML'
sweep_version = 1
[sweep]
base = "base.toml"
[[axis]]
name = "demos"
key = "demonstrations.file"
values = ["arc.csv", "missing.csv", "arc-copy.csv"]
[[axis]]
name = "observer"
key = "demonstrations.observer"
values = [true, false]
TOML

"$bin/gpmpc-sweep" plan files.toml --out sweep > plan.txt 2> plan.log || { cat plan.log; fail "the plan"; }
[ "$(wc -l < plan.txt)" -eq 6 ] || fail "the plan has $(wc -l < plan.txt) runs, expected 6 (the missing file's kept)"
grep -q "warning: run demos-missing.csv+observer-true will fail on this machine:.*missing.csv" plan.log ||
  { cat plan.log; fail "the plan does not warn about the missing file"; }

# The retry: parallel is asked for two attempts.
"$bin/gpmpc-sweep" run files.toml --out sweep --dry-run > dry.txt 2>&1
grep -q "'--retries' '2'" dry.txt || { cat dry.txt; fail "no retry in the parallel command"; }

set +e
"$bin/gpmpc-sweep" run files.toml --out sweep --jobs 2 > run.log 2>&1
status=$?
set -e
[ "$status" -eq 1 ] || { cat run.log; fail "a sweep with a failed run exits $status, expected 1"; }
grep -q "4 of 6 runs finished, 2 failed, 0 not run" run.log || { cat run.log; fail "the count of failed runs"; }
grep -q "run demos-missing.csv+observer-false failed (exit 2, tried twice)" run.log ||
  { cat run.log; fail "the failed run is not reported"; }
grep -q "missing.csv" run.log || fail "the report does not give the run's error"
for id in demos-arc.csv+observer-true demos-arc.csv+observer-false demos-arc-copy.csv+observer-true \
          demos-arc-copy.csv+observer-false; do
  [ -f "sweep/runs/$id/summary.json" ] || { cat run.log; fail "$id did not complete"; }
done
[ ! -f "sweep/runs/demos-missing.csv+observer-true/summary.json" ] || fail "the failed run has a summary"
# The copies of one file give one result.
"$python" "$compare" --abs 0 --rel 0 --skip config \
  "sweep/runs/demos-arc.csv+observer-true/summary.json" "sweep/runs/demos-arc-copy.csv+observer-true/summary.json" \
  > cmp.txt || { cat cmp.txt; fail "the same demonstrations gave different runs"; }

"$bin/gpmpc-sweep" collect sweep --no-plot > collect.log 2>&1 || { cat collect.log; fail "collect"; }
grep -q "4 of 6 runs have a summary" collect.log || { cat collect.log; fail "collect's count"; }
grep -q "| missing.csv | true | failed (exit 2) |" sweep/results.md || { cat sweep/results.md; fail "results.md row"; }
grep -q "^- \`demos-missing.csv+observer-true\`: failed (exit 2): .*missing.csv" sweep/results.md ||
  { cat sweep/results.md; fail "results.md does not give the failed run's error"; }
grep -q '^demos-missing.csv+observer-false,failed (exit 2),missing.csv,false,' sweep/results.csv ||
  { head -5 sweep/results.csv; fail "results.csv row of the failed run"; }
echo "ok: the missing file's runs failed and were reported; the other 4 completed"
