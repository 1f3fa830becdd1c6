#!/usr/bin/env bash
# The walkthrough of docs/own-arm.md, as a user runs it: the three-link arm
# of docs/own-arm/three-link-arm.urdf (an arm the project does not ship as
# a built-in) with the waypoint skill of three-link-arm.toml, through
# gpmpc-daemon and gpmpc-sim over UDP multicast in a private network
# namespace, lock-step, on both plants (RK4 on the project's model, and
# ODE). Checks, from the simulator's log of the true arm:
#   - every state was answered, nothing ignored;
#   - the arm follows the waypoint path (within 0.1 rad while moving) and
#     ends on the last waypoint (within 0.02 rad);
#   - torques stay within the arm file's effort limits, joints within its
#     position limits.
# Also: --print-config's text loads again as the same configuration.
# Usage: own_arm_over_lcm.sh GPMPC_SIM GPMPC_DAEMON GPMPC_KEYGEN
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/../support/lcm_process_test.sh"
sim="$1"
daemon="$2"
keygen="$3"
config="$repo_dir/docs/own-arm/three-link-arm.toml"
"$keygen" "$work_dir/bus.key" > /dev/null

# The printed configuration reads back as itself (from another folder).
"$daemon" --config "$config" --print-config > "$work_dir/printed.toml"
(cd / && "$daemon" --config "$work_dir/printed.toml" --print-config) > "$work_dir/reprinted.toml"
diff <(grep -v '^# Effective' "$work_dir/printed.toml") <(grep -v '^# Effective' "$work_dir/reprinted.toml") ||
  fail "--print-config does not read back as the same configuration"
grep -q '^arm = ".*three-link-arm.urdf"  # three_link_arm, 3 joints' "$work_dir/printed.toml" ||
  fail "--print-config does not name the arm file"

for engine in rk4 ode; do
  timeout 120 "$sim" --config "$config" --key-file "$work_dir/bus.key" --engine "$engine" --mode lockstep \
    --lcm-url "$url" --duration 6.0 --max-wait 60 --log-csv "$work_dir/$engine.csv" \
    > "$work_dir/$engine.summary" 2> "$work_dir/$engine.sim.log" &
  sim_pid=$!
  pids+=("$sim_pid")
  timeout 120 "$daemon" --config "$config" --key-file "$work_dir/bus.key" --lockstep --lcm-url "$url" \
    > "$work_dir/$engine.daemon.log" 2>&1 &
  daemon_pid=$!
  pids+=("$daemon_pid")
  wait "$sim_pid" || fail "$engine: gpmpc-sim exited with $? ($(tail -3 "$work_dir/$engine.sim.log"))"
  kill -TERM "$daemon_pid"
  wait "$daemon_pid" || fail "$engine: gpmpc-daemon exited with $? ($(tail -3 "$work_dir/$engine.daemon.log"))"
  [ "$(summary_value "$work_dir/$engine.summary" plant)" = "$engine" ] || fail "$engine: the sim ran another plant"
  [ "$(summary_value "$work_dir/$engine.summary" commands_accepted)" = 600 ] ||
    fail "$engine: commands_accepted is not 600 ($(summary_value "$work_dir/$engine.summary" commands_accepted))"
  [ "$(summary_value "$work_dir/$engine.summary" commands_ignored)" = 0 ] || fail "$engine: commands were ignored"
  python3 - "$work_dir/$engine.csv" "$engine" <<'PY' || fail "$engine: the arm did not follow the skill"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
# three-link-arm.toml's waypoints, blended by the minimum-jerk profile of
# core/skill/waypoint_skill.hpp; three-link-arm.urdf's limits.
times = [0.0, 1.5, 3.0, 4.5]
poses = [[0.0, 0.3, 0.6], [0.0, 0.9, 0.9], [1.0, 0.9, 0.9], [0.0, 0.3, 0.6]]
effort = [60.0, 60.0, 30.0]
lower, upper = [-2.6, -2.0, -2.4], [2.6, 2.0, 2.4]
def path(t):
    if t <= times[0]: return poses[0]
    if t >= times[-1]: return poses[-1]
    k = max(i for i in range(len(times) - 1) if t >= times[i])
    tau = (t - times[k]) / (times[k + 1] - times[k])
    s = tau ** 3 * (10 - 15 * tau + 6 * tau * tau)
    return [poses[k][j] + s * (poses[k + 1][j] - poses[k][j]) for j in range(3)]
moving = final = tau_max = 0.0
for r in rows:
    t = float(r["t_s"])
    q = [float(r["q%d" % (j + 1)]) for j in range(3)]
    err = max(abs(q[j] - path(t)[j]) for j in range(3))
    if t < 4.5: moving = max(moving, err)
    if t >= 5.5: final = max(final, err)
    for j in range(3):
        tau = float(r["tau%d" % (j + 1)])
        tau_max = max(tau_max, abs(tau) / effort[j])
        assert lower[j] <= q[j] <= upper[j], "joint %d at %g outside its limits at t = %g" % (j + 1, q[j], t)
assert rows and float(rows[-1]["t_s"]) >= 5.9, "the run is shorter than 6 s"
print("%s: max path error while moving %.4f rad, at the end %.4f rad, peak torque %.0f %% of the effort limit"
      % (sys.argv[2], moving, final, 100 * tau_max))
assert moving < 0.1, "path error while moving %g rad" % moving
assert final < 0.02, "final pose error %g rad" % final
assert tau_max <= 1.0 + 1e-9, "a torque beyond the effort limit"
PY
done
echo "ok the three-link arm of docs/own-arm runs its own skill over LCM on both plants"
