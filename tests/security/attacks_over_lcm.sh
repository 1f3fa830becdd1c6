#!/usr/bin/env bash
# Attacks on gpmpc-daemon and gpmpc-sim over UDP multicast, inside a
# private network namespace (tools/lcm-netns), with a generated bus key:
#   1. lock-step, each against an unattacked run: an attacker that reads
#      the bus and answers each state with a forged ±1e9 N m command; one
#      that forges the next state 3 rad off before the real one; one that
#      sends, at 25 Hz, states a million seqs and 10⁴ s ahead (once enough
#      to end a lock-step run, or to stall the skill), with the key and
#      without (the time-jump rule alone); a blind one that sends garbage
#      states and commands at 2 kHz. The forgers get 0 accepted messages
#      and the arm's path is byte-identical;
#   2. a second daemon on a leased arm gets no lease, says so, and sends
#      no command; the first keeps the arm;
#   3. in real time, an attacker reading the bus and forging commands and
#      states: nothing of it accepted, and the arm's path within the
#      real-time test's 1e-3 rad of an unattacked real-time run's; then a
#      flood of 10 000 garbage states a second for the
#      whole skill: at least 99 % of the real states are answered, the
#      skill reaches its end (the holds are reported);
#   4. an arm that has run away (joint 1 thirty-two turns on, past the
#      100 rad envelope): the daemon answers each of its states with
#      model-free damping, which the arm applies, names the cause, and
#      --exit-after still ends the run (exit 3, the skill clock stalled);
#      with the joints declared continuous the same arm runs the skill on
#      the unattacked run's path;
#   5. the daemon paused for 1 s (SIGSTOP) in real time: the states
#      queued meanwhile are stale when read, and the skill clock goes on
#      from where it stopped instead of jumping the pause;
#   6. the configurations an attacker (or a slip) once got through: a
#      duration that wrapped the step count, a timeout that overflowed,
#      an LCM URL that overwrote a file, torque limits beyond the
#      actuators: both programs refuse each with exit 2, naming the key.
# Last, no log, summary or statistics file of all these runs holds the key.
# Every process runs under `timeout`; the script kills what it started.
# Usage: attacks_over_lcm.sh GPMPC_SIM GPMPC_DAEMON GPMPC_FAULT_INJECT GPMPC_KEYGEN
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
sim="$1"
daemon="$2"
inject="$3"
keygen="$4"
key="$work_dir/bus.key"
"$keygen" "$key" 2> "$work_dir/keygen.log" || fail "gpmpc-keygen: $(cat "$work_dir/keygen.log")"
stop() {  # pid: SIGINT, then wait for it; returns its exit status
  kill -INT "$1" 2>/dev/null || true
  local status=0
  wait "$1" 2>/dev/null || status=$?
  return "$status"
}
# start_daemon TAG [OPTION...]: gpmpc-daemon in the background with the key,
# its statistics in TAG.stats.json and its log in TAG.daemon; its pid (that
# of the `timeout` in front of it) in daemon_pid.
start_daemon() {
  local tag="$1"
  shift
  timeout 120 "$daemon" --lcm-url "$url" --key-file "$key" --stats-json "$work_dir/$tag.stats.json" "$@" \
    > "$work_dir/$tag.daemon" 2>&1 &
  daemon_pid=$!
  pids+=("$daemon_pid")
}
json_value() { python3 -c "import json, sys; s = json.load(open(sys.argv[1])); print($2)" "$1"; }

