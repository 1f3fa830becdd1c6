#!/usr/bin/env bash
# The walkthrough of docs/own-skill.md, as a newcomer runs it: every
# ```sh block of the document, in order, in one shell inside a private
# network namespace, from a folder that looks like the project's (build/,
# docs/ and tools/ linked in), so that the commands are run exactly as
# written. Then what the document promises of the result:
#   - the skill file and the recording exist, the recording holds three
#     demonstrations, and a skill was trained from it;
#   - the daemon refused exactly the one bad request, carried out the
#     others, and the largest torque change at a switch stayed within the
#     2 N·m step;
#   - the last run's arm ends at the demonstrations' end pose.
# Usage: own_skill_walkthrough.sh BUILD_DIR
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
build_dir="$1"
doc="$repo_dir/docs/own-skill.md"

ln -s "$build_dir" "$work_dir/build"
ln -s "$repo_dir/docs" "$work_dir/docs"
ln -s "$repo_dir/tools" "$work_dir/tools"
awk '/^```sh$/ { inside = 1; next } /^```$/ { inside = 0; next } inside { print }' "$doc" > "$work_dir/walkthrough.sh"
[ "$(grep -c 'gpmpc-skill' "$work_dir/walkthrough.sh")" -ge 8 ] || fail "the document's command blocks were not found"

(cd "$work_dir" && timeout 400 bash -euo pipefail walkthrough.sh > walkthrough.out 2>&1) ||
  fail "the walkthrough stopped with $? at: $(tail -5 "$work_dir/walkthrough.out"); daemon: $(tail -5 "$work_dir/daemon.log" 2>/dev/null)"

cd "$work_dir"
for file in reach.gpskill recorded.csv recorded.gpskill run.csv daemon-stats.json; do
  [ -s "$file" ] || fail "the walkthrough did not write $file"
done
grep -q "refused, as it should be" walkthrough.out || fail "the bad request was not refused"
python3 - <<'PY' || fail "the walkthrough's results are not what docs/own-skill.md says"
import csv, json

demos = {}
for row in csv.reader(line for line in open("recorded.csv") if line.strip() and not line.startswith("#")):
    if row[0] == "demo":
        continue
    demos.setdefault(int(row[0]), []).append([float(x) for x in row[1:]])
assert sorted(demos) == [0, 1, 2], f"recorded demos: {sorted(demos)}"
for index, samples in demos.items():
    duration = samples[-1][0]
    assert 2.0 < duration < 6.0, f"demo {index} lasts {duration} s"

# The demonstrations' mean end pose, from the example file.
ends = {}
for row in csv.reader(line for line in open("docs/own-skill/reach-demos.csv") if line.strip() and not line.startswith("#")):
    if row[0] == "demo":
        continue
    ends[int(row[0])] = [float(x) for x in row[2:]]
goal = [sum(e[j] for e in ends.values()) / len(ends) for j in range(2)]
last = list(csv.DictReader(open("run.csv")))[-1]
error = max(abs(float(last["q1"]) - goal[0]), abs(float(last["q2"]) - goal[1]))
assert error < 0.05, f"the last run ends {error} rad from the demonstrations' end pose {goal}"

stats = json.load(open("daemon-stats.json"))["skills"]
assert stats["refused"] == 1, stats
assert stats["loaded"] == 3, stats
assert stats["active"] == "reach-recorded", stats
assert stats["switches"] == 7, stats  # three starts and stops, the last start
step = stats["switch_torque_step_nm"]
assert stats["torque_change_nm"]["max_at_switch"] <= step + 1e-9, stats
print(f"recorded demos: {[round(s[-1][0], 3) for s in demos.values()]} s; end error {error:.4f} rad; "
      f"largest torque change: {stats['torque_change_nm']['max_at_switch']:.3f} N·m at switches, "
      f"{stats['torque_change_nm']['max_ordinary']:.3f} N·m at ordinary steps")
PY
echo "own_skill_walkthrough: ok"
