// Whole-run distribution of a duration (wake-up lateness, compute time,
// message latency) in 1 µs bins: record() is O(1) and allocates nothing (the bins are reserved
// at construction), so the loop can keep one for hours; percentiles walk
// the bins at shutdown.
// The daemon and the simulator both keep them; it lives in core because
// both depend on core and neither on the other.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace gpmpc::core {

class LatencyHistogram {
 public:
  // Durations from 0 to max_us at 1 µs resolution; longer ones share an
  // overflow bin (their exact maximum is kept).
  explicit LatencyHistogram(int max_us = 100000) : bins_(static_cast<std::size_t>(std::max(1, max_us)) + 1, 0) {}

  void record(double us) noexcept {
    if (!(us >= 0.0)) us = 0.0;  // negative (clock granularity) or NaN
    const double last = static_cast<double>(bins_.size() - 1);
    const auto bin = static_cast<std::size_t>(std::min(std::floor(us), last));
    ++bins_[bin];
    ++count_;
    max_ = std::max(max_, us);
    sum_ += us;
  }

  std::int64_t count() const noexcept { return count_; }
  double max_us() const noexcept { return count_ ? max_ : std::numeric_limits<double>::quiet_NaN(); }
  double mean_us() const noexcept {
    return count_ ? sum_ / static_cast<double>(count_) : std::numeric_limits<double>::quiet_NaN();
  }

  // The smallest bin upper edge below which at least p % of the samples
  // lie (so within 1 µs above the true percentile), never above the
  // maximum; in the overflow bin, the maximum. NaN when empty.
  double percentile_us(double p) const noexcept {
    if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
    const double clamped = std::clamp(p, 0.0, 100.0);
    const auto rank =
        std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(clamped / 100.0 * static_cast<double>(count_))));
    std::int64_t seen = 0;
    for (std::size_t bin = 0; bin < bins_.size(); ++bin) {
      seen += bins_[bin];
      if (seen < rank) continue;
      const bool overflow = bin + 1 == bins_.size();
      return overflow ? max_ : std::min(static_cast<double>(bin + 1), max_);
    }
    return max_;
  }

 private:
  std::vector<std::int64_t> bins_;
  std::int64_t count_ = 0;
  double max_ = 0.0;
  double sum_ = 0.0;
};

}  // namespace gpmpc::core
