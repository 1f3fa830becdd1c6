#!/usr/bin/env bash
# gpmpc-record on the running system: inside a private network namespace
# it records three lock-step daemon + simulator runs of the built-in
# planar-joint skill, one after another (each its own arm session, each
# from another start pose), on a bus with a key, and is stopped by SIGINT.
# Checks, against the simulator's own logs (--log-csv):
#   - the file holds 3 demonstrations, one per run, each of the run's
#     states from its first (the start pose, at rest) to the first state of
#     the final rest, every pose and time exactly as the simulator logged
#     it, no state missing;
#   - each ends because the arm rested (every |qd| <= 0.05 rad/s for 0.5 s
#     of the states' time) and lasts as long as the run's motion;
#   - a recorder with another key takes none of the states (all counted
#     as unauthenticated); one in --segment signal mode, given SIGUSR1
#     before and after the first run, holds that run whole; the recorder
#     takes its key from a configuration's [run]; an existing file is not
#     overwritten.
# Then a skill is trained from the file ([skill] base = "demonstrations"),
# loaded with gpmpc-daemon --print-config; until the daemon knows that base,
# the step says so and is skipped.
# Usage: record_sim_runs.sh GPMPC_RECORD GPMPC_SIM GPMPC_DAEMON GPMPC_KEYGEN
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
record="$1"
sim="$2"
daemon="$3"
keygen="$4"
"$keygen" "$work_dir/bus.key" 2> /dev/null
"$keygen" "$work_dir/other.key" 2> /dev/null

# An existing file is refused without --force, and left as it was.
echo "keep me" > "$work_dir/exists.csv"
rc=0
"$record" --lcm-url "$url" --out "$work_dir/exists.csv" --duration 1 2> "$work_dir/exists.log" || rc=$?
[ "$rc" = 2 ] || fail "an existing --out: exit code $rc, expected 2"
grep -q "exists; give --force" "$work_dir/exists.log" || fail "an existing --out: no message ($(cat "$work_dir/exists.log"))"
[ "$(cat "$work_dir/exists.csv")" = "keep me" ] || fail "an existing --out was changed"

# The recorder takes the URL, the channel and the key from a configuration's [run].
cat > "$work_dir/recorder.toml" <<EOF
config_version = 1
[skill]
base = "planar-joint"
[run]
lcm_url = "$url"
state_channel = "ARM_STATE"
key_file = "bus.key"
EOF
"$record" --duration 80 --config "$work_dir/recorder.toml" --out "$work_dir/demos.csv" 2> "$work_dir/record.log" &
record_pid=$!
pids+=("$record_pid")
# By hand: SIGUSR1 around the first run only (a long --gap, so that only
# the signal ends it).
"$record" --duration 80 --lcm-url "$url" --channel ARM_STATE --key-file "$work_dir/bus.key" --segment signal --gap 5 \
  --out "$work_dir/signal.csv" 2> "$work_dir/signal.log" &
signal_pid=$!
pids+=("$signal_pid")
# One that stops by itself after its first demonstration.
"$record" --duration 80 --lcm-url "$url" --key-file "$work_dir/bus.key" --max-demos 1 --out "$work_dir/first.csv" \
  2> "$work_dir/first.log" &
first_pid=$!
pids+=("$first_pid")
"$record" --duration 80 --lcm-url "$url" --key-file "$work_dir/other.key" --out "$work_dir/wrong-key.csv" \
  2> "$work_dir/wrong-key.log" &
wrong_pid=$!
pids+=("$wrong_pid")
wait_for_line "$work_dir/record.log" "gpmpc-record: recording ARM_STATE" 10 || fail "gpmpc-record did not start"
wait_for_line "$work_dir/wrong-key.log" "gpmpc-record: recording ARM_STATE" 10 || fail "gpmpc-record did not start"
wait_for_line "$work_dir/signal.log" "gpmpc-record: recording ARM_STATE" 10 || fail "gpmpc-record did not start"
kill -USR1 "$signal_pid"
wait_for_line "$work_dir/signal.log" "SIGUSR1: recording" 10 || fail "gpmpc-record did not take SIGUSR1"

# Three runs, each from its own start pose (the first the built-in's).
starts=("1.0, 1.0" "0.8, 1.2" "1.2, 0.7")
for run in 0 1 2; do
  cat > "$work_dir/run$run.toml" <<EOF
