// Entering real-time operation at the end of start-up, for the daemon and
// the simulator alike, before LCM is opened (its receive thread inherits
// what the calling thread has then):
//   - the CPU (sched_setaffinity), when one is given: a state and its
//     answer then wake threads on the same CPU, without an
//     inter-processor interrupt; on a virtual machine that halves the
//     state-to-command latency (daemon/README.md, "Measured");
//   - with realtime: memory locked (mlockall(MCL_CURRENT | MCL_FUTURE),
//     which also maps every page already reserved), the stack the loop may
//     use touched so that its pages are mapped and locked too, and
//     SCHED_FIFO at the given priority, clamped to [1, 90].
// What is not permitted is reported, not thrown: the caller logs the
// messages and goes on.
#pragma once

#include <string>
#include <vector>

namespace gpmpc::setup {

struct RealtimeRequest {
  bool realtime = false;
  int priority = 80;
  int cpu = -1;  // < 0: not pinned
};

struct RealtimeResult {
  bool memory_locked = false;
  bool fifo_scheduling = false;
  bool pinned = false;
  std::vector<std::string> warnings;  // one per step that failed, with the system's reason
  std::vector<std::string> notes;     // what took effect
  bool ok() const noexcept { return memory_locked && fifo_scheduling; }
};

RealtimeResult enter_realtime(const RealtimeRequest& request);

}  // namespace gpmpc::setup
