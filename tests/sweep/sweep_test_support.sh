# Sourced by the sweep tests (tests/sweep/*.sh) with the script's own
# arguments, BIN_DIR first: gives repo_dir, bin, python, compare
# (compare_summaries.py), a work folder made current and removed on exit
# (with the pids in `pids` killed), fail, and run_folder.
set -euo pipefail
repo_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="$1"
python="${GPMPC_PYTHON:-/usr/bin/python3}"
[ -x "$python" ] || python=python3
compare="$repo_dir/tools/experiment/compare_summaries.py"

source "$repo_dir/tests/support/test_work_folder.sh"
# run_folder SWEEP_DIR K: the folder of the plan's K-th run (jobs.tsv's first column).
run_folder() { sed -n "${2}p" "$1/jobs.tsv" | cut -f1; }
cd "$work_dir"