config_version = 1
[skill]
base = "planar-joint"
[skill.start]
q_rad = [${starts[$run]}]
EOF
  # 9 s of arm time: the skill's 8 s, then the rest that ends the demonstration.
  timeout 60 "$sim" --config "$work_dir/run$run.toml" --key-file "$work_dir/bus.key" --mode lockstep \
    --lcm-url "$url" --duration 9.0 --max-rate 1000 --max-wait 30 --log-csv "$work_dir/run$run.csv" \
    > "$work_dir/run$run.summary" 2> "$work_dir/run$run.sim.log" &
  sim_pid=$!
  pids+=("$sim_pid")
  timeout 60 "$daemon" --config "$work_dir/run$run.toml" --key-file "$work_dir/bus.key" --lockstep --lcm-url "$url" \
    > "$work_dir/run$run.daemon.log" 2>&1 &
  daemon_pid=$!
  pids+=("$daemon_pid")
  wait "$sim_pid" || fail "run $run: gpmpc-sim exited with $? ($(tail -3 "$work_dir/run$run.sim.log"))"
  kill -TERM "$daemon_pid"
  wait "$daemon_pid" || fail "run $run: gpmpc-daemon exited with $? ($(tail -3 "$work_dir/run$run.daemon.log"))"
  [ "$(summary_value "$work_dir/run$run.summary" commands_accepted)" = 900 ] ||
    fail "run $run: commands_accepted is not 900"
  if [ "$run" = 0 ]; then
    kill -USR1 "$signal_pid"
    wait_for_line "$work_dir/signal.log" "gpmpc-record: demo 0:" 10 || fail "SIGUSR1 did not end the demonstration"
  fi
done

wait_for_line "$work_dir/record.log" "gpmpc-record: demo 2:" 10 ||
  fail "gpmpc-record did not write a third demonstration ($(cat "$work_dir/record.log"))"
wait "$first_pid" || fail "gpmpc-record --max-demos 1 exited with $? ($(tail -3 "$work_dir/first.log"))"
grep -q "stopped by --max-demos: wrote 1 demonstrations" "$work_dir/first.log" ||
  fail "gpmpc-record --max-demos 1 did not stop after one ($(tail -3 "$work_dir/first.log"))"
kill -INT "$record_pid" "$wrong_pid" "$signal_pid"
wait "$record_pid" || fail "gpmpc-record exited with $? ($(tail -3 "$work_dir/record.log"))"
wait "$signal_pid" || fail "gpmpc-record (signal) exited with $? ($(tail -3 "$work_dir/signal.log"))"
wait "$wrong_pid" || fail "gpmpc-record (other key) exited with $? ($(tail -3 "$work_dir/wrong-key.log"))"
cat "$work_dir/record.log"
grep -q "stopped by SIGINT: wrote 3 demonstrations" "$work_dir/record.log" || fail "the summary does not say 3 demos"
grep -q "stopped by SIGINT: wrote 0 demonstrations" "$work_dir/wrong-key.log" ||
  fail "the recorder with another key wrote demonstrations"
grep -q "no bus key" "$work_dir/record.log" && fail "the recorder did not take the key from its configuration"
grep -q "stopped by SIGINT: wrote 1 demonstrations" "$work_dir/signal.log" ||
  fail "the recorder by SIGUSR1 did not write exactly one demonstration"

diff <(grep -v '^#' "$work_dir/first.csv") <(grep -v '^#' "$work_dir/demos.csv" | grep '^demo\|^0,') > /dev/null ||
  fail "gpmpc-record --max-demos 1: not the first run's demonstration"
python3 - "$work_dir" "${starts[@]}" <<'PY' || fail "the recorded demonstrations do not follow the simulator's logs"
import csv, os, re, sys
work = sys.argv[1]
starts = [[float(v) for v in s.split(",")] for s in sys.argv[2:]]
lines = open(os.path.join(work, "demos.csv")).read().splitlines()
assert lines[0].startswith("# Demonstrations recorded by gpmpc-record from channel ARM_STATE, started 20"), lines[0]
data = [l for l in lines if l and not l.startswith("#")]
assert data[0] == "demo,time_s,q1,q2", data[0]
demos = {}
for row in csv.reader(data[1:]):
    demos.setdefault(int(row[0]), []).append([float(v) for v in row[1:]])
