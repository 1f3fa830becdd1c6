# Sourced by test scripts: a work folder, $work_dir, removed on exit after
# the pids listed in `pids` are killed, and fail MESSAGE.
work_dir="$(mktemp -d)"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  rm -rf "$work_dir"
}
trap cleanup EXIT
fail() { echo "FAIL $*" >&2; exit 1; }
