// The control loop's drivers: they wait on LCM and the monotonic clock and
// call ControlLoop::step() when it is due. Both run until SIGINT/SIGTERM
// (setup::stop_signal) or a RunLimits bound, allocate nothing, and return
// why they stopped.
#pragma once

#include <cstdint>

#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/daemon/clock.hpp"
#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/daemon/lcm_port.hpp"

namespace gpmpc::daemon {

struct RunLimits {
  double exit_after_s = -1.0;     // >= 0: stop at skill time duration + this
  std::int64_t max_wall_ns = -1;  // >= 0: stop after this long on the clock (tests)
  // >= 0: stop when the skill clock has not moved for this long on the
  // loop's clock (held, without the lease, or without states), so that a
  // run with --exit-after ends whatever happens to the arm.
  std::int64_t stall_ns = -1;
};

enum class StopReason : std::int8_t { kSignal, kExitAfter, kWallLimit, kStalled };
const char* to_string(StopReason reason) noexcept;

// State trigger (the default, and lock-step): sleeps in ppoll on the LCM
// socket until a message comes or the loop's next_watchdog_ns(); handles
// every waiting message (the newest accepted state wins), then steps once
// if a new state was accepted, or when the watchdog limit has passed.
// wake_lateness records how late each timed wake-up (no state) came after
// its limit.
StopReason run_state_triggered(ControlLoop& loop, LcmPort& port, const MonotonicClock& clock, const RunLimits& limits,
                               core::LatencyHistogram& wake_lateness);

// Clock trigger: absolute release points every period
// (clock_nanosleep(TIMER_ABSTIME)); each cycle handles the waiting
// messages and steps on the newest accepted state. A step that ends past
// its next release point counts the missed points and re-anchors
// (ReleaseSchedule). wake_lateness records how late each cycle woke.
StopReason run_clocked(ControlLoop& loop, LcmPort& port, const MonotonicClock& clock, const RunLimits& limits,
                       core::LatencyHistogram& wake_lateness);

}  // namespace gpmpc::daemon
