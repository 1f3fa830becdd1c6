#include "gpmpc/daemon/clock.hpp"

#include <cerrno>
#include <ctime>

#include "gpmpc/daemon/release_schedule.hpp"

namespace gpmpc::daemon {

std::int64_t MonotonicClock::now_ns() const noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

timespec timespec_of_ns(std::int64_t ns) noexcept {
  timespec t{};
  t.tv_sec = static_cast<time_t>(ns / 1000000000);
  t.tv_nsec = static_cast<long>(ns % 1000000000);
  return t;
}

bool sleep_until_ns(std::int64_t t_ns) noexcept {
  const timespec t = timespec_of_ns(t_ns);
  return clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) != EINTR;
}

}  // namespace gpmpc::daemon