assert sorted(demos) == [0, 1, 2], "demos %s, expected 0 1 2" % sorted(demos)
sessions = [int(m.group(1)) for m in (re.match(r"# demo \d: arm session (\d+), .* ended by rest$", l) for l in lines) if m]
assert len(set(sessions)) == 3, "three arm sessions named, ended by rest: %s" % sessions
for k in range(3):
    sim = [{key: float(v) for key, v in r.items()} for r in csv.DictReader(open(os.path.join(work, "run%d.csv" % k)))]
    demo = demos[k]
    # Starts on the run's first state: the start pose, at rest.
    assert demo[0][1:] == starts[k] == [sim[0]["q1"], sim[0]["q2"]], "demo %d starts at %s" % (k, demo[0][1:])
    assert demo[0][0] == 0.0
    # Every state of the run up to the demo's end, exactly as logged.
    assert len(demo) <= len(sim)
    for i, (row, s) in enumerate(zip(demo, sim)):
        assert abs(row[0] - (s["t_s"] - sim[0]["t_s"])) < 1e-9, "demo %d row %d: time %r, sim %r" % (k, i, row[0], s["t_s"])
        assert row[1:] == [s["q1"], s["q2"]], "demo %d row %d: q %s, sim %s" % (k, i, row[1:], [s["q1"], s["q2"]])
    # It ends on the first state of the final rest: moving before it, at
    # rest from it for at least 0.5 s.
    end = len(demo) - 1
    speed = lambda s: max(abs(s["qd1"]), abs(s["qd2"]))
    assert speed(sim[end - 1]) > 0.05, "demo %d: the state before its last still at rest" % k
    rest = [s for s in sim[end:] if s["t_s"] - sim[end]["t_s"] <= 0.5 + 1e-9]
    assert rest[-1]["t_s"] - sim[end]["t_s"] >= 0.5 - 1e-9 and all(speed(s) <= 0.05 for s in rest), \
        "demo %d: the arm is not at rest for 0.5 s after its end" % k
    moving = [s["t_s"] for s in sim if speed(s) > 0.05]
    duration = demo[-1][0]
    assert abs(duration - (max(moving) + 0.01 - sim[0]["t_s"])) < 1e-9, "demo %d lasts %g s" % (k, duration)
    assert 6.0 < duration < 9.0, "demo %d: %g s is not a plausible length for the 8 s skill" % (k, duration)
    print("demo %d: %d samples, %.2f s, from %s to %s" % (k, len(demo), duration, demo[0][1:], demo[-1][1:]))
assert demos[0] != demos[1] != demos[2]
# By hand: the whole first run, every state from the first to the last.
signal = [l for l in open(os.path.join(work, "signal.csv")).read().splitlines() if l and not l.startswith("#")]
sim = list(csv.DictReader(open(os.path.join(work, "run0.csv"))))
rows = [[float(v) for v in r] for r in csv.reader(signal[1:])]
assert len(rows) == len(sim) == 901, "by SIGUSR1: %d rows, the run %d states" % (len(rows), len(sim))
for row, s in zip(rows, sim):
    assert row[0] == 0.0 and abs(row[1] - float(s["t_s"])) < 1e-9, "by SIGUSR1: %s, sim %s" % (row, s)
    assert row[2:] == [float(s["q1"]), float(s["q2"])], "by SIGUSR1: %s, sim %s" % (row, s)
print("by SIGUSR1: the whole first run, %d samples, %.2f s" % (len(rows), rows[-1][1]))
PY

unauthenticated=$(sed -n 's/.* \([0-9]*\) unauthenticated.*/\1/p' "$work_dir/wrong-key.log")
[ "${unauthenticated:-0}" -ge 2700 ] || fail "the recorder with another key counted ${unauthenticated:-no} unauthenticated states"
grep -q " 0 unauthenticated" "$work_dir/record.log" || fail "the recorder with the key dropped states"

# A skill trained from the recorded file.
cat > "$work_dir/recorded-reach.toml" <<'EOF'
config_version = 1
[skill]
base = "demonstrations"
arm = "planar2"
name = "recorded-reach"
[demonstrations]
file = "demos.csv"
space = "joint"
EOF
rc=0
(cd / && "$daemon" --config "$work_dir/recorded-reach.toml" --print-config) > "$work_dir/recorded-reach.printed" \
  2> "$work_dir/recorded-reach.log" || rc=$?
if [ "$rc" != 0 ] && grep -q 'recorded-reach.toml:[0-9]*: skill.base: ' "$work_dir/recorded-reach.log"; then
  echo "skipped: training from the recording (gpmpc-daemon does not know base = \"demonstrations\" yet:" \
    "$(cat "$work_dir/recorded-reach.log"))"
else
  [ "$rc" = 0 ] || fail "the skill from the recording does not load: $(cat "$work_dir/recorded-reach.log")"
  grep -q '^name = "recorded-reach"' "$work_dir/recorded-reach.printed" || fail "--print-config names another skill"
  grep -q "^file = \"$work_dir/demos.csv\"" "$work_dir/recorded-reach.printed" ||
    fail "--print-config does not name the recorded file"
  grep -q '^space = "joint"' "$work_dir/recorded-reach.printed" || fail "--print-config: not a joint-space skill"
  echo "ok a skill trained from the recording loads"
fi
echo "ok gpmpc-record recorded three daemon + simulator runs as three demonstrations"
