// Entering real-time operation at the end of start-up, for the daemon and
// the simulator alike: memory locked (mlockall(MCL_CURRENT | MCL_FUTURE),
// which also maps every page already reserved), the stack the loop may use
// touched so that its pages are mapped and locked too, and SCHED_FIFO at
// the given priority. What is not permitted is reported, not thrown: the
// caller logs the warnings and goes on.
#pragma once

#include <string>
#include <vector>

namespace gpmpc::setup {

struct RealtimeResult {
  bool memory_locked = false;
  bool fifo_scheduling = false;
  std::vector<std::string> warnings;  // one per step that failed, with the system's reason
  bool ok() const noexcept { return memory_locked && fifo_scheduling; }
};

RealtimeResult enter_realtime(int priority);

}  // namespace gpmpc::setup
