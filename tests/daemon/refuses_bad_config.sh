#!/usr/bin/env bash
# gpmpc-daemon and gpmpc-sim refuse an invalid configuration file as
# programs: exit code 2 within a few seconds, one error
# naming the file, the line and the key, and nothing of a start: no effective
# configuration, no trained skill, no LCM. The URL is memq:// so that a
# program that wrongly went on would still send nothing off the process.
# Usage: refuses_bad_config.sh GPMPC_DAEMON GPMPC_SIM
set -euo pipefail
daemon="$1"
sim="$2"
work_dir="$(mktemp -d)"
trap 'rm -rf "$work_dir"' EXIT
fail() { echo "FAIL $*" >&2; exit 1; }

# case name, expected text in the error, file contents
check() {
  local name="$1" expected="$2" contents="$3"
  local file="$work_dir/$name.toml"
  printf '%s\n' "$contents" > "$file"
  for program in daemon sim; do
    local binary=$daemon want=2
    [ "$program" = sim ] && binary=$sim
    local status=0
    timeout 20 "$binary" --config "$file" --lcm-url memq:// > "$work_dir/out" 2>&1 || status=$?
    [ "$status" = "$want" ] || { cat "$work_dir/out" >&2; fail "$name: gpmpc-$program exited with $status, not $want"; }
    grep -qF "$name.toml:" "$work_dir/out" || { cat "$work_dir/out" >&2; fail "$name: gpmpc-$program's error does not name the file"; }
    grep -qF -- "$expected" "$work_dir/out" || { cat "$work_dir/out" >&2; fail "$name: gpmpc-$program's error does not say '$expected'"; }
    if grep -qE 'effective configuration|GPs trained|LCM (udpm|memq)' "$work_dir/out"; then
      cat "$work_dir/out" >&2
      fail "$name: gpmpc-$program went on after the error"
    fi
    [ "$(grep -c 'error' "$work_dir/out")" = 1 ] || { cat "$work_dir/out" >&2; fail "$name: not exactly one error line"; }
  done
  echo "ok $name: both programs refuse it: $(grep -m1 error "$work_dir/out" | sed 's/.*\] //')"
}

check out-of-range "skill.horizon" 'config_version = 1
[skill]
base = "planar-joint"
horizon = -3'
check wrong-type "skill.period_s" 'config_version = 1
[skill]
base = "planar-joint"
period_s = "fast"'
check unknown-key "skill.horizn" 'config_version = 1
[skill]
base = "planar-joint"
horizn = 20'
check missing-version "config_version" '[skill]
base = "planar-joint"'
check not-toml "not valid TOML" 'this is = = not TOML ['
check missing-demonstrations "no-such-demos.csv" 'config_version = 1
[skill]
base = "lasa-wam4"
[demonstrations]
file = "no-such-demos.csv"'
check unbuilt-horizon "N = 30 and 2 outputs; built: 2 joints with 2 outputs: N = 20, 45 or 90" 'config_version = 1
[skill]
base = "planar-task"
horizon = 30'

# --print-config refuses it too, with the same message, and prints no TOML.
status=0
"$daemon" --config "$work_dir/unbuilt-horizon.toml" --print-config > "$work_dir/out" 2>&1 || status=$?
[ "$status" = 2 ] || { cat "$work_dir/out" >&2; fail "unbuilt-horizon: --print-config exited with $status, not 2"; }
grep -qF "unbuilt-horizon.toml:4: skill.horizon" "$work_dir/out" && grep -qF "N = 20, 45 or 90" "$work_dir/out" ||
  { cat "$work_dir/out" >&2; fail "unbuilt-horizon: --print-config does not name file:line, key and the built shapes"; }
! grep -q '^\[skill\]' "$work_dir/out" || { cat "$work_dir/out" >&2; fail "unbuilt-horizon: --print-config printed a configuration"; }
echo "ok --print-config refuses an unbuilt horizon"

# A start outside a limit loads, with a warning: on stderr with
# --print-config (stdout stays TOML that loads again), and in the daemon's
# start-up log.
printf '%s\n' 'config_version = 1' '[skill]' 'base = "planar-task"' '[skill.outputs]' 'max = [0.3, inf]' \
  > "$work_dir/start-outside.toml"
"$daemon" --config "$work_dir/start-outside.toml" --print-config > "$work_dir/printed.toml" 2> "$work_dir/err" ||
  { cat "$work_dir/err" >&2; fail "start-outside: --print-config failed"; }
grep -qF "warning: $work_dir/start-outside.toml: the start state's output y" "$work_dir/err" ||
  { cat "$work_dir/err" >&2; fail "start-outside: --print-config gave no warning on stderr"; }
"$daemon" --config "$work_dir/printed.toml" --print-config > /dev/null 2>&1 ||
  fail "start-outside: the printed configuration does not load"
status=0
timeout 5 "$daemon" --config "$work_dir/start-outside.toml" --lcm-url memq:// > "$work_dir/out" 2>&1 || status=$?
[ "$status" = 124 ] || { cat "$work_dir/out" >&2; fail "start-outside: the daemon exited with $status instead of running"; }
grep -q "warn.*start-outside.toml: the start state's output y = .* is above \[skill.outputs\] max\[0\] = 0.3 m" "$work_dir/out" ||
  { cat "$work_dir/out" >&2; fail "start-outside: the daemon's log has no warning"; }
echo "ok a start outside the limits is warned about at load"

echo "ok both programs refuse every invalid configuration before starting"
