#!/usr/bin/env bash
# A sweep killed half-way (the whole process group: gpmpc-sweep, GNU
# parallel and the running experiment, with SIGKILL) and started again
# finishes every run, and runs none of those that had finished again: the
# joblog holds each of them once, and their summaries are the files they
# wrote before the kill. The folder then refuses another plan.
# Usage: sweep_resume.sh BIN_DIR
source "$(dirname "${BASH_SOURCE[0]}")/sweep_test_support.sh" "$@"

# 16 runs of about 0.3 s each, one at a time: 5 s in all.
cat > resume.toml <<'TOML'
sweep_version = 1
[sweep]
base = "builtin:planar-joint"
[[axis]]
name = "model_error"
key = "skill.model_error.relative_error"
values = [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35]
[[axis]]
name = "observer"
key = "skill.observer.enabled"
values = [false, true]
TOML

setsid "$bin/gpmpc-sweep" run resume.toml --out sweep --jobs 1 > first.log 2>&1 &
leader=$!
# Wait (at most 60 s) for 4 finished runs, then kill everything at once.
for _ in $(seq 600); do
  [ -f sweep/joblog ] && [ "$(tail -n +2 sweep/joblog | wc -l)" -ge 4 ] && break
  sleep 0.1
done
kill -KILL -- "-$leader" 2>/dev/null || true
wait "$leader" 2>/dev/null || true
finished_before="$(tail -n +2 sweep/joblog | awk -F'\t' '$7 == 0' | wc -l)"
[ "$finished_before" -ge 4 ] || { cat first.log; fail "only $finished_before runs finished before the kill"; }
[ "$finished_before" -lt 16 ] || fail "every run finished before the kill; the test proves nothing"
# The summaries written before the kill, with their times.
tail -n +2 sweep/joblog | awk -F'\t' '$7 == 0 {print $1}' | sort -n > seq-before.txt
for seq in $(cat seq-before.txt); do
  dir="$(run_folder sweep "$seq")"
  stat -c '%n %.9Y' "$dir/summary.json" >> stamps-before.txt
done

"$bin/gpmpc-sweep" run resume.toml --out sweep --jobs 1 > second.log 2>&1 || { cat second.log; fail "the restart"; }
grep -q "16 runs into .*, $finished_before finished before" second.log || { cat second.log; fail "the restart did not see the finished runs"; }
grep -q "16 of 16 runs finished" second.log || { cat second.log; fail "the restart did not finish the sweep"; }
# Each finished run once in the joblog; none of the earlier ones again.
"$python" - sweep/joblog seq-before.txt <<'PY' || fail "a finished run ran again"
import collections, sys
rows = [l.split("\t") for l in open(sys.argv[1]).read().splitlines()[1:]]
ok = collections.Counter(int(r[0]) for r in rows if r[6] == "0")
before = [int(s) for s in open(sys.argv[2]).read().split()]
assert sorted(ok) == list(range(1, 17)), f"runs finished: {sorted(ok)}"
again = [s for s in before if ok[s] != 1]
assert not again, f"ran again: {again}"
PY
for seq in $(cat seq-before.txt); do
  dir="$(run_folder sweep "$seq")"
  stat -c '%n %.9Y' "$dir/summary.json" >> stamps-after.txt
done
cmp -s stamps-before.txt stamps-after.txt || fail "a summary written before the kill was written again"
[ "$(find sweep/runs -name summary.json | wc -l)" -eq 16 ] || fail "not every run has its summary"

# The same folder with another plan (a value more) is refused, untouched.
sed -i 's/values = \[false, true\]/values = [false, true, false]\nlabels = ["off", "on", "off-again"]/' resume.toml
lines="$(wc -l < sweep/joblog)"
set +e
"$bin/gpmpc-sweep" run resume.toml --out sweep --jobs 1 > third.log 2>&1
status=$?
set -e
[ "$status" -eq 2 ] || { cat third.log; fail "another plan in the same folder exits $status, expected 2"; }
grep -q "holds another plan" third.log || { cat third.log; fail "the refusal does not say why"; }
[ "$(wc -l < sweep/joblog)" -eq "$lines" ] || fail "the refused plan ran runs"
[ ! -e "sweep/runs/model_error-0+observer-on" ] || fail "the refused plan wrote run folders"
echo "ok: killed after $finished_before of 16 runs; the restart ran the other $((16 - finished_before)) only; another plan refused"
