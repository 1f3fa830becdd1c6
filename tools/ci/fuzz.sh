#!/usr/bin/env bash
# The bounded fuzz job: runs each libFuzzer target of fuzz/ (clang, ASan and
# UBSan, GPMPC_FUZZ=ON) for SECONDS (default 60) from its committed seeds
# (fuzz/corpus/<target>/, config/ for the configuration target too, and
# the skill files of fuzz/corpus/skill-file/ for skill-payload), JOBS
# targets at a time. Fails if any target finds a crash, a leak, undefined
# behaviour, a timeout or an out-of-memory input; the input that did it is
# kept in <build>/artifacts/<target>/.
#
# Usage: tools/ci/fuzz.sh [SECONDS] [TARGET...]
#   tools/ci/fuzz.sh                  every target, 60 s each
#   tools/ci/fuzz.sh 3600 config      one target for an hour
# Targets: arm-state arm-command config demonstrations-csv skill-file
# skill-payload skill-request, and
# demonstrations-mat, which runs only when named: Debian's libmatio 1.5.23
# hangs within seconds on crafted inputs (fuzz/README.md, "Known issues").
# New inputs that add coverage accumulate in <build>/corpus/<target>/
# from run to run; merge the useful ones into fuzz/corpus/ by hand
# (`-merge=1`, fuzz/README.md).
#
# Environment: JOBS (default 2) for the build and the number of targets run
# at once. GPMPC_FUZZ_BUILD_DIR names a tree configured with GPMPC_FUZZ=ON
# to build the targets in (for instance a clang tree under the sanitizers
# that also runs the suite); unset, the job configures its own,
# build-fuzz/ (-O1: the build dominates a short run).
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-60}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(arm-state arm-command config demonstrations-csv skill-file skill-payload skill-request)
fi
jobs=${JOBS:-2}

./tools/install-deps.sh

if [ -n "${GPMPC_FUZZ_BUILD_DIR:-}" ]; then
  build_dir=$GPMPC_FUZZ_BUILD_DIR
  if ! grep -q '^GPMPC_FUZZ:BOOL=ON$' "$build_dir/CMakeCache.txt" 2>/dev/null; then
    echo "fuzz: $build_dir is not a tree configured with -DGPMPC_FUZZ=ON" >&2
    exit 2
  fi
else
  build_dir=build-fuzz
  # -O1 -g1: the build dominates a short run, and line tables are enough for
  # the reports.
  cmake -S . -B "$build_dir" -DCMAKE_CXX_COMPILER=clang++-14 \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DGPMPC_FUZZ=ON \
    -DGPMPC_BUILD_TESTS=OFF -DGPMPC_BUILD_JAVA_TYPES=OFF
fi
cmake --build "$build_dir" -j"$jobs" --target gpmpc-fuzzers

export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

# One target: its run's exit status goes to a file, so that the targets can
# run side by side and be summarised afterwards.
fuzz_one() {
  local target=$1
  local fuzzer=$build_dir/bin/gpmpc-fuzz-$target
  local seeds=(fuzz/corpus/"$target")
  [ "$target" = config ] && seeds+=(config)
  [ "$target" = skill-payload ] && seeds+=(fuzz/corpus/skill-file)
  local work=$build_dir/corpus/$target artifacts=$build_dir/artifacts/$target
  mkdir -p "$work" "$artifacts"
  echo "+ $fuzzer for ${seconds} s (seeds: ${seeds[*]})"
  # -timeout: one input running 10 s is a hang. -rss_limit_mb: an input
  # that makes a reader allocate without bound is a finding too.
  local status=0
  "$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$artifacts/" "$work" "${seeds[@]}" > "$build_dir/fuzz-$target.log" 2>&1 || status=$?
  echo "$status" > "$build_dir/fuzz-$target.status"
}

running=0
for target in "${targets[@]}"; do
  rm -f "$build_dir/fuzz-$target.status"
  fuzz_one "$target" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n
    running=$((running - 1))
  fi
done
wait

failed=()
summary=()
for target in "${targets[@]}"; do
  log=$build_dir/fuzz-$target.log
  if [ "$(cat "$build_dir/fuzz-$target.status" 2>/dev/null)" = 0 ]; then
    status=ok
  else
    status=FAILED
    failed+=("$target")
    tail -n 60 "$log"
  fi
  # The last status line: "#<runs> DONE cov: <edges> ft: <features> corp: <inputs>/<size> ...".
  done_line=$(grep -E '^#[0-9]+[[:space:]]+(DONE|INITED)' "$log" | tail -n 1 || true)
  execs=$(sed -nE 's/^stat::number_of_executed_units: *([0-9]+)/\1/p' "$log" | tail -n 1)
  cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$done_line")
  corp=$(sed -nE 's/.* corp: ([0-9]+\/[0-9A-Za-z]+).*/\1/p' <<<"$done_line")
  summary+=("$(printf '%-20s %-7s executions %-10s coverage(edges) %-6s corpus %s' \
    "$target" "$status" "${execs:-?}" "${cov:-?}" "${corp:-?}")")
done

echo "fuzz: ${seconds} s per target, ${jobs} at a time"
printf '  %s\n' "${summary[@]}"
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: findings in ${failed[*]} (inputs in $build_dir/artifacts/)" >&2
  exit 1
fi
