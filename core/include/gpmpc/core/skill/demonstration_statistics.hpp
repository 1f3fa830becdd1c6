// From a few demonstrations of one movement to the per-time mean and
// variance the GP cost is trained on. No I/O: the readers live in
// setup/ (demonstration_readers.hpp); this file only processes what they return.
//
// Demonstrations of one movement have different durations (LASA's GShape:
// 4.7–6.7 s). Two ways of putting them on one time axis:
//
//   Time normalisation (the paper's assumption of equal durations). Each
//   demo's time is scaled linearly onto [0, T], T the mean duration rounded
//   to the output period, and the demo is resampled there by linear
//   interpolation.
//
//   DTW alignment (beyond the paper). After time normalisation, each demo is
//   warped onto a reference demo's time axis by dynamic time warping of the
//   positions (all coordinates, Euclidean). The reference is the medoid: the
//   demo with the least total DTW cost to all the others (ties: the first).
//   DTW works on a fine uniform grid of `dtw_samples` points of normalised
//   time, with the symmetric step (i−1, j), (i, j−1), (i−1, j−1), both ends
//   matched, and a Sakoe–Chiba band of ±dtw_band_fraction of the grid so that
//   a warp cannot map most of one demo onto a single point of the other. The
//   aligned demo at reference point i is the demo read, by linear
//   interpolation, at the mean of the grid indices the warping path matched
//   to i; it is then resampled to the output period. What is left is spread
//   in space, not in timing.
//
// Statistics per output sample: the mean over demos and the unbiased
// variance (divisor n − 1; 0 with one demo).
//
// The variance reports compare three time axes: "as recorded" (every demo on
// its own clock from 0, held at its last value once it has ended, sampled
// over the longest demo), time-normalised and DTW-aligned. The figure of each
// is the mean over samples of the per-sample variance, summed over
// coordinates (unit²); removed fractions are relative to "as recorded".
#pragma once

#include <string>
#include <vector>

namespace gpmpc::core {

// One demonstration: strictly increasing times and one position series per
// coordinate, each as long as the times.
struct Demonstration {
  std::vector<double> times_s;
  std::vector<std::vector<double>> positions;  // [coordinate][sample]
};

// The demonstrations of one movement, all with the same coordinates.
struct DemonstrationSet {
  std::string name;
  std::vector<std::string> coordinate_names;  // e.g. {"x", "y"}
  std::string position_unit = "mm";
  std::vector<Demonstration> demos;
  int coordinates() const noexcept { return static_cast<int>(coordinate_names.size()); }
};

enum class TimeAlignment { kNormalised, kDynamicTimeWarping };

const char* to_string(TimeAlignment alignment) noexcept;

struct DemonstrationStatisticsOptions {
  double output_period_s = 0.02;  // 50 Hz, the GP's training rate
  TimeAlignment alignment = TimeAlignment::kNormalised;
  int dtw_samples = 400;           // fine grid for DTW, per demo
  double dtw_band_fraction = 0.2;  // Sakoe–Chiba half-width, fraction of the grid
};

// Per-sample mean and variance on a common time axis.
struct DemonstrationStatistics {
  std::string name;
  std::vector<std::string> coordinate_names;
  std::string position_unit;
  TimeAlignment alignment = TimeAlignment::kNormalised;
  int num_demos = 0;
  double duration_s = 0.0;                    // common duration T
  std::vector<double> times_s;                // 0, Δ, …, T
  std::vector<std::vector<double>> mean;      // [coordinate][sample]
  std::vector<std::vector<double>> variance;  // [coordinate][sample], unit²
  // The demos on the common axis, [demo][coordinate][sample] (plots).
  std::vector<std::vector<std::vector<double>>> aligned_demos;
  int reference_demo = -1;  // DTW only: the medoid
  int coordinates() const noexcept { return static_cast<int>(coordinate_names.size()); }
};

struct VarianceReport {
  double as_recorded = 0.0;  // unit², mean over samples, summed over coordinates
  double normalised = 0.0;
  double dtw = 0.0;
  double normalised_removed_fraction() const noexcept;  // 1 − normalised / as_recorded
  double dtw_removed_fraction() const noexcept;         // 1 − dtw / as_recorded
};

// Throws SetupError on an empty set, a demo with fewer than two samples,
// sizes that disagree, non-finite values or non-increasing times, or bad
// options.
void validate(const DemonstrationSet& set);
DemonstrationStatistics demonstration_statistics(const DemonstrationSet& set,
                                                 const DemonstrationStatisticsOptions& options = {});
VarianceReport variance_report(const DemonstrationSet& set, const DemonstrationStatisticsOptions& options = {});

// Building blocks, exposed for tests and tools.

// Position of coordinate c of a demo at time t by linear interpolation,
// held at the ends.
double interpolate(const Demonstration& demo, int coordinate, double t_s);

// DTW between two series of points (point k = {series[c][k]}), same
// coordinate count: the warping path as (i, j) pairs from (0, 0) to
// (na − 1, nb − 1), and its total cost (sum of Euclidean distances).
struct WarpingPath {
  std::vector<std::pair<int, int>> pairs;
  double cost = 0.0;
};
WarpingPath dynamic_time_warping(const std::vector<std::vector<double>>& a, const std::vector<std::vector<double>>& b,
                                 double band_fraction);

}  // namespace gpmpc::core
