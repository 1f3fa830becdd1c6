#!/usr/bin/env bash
# A small sweep (planar-joint and planar-task, two model errors, observer
# off and on: 8 runs) run with one job and with two gives the same
# summaries, every figure but the timing bit for bit, and each equals the
# same configuration run by hand with gpmpc-experiment (without the huge
# pages gpmpc-sweep gives its runs). The Slurm script
# the plan writes runs one task and skips it once it has finished; a sweep
# file the configuration's reader refuses ends the plan with exit 2 and
# the sweep file's line.
# Usage: sweep_jobs_identical.sh BIN_DIR
source "$(dirname "${BASH_SOURCE[0]}")/sweep_test_support.sh" "$@"

cp "$repo_dir/tests/sweep/small-planar.toml" small.toml

"$bin/gpmpc-sweep" plan small.toml --out one > plan.txt
[ "$(wc -l < plan.txt)" -eq 8 ] || fail "the plan prints $(wc -l < plan.txt) command lines, expected 8"
grep -q "planar-task --config config.toml" plan.txt || fail "no planar-task run in the plan"

"$bin/gpmpc-sweep" run small.toml --out one --jobs 1 > one.log 2>&1 || { cat one.log; fail "--jobs 1"; }
"$bin/gpmpc-sweep" run small.toml --out two --jobs 2 > two.log 2>&1 || { cat two.log; fail "--jobs 2"; }
grep -q "8 of 8 runs finished" two.log || { cat two.log; fail "not every run finished with --jobs 2"; }

# Two jobs at once really ran: some run started before another ended.
"$python" - two/joblog <<'PY' || fail "--jobs 2 never ran two runs at once"
import sys
rows = [l.split("\t") for l in open(sys.argv[1]).read().splitlines()[1:]]
spans = [(float(r[2]), float(r[2]) + float(r[3])) for r in rows]
sys.exit(0 if any(a[0] < b[0] < a[1] for a in spans for b in spans if a is not b) else 1)
PY

count=0
for run in one/runs/*/; do
  id="$(basename "$run")"
  [ -f "$run/summary.json" ] || fail "$id: no summary with --jobs 1"
  [ -f "two/runs/$id/summary.json" ] || fail "$id: no summary with --jobs 2"
  "$python" "$compare" "$run/summary.json" "two/runs/$id/summary.json" --abs 0 --rel 0 > cmp.txt ||
    { cat cmp.txt; fail "$id: the summaries of --jobs 1 and --jobs 2 differ"; }
  count=$((count + 1))
done
[ "$count" -eq 8 ] || fail "$count run folders, expected 8"
# Not only equal numbers: the same keys, the same text but the timing.
"$python" - one/runs two/runs <<'PY' || fail "the summaries' texts differ beyond the timing"
import json, os, sys
timing = {"step_us", "step_cpu_us", "step_parts_us", "setup_s", "run_s"}
def strip(t):
    if isinstance(t, dict): return {k: strip(v) for k, v in t.items() if k not in timing}
    if isinstance(t, list): return [strip(v) for v in t]
    return t
for run in sorted(os.listdir(sys.argv[1])):
    a, b = (json.load(open(os.path.join(d, run, "summary.json"))) for d in sys.argv[1:3])
    if strip(a) != strip(b): sys.exit(f"{run}: differs")
PY

# One run by hand: the same configuration, the same figures.
id="experiment-planar-task+model_error-0.3+observer-true"
mkdir by-hand
cp "one/runs/$id/config.toml" by-hand/config.toml
(cd by-hand && env -u GLIBC_TUNABLES "$bin/gpmpc-experiment" planar-task --config config.toml --out . --no-plot > run.log 2>&1) ||
  fail "the run by hand failed"
"$python" "$compare" by-hand/summary.json "one/runs/$id/summary.json" --abs 0 --rel 0 > cmp.txt ||
  { cat cmp.txt; fail "the sweep's run differs from the same configuration run by hand"; }

# The Slurm array script, without Slurm: task 3 runs line 3, then skips it.
"$bin/gpmpc-sweep" plan small.toml --out slurm > /dev/null 2>&1
SLURM_ARRAY_TASK_ID=3 bash slurm/slurm.sh > task.log 2>&1 || { cat task.log; fail "slurm.sh task 3"; }
third="$(run_folder slurm 3)"
[ -f "$third/summary.json" ] || fail "slurm.sh task 3 wrote no summary in $third"
[ "$(find slurm/runs -name summary.json | wc -l)" -eq 1 ] || fail "slurm.sh task 3 ran more than its run"
SLURM_ARRAY_TASK_ID=3 bash slurm/slurm.sh > again.log 2>&1
grep -q "finished before" again.log || { cat again.log; fail "slurm.sh ran a finished task again"; }

# collect: one row per run, the axes as columns, a plot per headline metric.
"$bin/gpmpc-sweep" collect two > collect.log 2>&1 || { cat collect.log; fail "collect"; }
[ "$(tail -n +2 two/results.csv | wc -l)" -eq 8 ] || fail "results.csv has no row per run"
head -1 two/results.csv | grep -q "^id,status,experiment,model_error,observer," || fail "results.csv's columns"
grep -q "| planar-task | 0.3 | true | ok |" two/results.md || fail "results.md has no row for a run"
[ -f two/plots/max_abs_tau.png ] || fail "collect drew no plot"

# A value the configuration refuses: exit 2, the sweep file's line.
printf 'sweep_version = 1\n[sweep]\nbase = "builtin:planar-joint"\n[[axis]]\nkey = "skill.horizon"\nvalues = [20, 33]\n' > bad.toml
set +e
"$bin/gpmpc-sweep" plan bad.toml --out bad > bad.log 2>&1
status=$?
set -e
[ "$status" -eq 2 ] || { cat bad.log; fail "a refused value exits $status, expected 2"; }
grep -q "bad.toml:4: axis horizon: run horizon-33" bad.log || { cat bad.log; fail "the error does not name the axis"; }
[ ! -e bad ] || fail "a refused sweep left a folder"
echo "ok: 8 runs, --jobs 1 and 2 identical, equal to a run by hand; slurm.sh; collect; a refused value"
