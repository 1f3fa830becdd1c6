#include "gpmpc/daemon/log_ring.hpp"

#include <chrono>

#include <spdlog/spdlog.h>

#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/daemon/skill_requests.hpp"
#include "gpmpc/daemon/state_validator.hpp"

namespace gpmpc::daemon {

const char* to_string(WatchdogCause cause) noexcept {
  switch (cause) {
    case WatchdogCause::kNone: return "none";
    case WatchdogCause::kNoState: return "no state yet";
    case WatchdogCause::kStale: return "state stale";
    case WatchdogCause::kBadState: return "bad state";
    case WatchdogCause::kOutOfEnvelope: return "state outside the plausibility envelope (model-free damping)";
  }
  return "unknown";
}

void write_log_record(const LogRecord& r) {
  const double t_s = static_cast<double>(r.time_ns) * 1e-9;
  switch (r.event) {
    case LogEvent::kModeChange:
      spdlog::info("[{:.3f}] mode: {} -> {} at skill time {:.3f} s", t_s, to_string(static_cast<DaemonMode>(r.a)),
                   to_string(static_cast<DaemonMode>(r.b)), r.x);
      break;
    case LogEvent::kWatchdogTrip:
      spdlog::warn("[{:.3f}] watchdog: {} (last accepted seq {}, {:.3f} s old): safe hold", t_s,
                   to_string(static_cast<WatchdogCause>(r.a)), r.b, r.x);
      break;
    case LogEvent::kStateRejected:
      spdlog::warn("[{:.3f}] state rejected: {} (seq {}; {:.0f} of this cause so far)", t_s,
                   to_string(static_cast<RejectCause>(r.a)), r.b, r.x);
      break;
    case LogEvent::kLeaseHeldElsewhere:
      spdlog::warn("[{:.3f}] the arm is leased to controller session {:016x} (state {}): not commanding", t_s, r.a,
                   r.b);
      break;
    case LogEvent::kStaleOnArrival:
      spdlog::warn("[{:.3f}] state {} was {:.3f} s old when handled: not used ({} so far)", t_s, r.a, r.x, r.b);
      break;
    case LogEvent::kLeaseFree:
      spdlog::info("[{:.3f}] the lease of controller session {:016x} has ended (state {}): taking the arm", t_s, r.a,
                   r.b);
      break;
    case LogEvent::kSenderRestart: spdlog::info("[{:.3f}] new state session: seq {} after {}", t_s, r.b, r.a); break;
    case LogEvent::kMissedRelease: spdlog::warn("[{:.3f}] missed {} release point(s), {} in all", t_s, r.a, r.b); break;
    case LogEvent::kOverrun: spdlog::warn("[{:.3f}] step {} overran the period: {:.0f} us", t_s, r.a, r.x); break;
    case LogEvent::kLateAnswer:
      spdlog::warn("[{:.3f}] the answer to state {} came {:.0f} us after it ({} late in all)", t_s, r.a, r.x, r.b);
      break;
    case LogEvent::kSkillRequest:
      spdlog::info("[{:.3f}] skill request {}: {} -> {} at skill time {:.3f} s", t_s, r.a,
                   to_string(static_cast<SkillAction>(r.b / 16)), to_string(static_cast<RequestResult>(r.b % 16)), r.x);
      break;
    case LogEvent::kSwitchSettled:
      spdlog::info("[{:.3f}] switch settled: the rate limit moved {} command(s), steps of at most {:.3f} N·m", t_s, r.a,
                   r.x);
      break;
    case LogEvent::kQpNotOptimal:
      spdlog::warn("[{:.3f}] QP status {} (fallback {}) at skill time {:.3f} s", t_s, r.a, r.b, r.x);
      break;
  }
}

LogWriter::LogWriter(LogRing& ring, int poll_ms) : ring_(ring), poll_ms_(poll_ms), thread_([this] { run(); }) {}

LogWriter::~LogWriter() { stop(); }

void LogWriter::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void LogWriter::run() {
  LogRecord record;
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    // The loop never signals this thread (that would take the lock); it
    // polls instead.
    wake_.wait_for(lock, std::chrono::milliseconds(poll_ms_), [this] { return stopping_; });
    const bool stopping = stopping_;
    lock.unlock();
    while (ring_.pop(record)) write_log_record(record);
    lock.lock();
    if (stopping) break;
  }
}

}  // namespace gpmpc::daemon
