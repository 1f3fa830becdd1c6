#!/usr/bin/env bash
# docs/own-skill/make_example_demos.py, run into a fresh folder, writes the
# committed reach-demos.csv and trace-demos.csv byte for byte, and they stay
# small. Skips (77) where no python3 with numpy is found.
set -euo pipefail
dir=$1
python=""
for candidate in python3 /usr/bin/python3; do
  if command -v "$candidate" >/dev/null && "$candidate" -c "import numpy" 2>/dev/null; then
    python=$candidate
    break
  fi
done
if [[ -z $python ]]; then
  echo "SKIP: no python3 with numpy"
  exit 77
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$python" "$dir/make_example_demos.py" "$out"
for csv in reach-demos.csv trace-demos.csv; do
  cmp "$dir/$csv" "$out/$csv"
done
total=$(($(stat -c %s "$dir/reach-demos.csv") + $(stat -c %s "$dir/trace-demos.csv")))
if ((total >= 200000)); then
  echo "the example CSVs are $total bytes together, expected < 200 KB" >&2
  exit 1
fi
echo "reproduced, $total bytes"
