#!/usr/bin/env bash
# gpmpc-lcm-spy without a display: one clear message naming gpmpc-lcm-echo
# and lcm-logger, a non-zero exit, and never Java's HeadlessException.
# Three ways: no DISPLAY nor WAYLAND_DISPLAY (the script stops before Java
# starts), and WAYLAND_DISPLAY only (Java starts, finds no X11 display and
# reports itself headless), and a DISPLAY naming no X server (Java cannot
# connect to it).
# Usage: lcm_spy_headless.sh LAUNCHER
set -euo pipefail
launcher="$1"
work_dir="$(mktemp -d)"
trap 'rm -rf "$work_dir"' EXIT
fail() { echo "FAIL $*" >&2; exit 1; }

check_refusal() {  # NAME ENV...
  local name="$1" status=0
  shift
  env -u DISPLAY -u WAYLAND_DISPLAY "$@" timeout 60 "$launcher" --lcm-url='memq://' \
    >"$work_dir/out" 2>"$work_dir/err" || status=$?
  [ "$status" = 3 ] || fail "$name: exit status $status, expected 3; stderr: $(cat "$work_dir/err")"
  grep -q "HeadlessException" "$work_dir/out" "$work_dir/err" && fail "$name: Java's HeadlessException shows"
  grep -q "Exception in thread\|java.awt.AWTError" "$work_dir/err" && fail "$name: a Java stack trace shows: $(cat "$work_dir/err")"
  grep -q "needs a display" "$work_dir/err" || fail "$name: no 'needs a display': $(cat "$work_dir/err")"
  grep -q "gpmpc-lcm-echo --lcm-url" "$work_dir/err" || fail "$name: does not name gpmpc-lcm-echo live"
  grep -q "gpmpc-lcm-echo --log FILE" "$work_dir/err" || fail "$name: does not name gpmpc-lcm-echo on a log"
  grep -q "lcm-logger" "$work_dir/err" || fail "$name: does not name lcm-logger"
  echo "ok   $name: $(head -1 "$work_dir/err")"
}

check_refusal "no display variable"
check_refusal "WAYLAND_DISPLAY only" WAYLAND_DISPLAY=wayland-gpmpc-test
check_refusal "an X11 display that is not there" DISPLAY=:97