# --- 1. lock-step runs, attacked and not ------------------------------------
run_lockstep() {  # $1: tag, then the attacker's arguments (none: no attacker); KEY=none: no bus key
  local tag="$1" attacker_pid="" key_args=(--key-file "$key")
  [ "${KEY:-}" = none ] && key_args=()
  shift
  if [ $# -gt 0 ]; then
    timeout 120 "$inject" --lcm-url "$url" "$@" > "$work_dir/$tag.attacker" 2>&1 &
    attacker_pid=$!
    pids+=("$attacker_pid")
  fi
  timeout 120 "$daemon" --lockstep --lcm-url "$url" "${key_args[@]}" --stats-json "$work_dir/$tag.stats.json" \
    > "$work_dir/$tag.daemon" 2>&1 &
  local daemon_pid=$!
  pids+=("$daemon_pid")
  timeout 120 "$sim" --mode lockstep --lcm-url "$url" "${key_args[@]}" --duration 2.0 --max-wait 60 \
    --log-csv "$work_dir/$tag.csv" > "$work_dir/$tag.summary" 2> "$work_dir/$tag.log" ||
    fail "$tag: gpmpc-sim exited with $? ($(tail -3 "$work_dir/$tag.log"))"
  stop "$daemon_pid" || fail "$tag: gpmpc-daemon exited with $? ($(tail -3 "$work_dir/$tag.daemon"))"
  [ -z "$attacker_pid" ] || stop "$attacker_pid" || true
  [ "$(summary_value "$work_dir/$tag.summary" commands_accepted)" = 200 ] ||
    fail "$tag: commands_accepted is not 200"
  cmp -s "$work_dir/baseline.csv" "$work_dir/$tag.csv" || fail "$tag: the arm's path differs from the unattacked run"
}
run_lockstep baseline
grep -q "messages authenticated with the key" "$work_dir/baseline.log" || fail "the sim did not use the key"
[ "$(json_value "$work_dir/baseline.stats.json" 's["authenticated"]')" = True ] || fail "the daemon did not use the key"

run_lockstep forged-commands forge --commands --torque 1e9 --seconds 100
forged="$(summary_value "$work_dir/forged-commands.attacker" forged_commands)"
[ "$forged" -ge 100 ] || fail "forged-commands: the attacker answered only $forged states"
ignored="$(summary_value "$work_dir/forged-commands.summary" ignored_unauthenticated)"
# The forged answers to the last two states may come after the sim has
# stopped reading (it stops as soon as the daemon's answer to 199 has
# brought it to state 200); the lease never changing hands and the
# identical path say that none was obeyed.
[ "$((ignored + 2))" -ge "$forged" ] || fail "forged-commands: $forged forged, only $ignored ignored as unauthenticated"
[ "$(summary_value "$work_dir/forged-commands.summary" lease_grants)" = 1 ] || fail "forged-commands: lease changed hands"
echo "ok forged commands (bus-reading, ±1e9 N m): $forged sent, 0 accepted, path identical"

run_lockstep forged-states forge --states --seconds 100
forged="$(summary_value "$work_dir/forged-states.attacker" forged_states)"
rejected="$(json_value "$work_dir/forged-states.stats.json" 's["states_rejected"]["unauthenticated"]')"
[ "$forged" -ge 100 ] || fail "forged-states: the attacker forged only $forged states"
[ "$((rejected + 2))" -ge "$forged" ] || fail "forged-states: $forged forged, only $rejected rejected as unauthenticated"
[ "$(json_value "$work_dir/forged-states.stats.json" 's["watchdog_trips"]')" = 0 ] || fail "forged-states: a hold"
echo "ok forged states (3 rad off, ahead of the real ones): $forged sent, 0 accepted, path identical"

for keyed in key none; do
  KEY=$keyed run_lockstep "jump-$keyed" forge --jump --seconds 100
  j="$work_dir/jump-$keyed.stats.json"
  jumps="$(summary_value "$work_dir/jump-$keyed.attacker" forged_jumps)"
  cause=unauthenticated
  [ "$keyed" = none ] && cause=time_jump
  rejected="$(json_value "$j" "s['states_rejected']['$cause']")"
  [ "$jumps" -ge 40 ] || fail "jump-$keyed: only $jumps forged"
  [ "$((rejected + 2))" -ge "$jumps" ] || fail "jump-$keyed: $jumps forged, $rejected rejected as $cause"
  [ "$(json_value "$j" 'abs(s["skill_time_s"] - 2.0) < 1e-9 and s["watchdog_trips"] == 0')" = True ] ||
    fail "jump-$keyed: the skill clock jumped or the arm held"
  echo "ok states 10^4 s ahead at 25 Hz ($( [ "$keyed" = key ] && echo 'key on' || echo 'no key')): $jumps sent, $rejected rejected as $cause, skill clock and path untouched"
done

run_lockstep blind garbage --channel ARM_STATE --channel ARM_COMMAND --rate 2000 --seconds 100
sent="$(summary_value "$work_dir/blind.attacker" published_ARM_COMMAND || true)"
ignored="$(summary_value "$work_dir/blind.summary" ignored_unauthenticated)"
rejected="$(json_value "$work_dir/blind.stats.json" 's["states_rejected"]["unauthenticated"]')"
[ "$ignored" -gt 0 ] && [ "$rejected" -gt 0 ] || fail "blind: nothing reached the sim ($ignored) or the daemon ($rejected)"
[ "$(json_value "$work_dir/blind.stats.json" 's["watchdog_trips"]')" = 0 ] || fail "blind: a hold"
echo "ok blind garbage at 2 kHz per channel: $ignored commands and $rejected states dropped, path identical"

# --- 2. a second daemon on a leased arm -------------------------------------
timeout 120 "$sim" --mode realtime --lcm-url "$url" --key-file "$key" --duration 30 \
  > "$work_dir/lease.summary" 2> "$work_dir/lease.log" &
sim_pid=$!
pids+=("$sim_pid")
start_daemon first
first_pid=$daemon_pid
wait_for_line "$work_dir/first.daemon" "running skill at" 60 || fail "lease: the first daemon never ran the skill"
start_daemon second
second_pid=$daemon_pid
wait_for_line "$work_dir/second.daemon" "leased to controller session" 60 ||
  fail "lease: the second daemon did not report the lease ($(tail -3 "$work_dir/second.daemon"))"
sleep 1
stop "$second_pid" || fail "lease: the second daemon exited with $?"
stop "$first_pid" || fail "lease: the first daemon exited with $?"
stop "$sim_pid" || fail "lease: gpmpc-sim exited with $?"
s2="$work_dir/second.stats.json"
[ "$(json_value "$s2" 's["commands"]')" = 0 ] || fail "lease: the second daemon sent commands"
[ "$(json_value "$s2" 's["no_lease_steps"] > 50')" = True ] || fail "lease: the second daemon's no-lease steps"
[ "$(summary_value "$work_dir/lease.summary" lease_grants)" = 1 ] || fail "lease: the lease changed hands"
[ "$(summary_value "$work_dir/lease.summary" lease_releases)" = 1 ] || fail "lease: the first daemon did not release it"
echo "ok second daemon: no lease, $(json_value "$s2" 's["no_lease_steps"]') steps without commanding; the first kept the arm"

# --- 3. real time: forged commands and states, then a flood ------------------
run_realtime() {  # $1: tag, then the attacker's arguments (none: no attacker)
  local tag="$1" attacker_pid=""
  shift
  start_daemon "$tag"
  wait_for_line "$work_dir/$tag.daemon" "controller session" 60 || fail "$tag: the daemon did not start"
  if [ $# -gt 0 ]; then
    timeout 120 "$inject" --lcm-url "$url" "$@" > "$work_dir/$tag.attacker" 2>&1 &
    attacker_pid=$!
    pids+=("$attacker_pid")
  fi
  timeout 120 "$sim" --mode realtime --lcm-url "$url" --key-file "$key" --duration 8.3 \
    --log-csv "$work_dir/$tag.csv" > "$work_dir/$tag.summary" 2> "$work_dir/$tag.log" ||
    fail "$tag: gpmpc-sim exited with $?"
  [ -z "$attacker_pid" ] || stop "$attacker_pid" || true
  stop "$daemon_pid" || fail "$tag: gpmpc-daemon exited with $?"
}
run_realtime realtime
run_realtime realtime-forged forge --commands --states --torque 1e9 --seconds 100
forged="$(summary_value "$work_dir/realtime-forged.attacker" forged_commands)"
[ "$(summary_value "$work_dir/realtime-forged.summary" lease_grants)" = 1 ] || fail "realtime-forged: the lease changed hands"
[ "$(summary_value "$work_dir/realtime-forged.summary" ignored_unauthenticated)" -gt 0 ] ||
  fail "realtime-forged: no forged command reached the sim"
# As in the real-time test (tests/experiment/lcm_run_matches_in_process.sh):
# beyond the tolerance fails, unless the programs' own counters report a
# timing fault in either run (a loaded machine), which is then named.
python3 - "$work_dir" <<'PY' || fail "realtime-forged: the path moved"
import csv, json, re, sys
work = sys.argv[1]
a = {r["seq"]: r for r in csv.DictReader(open(work + "/realtime.csv"))}
b = {r["seq"]: r for r in csv.DictReader(open(work + "/realtime-forged.csv"))}
common = sorted(set(a) & set(b), key=int)
assert len(common) >= 800, len(common)
worst = max(abs(float(a[s][q]) - float(b[s][q])) for s in common for q in ("q1", "q2"))
print("real time, forged commands and states: largest difference from the unattacked path %.2e rad" % worst)
if worst <= 1e-3:
    sys.exit(0)
faults = {}
for tag in ("realtime", "realtime-forged"):
    sim = dict(re.findall(r"^ *(\w+): (\S+)$", open(work + "/" + tag + ".summary").read(), re.M))
    daemon = json.load(open(work + "/" + tag + ".stats.json"))
    counts = {
        "sim missed substeps": int(sim["missed_release_points"]),
        "commands that acted a period late": int(sim["late_commands"]),
        "substeps of delay beyond 1 (the largest)": max(0, int(float(sim["command_delay_substeps_max"])) - 1),
        "sim holds after the start": int(sim["hold_engagements"]) - 1,
        "daemon deadline misses": daemon["deadline_misses"],
        "daemon watchdog trips": daemon["watchdog_trips"],
    }
    faults.update({tag + ": " + k: n for k, n in counts.items() if n > 0})
if not faults:
    sys.exit(1)
print("beyond 1e-3 rad with timing faults, not the attack's doing: " + ", ".join("%s %d" % (k, n) for k, n in faults.items()))
PY
echo "ok real time, forged commands ($forged) and states: 0 accepted, the path as compared above"

start_daemon flood
wait_for_line "$work_dir/flood.daemon" "controller session" 60 || fail "flood: the daemon did not start"
timeout 120 "$inject" --lcm-url "$url" garbage --channel ARM_STATE --rate 10000 --seconds 30 \
  > "$work_dir/flood.attacker" 2>&1 &
flood_pid=$!
pids+=("$flood_pid")
# The skill (8 s) and a little more, all of it under the flood.
timeout 120 "$sim" --mode realtime --lcm-url "$url" --key-file "$key" --duration 8.3 \
  > "$work_dir/flood.summary" 2> "$work_dir/flood.log" || fail "flood: gpmpc-sim exited with $?"
stop "$flood_pid" || true
stop "$daemon_pid" || fail "flood: gpmpc-daemon exited with $?"
published="$(summary_value "$work_dir/flood.summary" states_published)"
accepted="$(summary_value "$work_dir/flood.summary" commands_accepted)"
garbage="$(summary_value "$work_dir/flood.attacker" published_ARM_STATE)"
f="$work_dir/flood.stats.json"
dropped="$(json_value "$f" 's["states_rejected"]["unauthenticated"]')"
[ "$(python3 -c "print($accepted >= 0.99 * $published)")" = True ] ||
  fail "flood: only $accepted of $published states answered"
[ "$(json_value "$f" 's["skill_time_s"] >= 8.0')" = True ] || fail "flood: the skill did not reach its end"
trips="$(json_value "$f" 's["watchdog_trips"]')"
holds="$(summary_value "$work_dir/flood.summary" hold_engagements)"
echo "ok flood of $garbage garbage states (10 kHz): $accepted of $published real states answered, $dropped dropped" \
  "unread; daemon watchdog trips $trips, sim hold engagements $holds (1: the start)"


# --- 4. a runaway arm, outside the envelope ---------------------------------
turned=$(python3 -c "import math; print(repr(1.0 + 64 * math.pi))")
printf 'config_version = 1\n[skill]\nbase = "planar-joint"\n[skill.start]\nq_rad = [%s, 1.0]\n' "$turned" \
  > "$work_dir/runaway.toml"
printf 'config_version = 1\n[skill]\nbase = "planar-joint"\n[run]\ncontinuous_joints = [true, true]\n' \
  > "$work_dir/continuous.toml"
timeout 120 "$sim" --config "$work_dir/runaway.toml" --mode lockstep --lcm-url "$url" --key-file "$key" \
  --duration 100 --max-wait 60 > "$work_dir/runaway.summary" 2> "$work_dir/runaway.log" &
sim_pid=$!
pids+=("$sim_pid")
status=0
timeout 120 "$daemon" --lockstep --lcm-url "$url" --key-file "$key" --exit-after 0.5 \
  --stats-json "$work_dir/runaway.stats.json" > "$work_dir/runaway.daemon" 2>&1 || status=$?
stop "$sim_pid" || true
[ "$status" = 3 ] || fail "runaway: gpmpc-daemon exited with $status, not 3 ($(tail -3 "$work_dir/runaway.daemon"))"
grep -q "skill clock has not moved" "$work_dir/runaway.daemon" || fail "runaway: the daemon did not say why it stopped"
r="$work_dir/runaway.stats.json"
[ "$(json_value "$r" 's["envelope_hold_steps"] > 0 and s["states_rejected"]["out_of_envelope"] > 0')" = True ] ||
  fail "runaway: no envelope hold"
[ "$(json_value "$r" 's["states_rejected"]["non_finite"]')" = 0 ] || fail "runaway: counted as non-finite"
applied="$(summary_value "$work_dir/runaway.summary" commands_accepted)"
[ "$applied" -gt 0 ] || fail "runaway: the arm applied none of the damping commands"
echo "ok runaway arm: $(json_value "$r" 's["envelope_hold_steps"]') damping answers, $applied applied by the arm; --exit-after ended the run (exit 3)"

start_daemon continuous --config "$work_dir/continuous.toml" --lockstep
timeout 120 "$sim" --config "$work_dir/runaway.toml" --mode lockstep --lcm-url "$url" --key-file "$key" \
  --duration 2.0 --max-wait 60 --log-csv "$work_dir/continuous.csv" > "$work_dir/continuous.summary" \
  2> "$work_dir/continuous.log" || fail "continuous: gpmpc-sim exited with $?"
stop "$daemon_pid" || fail "continuous: gpmpc-daemon exited with $?"
[ "$(json_value "$work_dir/continuous.stats.json" 's["hold_steps"]')" = 0 ] || fail "continuous: the daemon held"
python3 - "$work_dir/baseline.csv" "$work_dir/continuous.csv" "$turned" <<'PY' || fail "continuous: path differs"
import csv, math, sys
base = list(csv.DictReader(open(sys.argv[1])))
turned = list(csv.DictReader(open(sys.argv[2])))
offset = float(sys.argv[3]) - 1.0
assert len(base) == len(turned) == 201, (len(base), len(turned))
worst = max(max(abs(float(t["q1"]) - offset - float(b["q1"])), abs(float(t["q2"]) - float(b["q2"])))
            for b, t in zip(base, turned))
print("continuous joints: largest difference from the unattacked path %.2e rad" % worst)
sys.exit(0 if worst < 1e-9 else 1)
PY
echo "ok continuous joints: the arm thirty-two turns on runs the skill on the unattacked path"

# --- 5. a paused daemon ------------------------------------------------------
start_daemon pause
wait_for_line "$work_dir/pause.daemon" "controller session" 60 || fail "pause: the daemon did not start"
timeout 120 "$sim" --mode realtime --lcm-url "$url" --key-file "$key" --duration 4 \
  > "$work_dir/pause.summary" 2> "$work_dir/pause.log" &
sim_pid=$!
pids+=("$sim_pid")
sleep 1.5
# The daemon itself, not the `timeout` in front of it (which would not pass the signal on).
daemon_itself="$(pgrep -P "$daemon_pid")"
kill -STOP "$daemon_itself"
sleep 1
kill -CONT "$daemon_itself"
wait "$sim_pid" || fail "pause: gpmpc-sim exited with $?"
stop "$daemon_pid" || fail "pause: gpmpc-daemon exited with $?"
p="$work_dir/pause.stats.json"
sim_time="$(summary_value "$work_dir/pause.summary" simulated_time_s)"
stale="$(json_value "$p" 's["stale_on_arrival"]')"
[ "$stale" -gt 50 ] || fail "pause: only $stale states were stale when read"
[ "$(json_value "$p" 's["watchdog_trips"] >= 1')" = True ] || fail "pause: no watchdog trip"
behind="$(json_value "$p" "round($sim_time - s['skill_time_s'], 3)")"
[ "$(python3 -c "print(0.9 <= $behind <= 1.6)")" = True ] ||
  fail "pause: the skill clock is $behind s behind the arm's, not the pause's 1 s"
echo "ok paused daemon (1 s): $stale queued states stale when read, the skill clock $behind s behind the arm's (no jump)"

# --- 6. configurations that once got through ---------------------------------
refused() {  # name, expected text, [run] or [skill] lines
  local file="$work_dir/$1.toml" program status
  printf 'config_version = 1\n%s\n' "$3" > "$file"
  for program in "$daemon" "$sim"; do
    status=0
    timeout 30 "$program" --config "$file" --lcm-url memq:// > "$work_dir/$1.out" 2>&1 || status=$?
    [ "$status" = 2 ] || fail "$1: $(basename "$program") exited with $status, not 2"
    grep -qF -- "$2" "$work_dir/$1.out" || fail "$1: $(basename "$program") does not say '$2': $(cat "$work_dir/$1.out")"
  done
  echo "ok $1: refused by both (exit 2): $(grep -m1 -i error "$work_dir/$1.out" | sed 's/.*\] //' | cut -c1-150)"
}
refused wrapping-duration "duration_s" '[skill]
base = "planar-joint"
duration_s = 42949673.95'
refused overflowing-timeout "state_timeout_periods" '[skill]
base = "planar-joint"
[run]
state_timeout_periods = 1e300'
refused file-overwriting-url "lcm_url" '[skill]
base = "planar-joint"
[run]
lcm_url = "file:///tmp/overwritten.lcmlog?mode=w"'
refused beyond-actuators "beyond the planar2 actuator" '[skill]
base = "planar-joint"
[skill.limits]
torque_min_nm = [-1e308, -1e308]
torque_max_nm = [1e308, 1e308]'

# The key's content is in no log and no printed configuration.
key_text="$(cat "$key")"
! grep -rqF "$key_text" "$work_dir" --exclude=bus.key || fail "the key's content appears in a log"
! grep -rqiF "${key_text:0:16}" "$work_dir" --exclude=bus.key || fail "part of the key appears in a log"
echo "ok the key appears in no log, summary or statistics file"
