#!/usr/bin/env bash
# The sanitizer job: builds the checked tree under ASan and UBSan with
# clang-14 into build-asan/ (GPMPC_SANITIZE=address,undefined,
# cmake/GpmpcSanitizers.cmake; GPMPC_CHECKED_BUILD: Eigen's runtime
# allocation check and assertions in every translation unit), runs the
# whole CTest suite under it, then a short daemon + simulator lock-step run
# inside tools/lcm-netns, whose leak check at exit (LeakSanitizer) must be
# clean too. Any sanitizer report fails the job.
#
# Usage: tools/ci/sanitizers.sh [BUILD_DIR]    (default build-asan)
# It builds what the suite runs (the target gpmpc-tested: the test binaries
# and the programs the tests start) and, in the same tree (GPMPC_FUZZ), the
# fuzz targets, so that the fuzz job (tools/ci/fuzz.sh with
# GPMPC_FUZZ_BUILD_DIR=build-asan, as .ci/run runs it) compiles nothing
# again. Clang rather than GCC: it compiles this code about twice as fast
# under the sanitizers, and libFuzzer is clang's.
#
# Environment: JOBS (default 2) for the build and CTest. For a time-boxed
# run, GPMPC_SANITIZE_TARGETS (space-separated) builds only those targets
# and GPMPC_SANITIZE_LABELS (a `ctest -L` regex) runs only those tests.
# Unset (as in .ci/run), the whole suite and the fuzz targets are built, and
# the whole suite is run.
set -euo pipefail
cd "$(dirname "$0")/../.."
build_dir=${1:-build-asan}
jobs=${JOBS:-2}

./tools/install-deps.sh

# halt_on_error: the first report ends the process, so it fails its test
# instead of leaving a log line in a passing one.
export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=report_objects=1

# A tree configured otherwise (another build, or this job's before it
# moved from GCC and make to clang and Ninja) cannot be reconfigured with
# another compiler and generator; say so rather than fail inside CMake.
cache=$build_dir/CMakeCache.txt
if [ -f "$cache" ] && ! { grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$' "$cache" &&
  grep -q '^CMAKE_CXX_COMPILER:[A-Z]*=.*clang++-14$' "$cache"; }; then
  echo "sanitizers: $build_dir/ is configured with another compiler or generator than clang-14 and Ninja;" \
    "remove it, or name another folder" >&2
  exit 2
fi

# Optimised as the real build is; -g1 (line tables only) is enough for the
# reports' stack traces and much cheaper to compile than full debug
# information on the Eigen templates.
# The soak test runs half a minute here instead of two (tests/fault/CMakeLists.txt
# says why that loses nothing the sanitizers check).
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1" \
  -DGPMPC_SANITIZE=address,undefined -DGPMPC_FUZZ=ON -DGPMPC_CHECKED_BUILD=ON -DGPMPC_SOAK_MINUTES=0.5
read -r -d "" -a targets <<< "${GPMPC_SANITIZE_TARGETS:-gpmpc-tested gpmpc-fuzzers}" || true  # every word, across lines
cmake --build "$build_dir" -j"$jobs" --target "${targets[@]}"
ctest_filter=()
if [ -n "${GPMPC_SANITIZE_LABELS:-}" ]; then
  ctest_filter=(-L "$GPMPC_SANITIZE_LABELS")
fi
# A test that times out runs once more (and fails if it times out again):
# LeakSanitizer's check at exit has, rarely, never ended after a SIGTERM on
# this kind of virtual machine (the program spinning, its stop-the-world
# tracer asleep). A sanitizer report or a failed check is not retried.
ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" --repeat after-timeout:2 "${ctest_filter[@]}"

# The system as the README runs it, under the sanitizers: lock-step, so it
# ends by itself (the simulator after 9 s of simulated time, the daemon one
# second after the skill's end), each bounded by timeout in wall time.
echo "+ daemon + simulator lock-step run under ASan/UBSan/LSan"
./tools/lcm-netns bash -c "
  timeout 300 $build_dir/bin/gpmpc-sim --mode lockstep --duration 9 > $build_dir/sanitized-sim.txt &
  sim=\$!
  timeout 300 $build_dir/bin/gpmpc-daemon --lockstep --exit-after 1
  daemon_status=\$?
  wait \$sim
  sim_status=\$?
  echo \"daemon exit \$daemon_status, sim exit \$sim_status\"
  [ \$daemon_status -eq 0 ] && [ \$sim_status -eq 0 ]
"
grep -E '^ *(stopped_by|states_published|commands_accepted|commands_ignored):' "$build_dir/sanitized-sim.txt"
echo "sanitizers: clean"
