// The Pearson correlation of two samples, shared by the planar and the LASA
// metrics (header-only: the LASA closed loop does not link the experiment
// library).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace gpmpc::experiment {

// NaN when the samples are empty, of different lengths, or either is
// constant (no correlation is defined); else in [−1, 1].
inline double pearson_correlation(const std::vector<double>& a, const std::vector<double>& b) {
  constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();
  if (a.empty() || a.size() != b.size()) return kUndefined;
  // Tested on the values, not on the variance: rounding makes a constant
  // sample's variance a tiny positive number.
  const auto constant = [](const std::vector<double>& v) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return *lo == *hi;
  };
  if (constant(a) || constant(b)) return kUndefined;
  const auto n = static_cast<double>(a.size());
  double mean_a = 0.0, mean_b = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) mean_a += a[k], mean_b += b[k];
  mean_a /= n;
  mean_b /= n;
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    ab += (a[k] - mean_a) * (b[k] - mean_b);
    aa += (a[k] - mean_a) * (a[k] - mean_a);
    bb += (b[k] - mean_b) * (b[k] - mean_b);
  }
  return std::clamp(ab / std::sqrt(aa * bb), -1.0, 1.0);
}

}  // namespace gpmpc::experiment
