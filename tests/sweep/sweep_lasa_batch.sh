#!/usr/bin/env bash
# Two LASA shapes × the paper's five settings × observer on/off as a sweep
# (20 runs, two jobs) against the serial batch runner on the same shapes
# (`gpmpc-experiment lasa --shape A --shape B`): collect regroups the runs
# into per-shape summaries equal to the serial ones in every figure but
# the timing, and writes the same table.md but for its timing column.
# Skipped (exit 77) without the dataset.
# Usage: sweep_lasa_batch.sh BIN_DIR LASA_DIR
set -euo pipefail
export GPMPC_LASA_DIR="$2"
shapes=(Angle GShape)
for s in "${shapes[@]}"; do
  [ -f "$GPMPC_LASA_DIR/$s.mat" ] || { echo "SKIP: the LASA dataset is not at $GPMPC_LASA_DIR"; exit 77; }
done
source "$(dirname "${BASH_SOURCE[0]}")/sweep_test_support.sh" "$@"

cat > two-shapes.toml <<TOML
sweep_version = 1
[sweep]
base = "$repo_dir/config/lasa-gshape.toml"
[[axis]]
name = "shape"
key = "demonstrations.lasa_shape"
values = ["${shapes[0]}", "${shapes[1]}"]
[[axis]]
name = "setting"
key = "demonstrations.lasa_run"
values = ["zero-torque-cost", "torque-cost", "torque-cost-vel10", "constrained-default", "constrained-vel100"]
[[axis]]
name = "observer"
key = "demonstrations.observer"
values = [true, false]
TOML

"$bin/gpmpc-sweep" run two-shapes.toml --out sweep --jobs 2 > sweep.log 2>&1 || { cat sweep.log; fail "the sweep"; }
"$bin/gpmpc-sweep" collect sweep --no-plot > collect.log 2>&1 || { cat collect.log; fail "collect"; }
grep -q "the LASA batch of 2 shapes" collect.log || { cat collect.log; fail "collect wrote no LASA batch"; }
"$bin/gpmpc-experiment" lasa --shape "${shapes[0]}" --shape "${shapes[1]}" --out serial --no-plot > serial.log 2>&1 ||
  { tail -20 serial.log; fail "the serial runner"; }

for s in "${shapes[@]}"; do
  "$python" "$compare" "serial/$s/summary.json" "sweep/lasa/$s/summary.json" --abs 0 --rel 0 > cmp.txt ||
    { cat cmp.txt; fail "$s: the regrouped summary differs from the serial one"; }
done
"$python" "$compare" serial/summary.json sweep/lasa/summary.json --abs 0 --rel 0 > cmp.txt ||
  { cat cmp.txt; fail "the all-shapes summaries differ"; }
# Beyond the numbers: the same keys and texts, timing aside.
"$python" - serial sweep/lasa "${shapes[@]}" <<'PY' || fail "the summaries' texts differ beyond the timing"
import json, sys
timing = {"step_us", "step_cpu_us"}
def strip(t):
    if isinstance(t, dict): return {k: strip(v) for k, v in t.items() if k not in timing}
    if isinstance(t, list): return [strip(v) for v in t]
    return t
serial, sweep, shapes = sys.argv[1], sys.argv[2], sys.argv[3:]
for name in [f"{s}/summary.json" for s in shapes] + ["summary.json"]:
    a, b = (strip(json.load(open(f"{d}/{name}"))) for d in (serial, sweep))
    if a != b:
        sys.exit(f"{name}: {sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))}")
PY
# table.md: the same text once the step-time column (a measurement) is out.
"$python" - serial/table.md sweep/lasa/table.md <<'PY' || fail "the tables differ"
import sys
def without_timing(path):
    out, column = [], None
    for line in open(path).read().splitlines():
        cells = line.split("|")
        if line.startswith("| shape |") and any("p99" in c for c in cells):
            column = next(i for i, c in enumerate(cells) if "p99" in c)
        elif not line.startswith("|"):
            column = None
        if column is not None and line.startswith("|"):
            cells = cells[:column] + cells[column + 1:]
        out.append("|".join(cells))
    return out
a, b = without_timing(sys.argv[1]), without_timing(sys.argv[2])
for x, y in zip(a, b):
    if x != y: sys.exit(f"serial: {x}\nsweep:  {y}")
if len(a) != len(b): sys.exit("the tables differ in length")
PY
echo "ok: ${shapes[*]}: 20 runs regrouped equal the serial batch runner's summaries and table"
