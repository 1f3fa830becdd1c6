#include "gpmpc/setup/realtime.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <string>

namespace gpmpc::setup {
namespace {

// Touches the stack the loop may use, so that its pages are mapped (and,
// under mlockall, locked) before the first step.
[[gnu::noinline]] int prefault_stack() {
  constexpr std::size_t kBytes = 512 * 1024;
  volatile unsigned char pages[kBytes];
  for (std::size_t i = 0; i < kBytes; i += 4096) pages[i] = 0;
  return pages[0];
}

}  // namespace

RealtimeResult enter_realtime(const RealtimeRequest& request) {
  RealtimeResult result;
  if (request.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (request.cpu < CPU_SETSIZE) CPU_SET(request.cpu, &set);
    result.pinned = request.cpu < CPU_SETSIZE && sched_setaffinity(0, sizeof set, &set) == 0;
    if (result.pinned)
      result.notes.push_back("pinned to CPU " + std::to_string(request.cpu));
    else
      result.warnings.push_back("cannot pin to CPU " + std::to_string(request.cpu) + " (" +
                                std::strerror(request.cpu < CPU_SETSIZE ? errno : EINVAL) + "); not pinned");
  }
  if (!request.realtime) return result;
  const int priority = std::clamp(request.priority, 1, 90);
  if (priority != request.priority)
    result.warnings.push_back("priority " + std::to_string(request.priority) + " clamped to " +
                              std::to_string(priority));
  result.memory_locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  if (!result.memory_locked)
    result.warnings.push_back(std::string("mlockall failed (") + std::strerror(errno) + "); memory is not locked");
  (void)prefault_stack();
  sched_param param{};
  param.sched_priority = priority;
  result.fifo_scheduling = sched_setscheduler(0, SCHED_FIFO, &param) == 0;
  if (result.fifo_scheduling)
    result.notes.push_back("SCHED_FIFO priority " + std::to_string(priority));
  else
    result.warnings.push_back("SCHED_FIFO priority " + std::to_string(priority) + " not permitted (" +
                              std::strerror(errno) + "); running with the normal scheduler");
  return result;
}

}  // namespace gpmpc::setup
