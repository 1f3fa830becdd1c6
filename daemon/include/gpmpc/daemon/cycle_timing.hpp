// The timestamps of each commanded cycle, on the loop's clock
// (CLOCK_MONOTONIC in the daemon, shared by every process on the machine),
// so that a benchmark can join them by state seq with the simulator's
// publish times and split the state-to-command path into its parts.
// Storage is reserved at start-up; record() never allocates and drops
// (and counts) what does not fit.
#pragma once

#include <cstdint>
#include <vector>

namespace gpmpc::daemon {

struct CycleTiming {
  std::int64_t state_seq = -1;          // the state answered (-1: none, a hold without a state)
  std::int64_t kernel_received_ns = 0;  // the kernel received its datagram (0: not known, LCM's receive path)
  std::int64_t received_ns = 0;         // its message handler began (after the wake-up)
  std::int64_t decoded_ns = 0;          // decoded and validated
  std::int64_t step_start_ns = 0;       // the cycle's step began
  std::int64_t stepped_ns = 0;          // the controller (or the hold law) returned
  std::int64_t encoded_ns = 0;          // the command was encoded
  std::int64_t published_ns = 0;        // LCM's publish returned
};

class CycleTimingLog {
 public:
  explicit CycleTimingLog(std::size_t capacity) { rows_.reserve(capacity); }

  void record(const CycleTiming& row) noexcept {
    if (rows_.size() < rows_.capacity())
      rows_.push_back(row);
    else
      ++dropped_;
  }

  const std::vector<CycleTiming>& rows() const noexcept { return rows_; }
  std::int64_t dropped() const noexcept { return dropped_; }

 private:
  std::vector<CycleTiming> rows_;
  std::int64_t dropped_ = 0;
};

}  // namespace gpmpc::daemon
