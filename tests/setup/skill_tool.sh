#!/usr/bin/env bash
# gpmpc-skill as a program: train writes a skill file and says so on
# stderr, refuses to overwrite it without --force (leaving it as it was),
# info prints the skill's name, arm and a verified checksum, as text and as
# JSON, and refuses a file that is not a skill file with exit code 2.
# Usage: skill_tool.sh GPMPC_SKILL CONFIG_DIR
set -euo pipefail
skill="$1"
config_dir="$2"
source "$(dirname "$0")/../support/test_work_folder.sh"

# A short planar-joint skill, quick to train.
sed 's/^duration_s = .*/duration_s = 1.0/' "$config_dir/planar-joint.toml" > "$work_dir/short.toml"
out="$work_dir/short.gpskill"

timeout 120 "$skill" train "$work_dir/short.toml" --out "$out" 2> "$work_dir/train.err" ||
  { status=$?; cat "$work_dir/train.err" >&2; fail "train exited with $status"; }
[ -s "$out" ] || fail "train wrote no file"
for line in "read " "trained " "schedules built" "written $out"; do
  grep -qF "gpmpc-skill: $line" "$work_dir/train.err" || { cat "$work_dir/train.err" >&2; fail "train said no '$line'"; }
done

before="$(md5sum < "$out")"
status=0
timeout 120 "$skill" train "$work_dir/short.toml" --out "$out" 2> "$work_dir/again.err" || status=$?
[ "$status" = 2 ] || fail "train over an existing file exited with $status, not 2"
grep -qF "exists already" "$work_dir/again.err" || { cat "$work_dir/again.err" >&2; fail "train did not say the file exists"; }
[ "$(md5sum < "$out")" = "$before" ] || fail "train without --force changed the existing file"
timeout 120 "$skill" train "$work_dir/short.toml" --out "$out" --force 2> /dev/null || fail "train --force failed"

timeout 60 "$skill" info "$out" > "$work_dir/info.txt" || fail "info exited with $?"
grep -qE '^skill +planar-joint$' "$work_dir/info.txt" || { cat "$work_dir/info.txt" >&2; fail "info did not print the name"; }
grep -qE '^arm +planar2, 2 joints$' "$work_dir/info.txt" || { cat "$work_dir/info.txt" >&2; fail "info did not print the arm"; }
grep -qF "(verified)" "$work_dir/info.txt" || fail "info did not say the checksum was verified"

timeout 60 "$skill" info --json "$out" > "$work_dir/info.json" || fail "info --json exited with $?"
python3 - "$work_dir/info.json" <<'PY' || fail "info --json is not the expected JSON"
import json, sys
info = json.load(open(sys.argv[1]))
assert info["name"] == "planar-joint", info["name"]
assert info["checksum_verified"] is True
assert info["format_version"] == 2
assert info["outputs"] == 2 and info["steps"] == 101, (info["outputs"], info["steps"])
PY

status=0
timeout 60 "$skill" info "$work_dir/short.toml" 2> "$work_dir/bad.err" || status=$?
[ "$status" = 2 ] || fail "info on a TOML file exited with $status, not 2"
grep -qF "is not a skill file" "$work_dir/bad.err" || { cat "$work_dir/bad.err" >&2; fail "info did not say why"; }
echo "gpmpc-skill: train, overwrite refusal, info and its refusal as expected"
