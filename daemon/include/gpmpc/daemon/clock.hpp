// The loop's sense of time, injected so that the loop logic runs under a
// test's fake clock as well as on CLOCK_MONOTONIC.
#pragma once

#include <cstdint>
#include <ctime>

namespace gpmpc::daemon {

class Clock {
 public:
  virtual ~Clock() = default;
  // Monotonic time, ns, from an arbitrary origin.
  virtual std::int64_t now_ns() const noexcept = 0;
};

// CLOCK_MONOTONIC.
class MonotonicClock final : public Clock {
 public:
  std::int64_t now_ns() const noexcept override;
};

// ns (of CLOCK_MONOTONIC, or a duration) as a timespec, for the sleeps
// and waits that take one.
timespec timespec_of_ns(std::int64_t ns) noexcept;

// A clock that moves only when told to (tests, replays).
class ManualClock final : public Clock {
 public:
  explicit ManualClock(std::int64_t start_ns = 0) noexcept : now_ns_(start_ns) {}
  std::int64_t now_ns() const noexcept override { return now_ns_; }
  void set_ns(std::int64_t t_ns) noexcept { now_ns_ = t_ns; }
  void advance_ns(std::int64_t dt_ns) noexcept { now_ns_ += dt_ns; }

 private:
  std::int64_t now_ns_;
};

}  // namespace gpmpc::daemon
