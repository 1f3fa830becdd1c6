#!/usr/bin/env bash
# A sweep run on another host that does not share the sweep's folder: an
# sshd of the test's own, on 127.0.0.1 inside a private network namespace,
# whose processes see an empty tmpfs where the sweep's folder is.
# gpmpc-sweep run --sshlogin … --return-results sends each run's
# config.toml there and brings the run's folder back; every run ran on the
# other host, and its summaries equal those of the same sweep run locally,
# every figure but the timing. Skipped (exit 77) without root, sshd, ssh
# or rsync (Debian packages openssh-server, openssh-client, rsync).
# Usage: sweep_over_ssh.sh BIN_DIR
set -euo pipefail
skip() { echo "SKIP: $*"; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "needs root (a mount namespace and an sshd of its own)"
for tool in /usr/sbin/sshd ssh ssh-keygen rsync unshare; do
  command -v "$tool" > /dev/null || skip "$tool is not installed (openssh-server, openssh-client, rsync)"
done
# Loopback only: the sshd and every connection stay inside the namespace.
if [ "${GPMPC_IN_LCM_NETNS:-0}" != 1 ]; then
  exec "$(dirname "${BASH_SOURCE[0]}")/../../tools/lcm-netns" "$0" "$@"
fi
source "$(dirname "${BASH_SOURCE[0]}")/sweep_test_support.sh" "$@"
fail() { echo "FAIL $*" >&2; [ -f "$work_dir/sshd.log" ] && tail -20 "$work_dir/sshd.log" >&2; exit 1; }

# Keys and configurations of the test's own; nothing of ~/.ssh is used.
ssh-keygen -q -t ed25519 -N "" -f host_key
ssh-keygen -q -t ed25519 -N "" -f client_key
cp client_key.pub authorized_keys
mkdir -p /run/sshd
cat > sshd_config <<CONF
ListenAddress 127.0.0.1
Port 2222
HostKey $work_dir/host_key
AuthorizedKeysFile $work_dir/authorized_keys
PidFile $work_dir/sshd.pid
PermitRootLogin prohibit-password
PasswordAuthentication no
StrictModes no
UsePAM no
CONF
cat > ssh_config <<CONF
Host elsewhere
  HostName 127.0.0.1
  Port 2222
  User $(id -un)
  IdentityFile $work_dir/client_key
  UserKnownHostsFile $work_dir/known_hosts
  StrictHostKeyChecking accept-new
  BatchMode yes
CONF

mkdir -p sweep
# The other host: the same machine and build, but the sweep's folder is a
# tmpfs of its own, empty.
unshare --mount --propagation private bash -c \
  "mount -t tmpfs none '$work_dir/sweep' && exec /usr/sbin/sshd -D -e -f '$work_dir/sshd_config'" \
  > sshd.log 2>&1 &
pids+=("$!")
export PARALLEL_SSH="ssh -F $work_dir/ssh_config"
for _ in $(seq 100); do
  $PARALLEL_SSH elsewhere true 2> /dev/null && break
  sleep 0.1
done
$PARALLEL_SSH elsewhere true || fail "no ssh connection to the test's sshd"
$PARALLEL_SSH elsewhere "mount | grep -q ' $work_dir/sweep type tmpfs'" || fail "the other host shares the folder"

cp "$repo_dir/tests/sweep/small-planar.toml" small.toml

"$bin/gpmpc-sweep" run small.toml --out sweep --sshlogin 2/elsewhere --return-results > remote.log 2>&1 ||
  { cat remote.log; fail "the sweep over ssh"; }
grep -q "8 of 8 runs finished" remote.log || { cat remote.log; fail "not every run finished"; }
hosts="$(tail -n +2 sweep/joblog | cut -f2 | sort -u | tr '\n' ' ')"
[ "$hosts" = "2/elsewhere " ] || [ "$hosts" = "elsewhere " ] || fail "runs ran on '$hosts', not on the other host only"
# The other host holds its own copies; what is here came back by rsync.
[ "$($PARALLEL_SSH elsewhere "ls '$work_dir/sweep'")" = "runs" ] || fail "the other host saw more than the runs"
"$bin/gpmpc-sweep" run small.toml --out local --jobs 2 > local.log 2>&1 || { cat local.log; fail "the local sweep"; }
count=0
for run in local/runs/*/; do
  id="$(basename "$run")"
  [ -f "sweep/runs/$id/summary.json" ] || fail "$id: its summary did not come back"
  [ -f "sweep/runs/$id/run.log" ] || fail "$id: its log did not come back"
  "$python" "$compare" "$run/summary.json" "sweep/runs/$id/summary.json" \
    --abs 0 --rel 0 > cmp.txt || { cat cmp.txt; fail "$id: the other host's summary differs from the local one"; }
  count=$((count + 1))
done
[ "$count" -eq 8 ] || fail "$count runs compared, expected 8"
echo "ok: 8 runs on a host without the shared folder, returned, equal to the local runs"
