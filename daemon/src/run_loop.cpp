#include "gpmpc/daemon/run_loop.hpp"

#include <poll.h>

#include <algorithm>
#include <ctime>

#include "gpmpc/daemon/release_schedule.hpp"
#include "gpmpc/setup/stop_signals.hpp"

namespace gpmpc::daemon {
namespace {

class StopCheck {
 public:
  StopCheck(const ControlLoop& loop, const MonotonicClock& clock, const RunLimits& limits) noexcept
      : loop_(loop), clock_(clock), limits_(limits), start_ns_(clock.now_ns()), skill_moved_ns_(start_ns_) {}

  bool operator()() noexcept {
    if (setup::stop_signal() != 0) return stop(StopReason::kSignal);
    if (limits_.exit_after_s >= 0.0 && loop_.skill_time_s() >= loop_.duration_s() + limits_.exit_after_s)
      return stop(StopReason::kExitAfter);
    const std::int64_t now = clock_.now_ns();
    if (limits_.max_wall_ns >= 0 && now - start_ns_ >= limits_.max_wall_ns) return stop(StopReason::kWallLimit);
    if (loop_.skill_time_s() != last_skill_time_s_) {
      last_skill_time_s_ = loop_.skill_time_s();
      skill_moved_ns_ = now;
    }
    return limits_.stall_ns >= 0 && now - skill_moved_ns_ >= limits_.stall_ns && stop(StopReason::kStalled);
  }
  StopReason reason() const noexcept { return reason_; }

 private:
  bool stop(StopReason reason) noexcept {
    reason_ = reason;
    return true;
  }

  const ControlLoop& loop_;
  const MonotonicClock& clock_;
  RunLimits limits_;
  std::int64_t start_ns_;
  std::int64_t skill_moved_ns_;  // when the skill clock last moved (or the start)
  double last_skill_time_s_ = 0.0;
  StopReason reason_ = StopReason::kSignal;
};

// How long the state trigger waits after a command before it publishes the
// step's status (LoopOptions::defer_status).
constexpr std::int64_t kStatusPauseNs = 100'000;

timespec duration_timespec(std::int64_t ns) noexcept { return timespec_of_ns(std::max<std::int64_t>(0, ns)); }

}  // namespace

const char* to_string(StopReason reason) noexcept {
  switch (reason) {
    case StopReason::kSignal: return "signal";
    case StopReason::kExitAfter: return "--exit-after";
    case StopReason::kWallLimit: return "wall-time limit";
    case StopReason::kStalled: return "skill clock stalled";
  }
  return "unknown";
}

StopReason run_state_triggered(ControlLoop& loop, LcmPort& port, const MonotonicClock& clock, const RunLimits& limits,
                               core::LatencyHistogram& wake_lateness) {
  StopCheck should_stop(loop, clock, limits);
  pollfd fd{};
  fd.fd = port.file_descriptor();
  fd.events = POLLIN;
  while (!should_stop()) {
    const std::int64_t due_ns = loop.next_watchdog_ns();
    // A state taken in during the status pause is answered without waiting.
    const timespec timeout = duration_timespec(loop.has_new_state() ? 0 : due_ns - clock.now_ns());
    if (ppoll(&fd, 1, &timeout, nullptr) > 0) port.drain();
    if (!loop.has_new_state()) {
      const std::int64_t now = clock.now_ns();
      if (now < due_ns) continue;  // woken by a message that was not a new state
      wake_lateness.record(static_cast<double>(now - due_ns) * 1e-3);
    }
    loop.step();
    if (loop.has_deferred_status()) {
      // Block for a moment, so that the command is delivered first, then
      // the status (at once if a state comes). The own socket also hears
      // the loop's own command come back: that does not end the pause.
      const std::int64_t pause_end_ns = clock.now_ns() + kStatusPauseNs;
      while (!loop.has_new_state()) {
        const std::int64_t left_ns = pause_end_ns - clock.now_ns();
        if (left_ns <= 0) break;
        const timespec pause = duration_timespec(left_ns);
        if (ppoll(&fd, 1, &pause, nullptr) <= 0) break;
        port.drain();
      }
      loop.publish_deferred_status();
    }
  }
  return should_stop.reason();
}

StopReason run_clocked(ControlLoop& loop, LcmPort& port, const MonotonicClock& clock, const RunLimits& limits,
                       core::LatencyHistogram& wake_lateness) {
  StopCheck should_stop(loop, clock, limits);
  ReleaseSchedule schedule(loop.period_ns(), clock.now_ns() + loop.period_ns());
  while (!should_stop()) {
    if (!sleep_until_ns(schedule.next_release_ns())) continue;  // a signal: check it
    wake_lateness.record(static_cast<double>(clock.now_ns() - schedule.next_release_ns()) * 1e-3);
    port.drain();
    loop.step();
    loop.add_missed_release_points(schedule.advance(clock.now_ns()));
  }
  return should_stop.reason();
}

}  // namespace gpmpc::daemon
