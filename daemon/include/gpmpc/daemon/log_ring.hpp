// Logging from the control loop without formatting or allocating there: the
// loop pushes fixed-size records into a preallocated single-producer /
// single-consumer ring; a low-priority thread (LogWriter) pops and formats
// them with spdlog. A full ring drops the record and counts it.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

namespace gpmpc::daemon {

enum class LogEvent : std::int8_t {
  kModeChange,          // a = old mode code, b = new mode code, x = skill time s
  kWatchdogTrip,        // a = WatchdogCause, b = last accepted seq, x = age of that state s
  kStateRejected,       // a = rejection index (controller_status_t::REJECT_*), b = seq (-1 if undecoded),
                        // x = rejections of that cause so far
  kLeaseHeldElsewhere,  // a = the lease holder's session, b = state seq
  kLeaseFree,           // a = the former holder's session, b = state seq
  kStaleOnArrival,      // a = state seq, b = such states so far, x = its age s
  kSenderRestart,       // a = old last seq, b = new first seq
  kMissedRelease,       // a = release points missed at once, b = total
  kOverrun,             // a = step count, x = compute time us
  kQpNotOptimal,        // a = QP status code, b = fallback (core::MpcFallback), x = skill time s
  kLateAnswer,          // a = state seq, b = late answers in all, x = state arrival to publish us
  kSkillRequest,        // a = request id, b = SkillAction code · 16 + RequestResult code, x = skill time s
  kSwitchSettled,       // a = steps the rate limit moved, x = the largest step it allowed N·m
};

enum class WatchdogCause : std::int8_t { kNone, kNoState, kStale, kBadState, kOutOfEnvelope };

const char* to_string(WatchdogCause cause) noexcept;

struct LogRecord {
  std::int64_t time_ns = 0;  // loop clock
  LogEvent event = LogEvent::kModeChange;
  std::int64_t a = 0;
  std::int64_t b = 0;
  double x = 0.0;
};

class LogRing {
 public:
  static constexpr std::size_t kCapacity = 1024;  // a power of two

  // Producer side (the loop): wait-free, never allocates.
  bool push(const LogRecord& record) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    if (head - tail >= kCapacity) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    records_[head & (kCapacity - 1)] = record;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side (the log thread).
  bool pop(LogRecord& record) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    const std::size_t head = head_.load(std::memory_order_acquire);
    if (tail == head) return false;
    record = records_[tail & (kCapacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  std::int64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::array<LogRecord, kCapacity> records_{};
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::atomic<std::int64_t> dropped_{0};
};

// Formats one record as a log line (the log thread, and shutdown).
void write_log_record(const LogRecord& record);

// The low-priority thread that empties the ring every poll_ms and writes
// the records with spdlog; stop() drains what is left.
class LogWriter {
 public:
  explicit LogWriter(LogRing& ring, int poll_ms = 20);
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;
  void stop();

 private:
  void run();
  LogRing& ring_;
  int poll_ms_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace gpmpc::daemon
