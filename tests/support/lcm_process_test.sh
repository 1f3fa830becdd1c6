# Sourced by the multi-process test scripts (tests/sim/*.sh): re-runs the
# script inside a private network namespace (tools/lcm-netns), and gives it
# a work folder, a list of started pids killed on exit, and the helpers
# below. Source it first thing, with the script's own arguments.
repo_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
if [ "${GPMPC_IN_LCM_NETNS:-0}" != 1 ]; then
  exec "$repo_dir/tools/lcm-netns" "$0" "$@"
fi
url="udpm://239.255.76.67:7667?ttl=0"

source "$repo_dir/tests/support/test_work_folder.sh"
# summary_value FILE KEY: the value printed as "  KEY: value".
summary_value() { awk -v key="$2:" '$1 == key { print $2 }' "$1"; }
# wait_for_status FILE SECONDS AWK_CONDITION: polls FILE, the lines that
# daemon_status_probe writes ("step_count mode state_seq skill_time_s
# flags"), until one satisfies the awk condition.
wait_for_status() {
  local polls=$(($2 * 20)) i
  for ((i = 0; i < polls; i++)); do
    awk "$3 { found = 1 } END { exit found ? 0 : 1 }" "$1" 2>/dev/null && return 0
    sleep 0.05
  done
  return 1
}
# wait_for_line FILE PATTERN SECONDS: polls FILE until PATTERN appears.
wait_for_line() {
  local polls=$(($3 * 20)) i
  for ((i = 0; i < polls; i++)); do
    grep -q "$2" "$1" 2>/dev/null && return 0
    sleep 0.05
  done
  return 1
}
