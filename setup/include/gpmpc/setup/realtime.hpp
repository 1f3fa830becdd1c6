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

// Pins the calling thread, and every thread it creates afterwards (LCM's
// receive thread), to one CPU (sched_setaffinity). Returns an empty string,
// or why it failed. A state and its answer then wake threads on the same
// CPU, without an inter-processor interrupt; on a virtual machine that
// halves the state-to-command latency (daemon/README.md).
std::string pin_to_cpu(int cpu);

}  // namespace gpmpc::setup
