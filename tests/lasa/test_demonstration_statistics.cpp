#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <catch2/catch.hpp>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/demonstration_statistics.hpp"

namespace core = gpmpc::core;

namespace {

// A smooth 2-D stroke over normalised time u ∈ [0, 1].
double stroke(int coordinate, double u) {
  return coordinate == 0 ? 30.0 * std::cos(3.0 * u) - 30.0 : 20.0 * std::sin(4.0 * u) * (1.0 - u);
}

// The stroke over `duration_s`, its normalised time warped by `warp`.
template <typename Warp>
core::Demonstration demo_of(double duration_s, Warp warp, int samples = 1000) {
  core::Demonstration d;
  d.positions.resize(2);
  for (int k = 0; k < samples; ++k) {
    const double u = static_cast<double>(k) / (samples - 1);
    d.times_s.push_back(u * duration_s);
    for (int c = 0; c < 2; ++c) d.positions[static_cast<std::size_t>(c)].push_back(stroke(c, warp(u)));
  }
  return d;
}

core::DemonstrationSet set_of(std::vector<core::Demonstration> demos) {
  core::DemonstrationSet s;
  s.name = "synthetic";
  s.coordinate_names = {"x", "y"};
  s.demos = std::move(demos);
  return s;
}

double max_variance(const core::DemonstrationStatistics& s) {
  double m = 0.0;
  for (const auto& v : s.variance)
    for (double x : v) m = std::max(m, x);
  return m;
}

const auto identity = [](double u) { return u; };
// Monotone (derivative 1 + 0.14π cos(πu) ≥ 0.56) and fixes both ends.
const auto warp = [](double u) { return u + 0.14 * std::sin(M_PI * u); };

}  // namespace

TEST_CASE("time normalisation: the same stroke drawn at different speeds has no spread", "[lasa][statistics]") {
  const auto set = set_of({demo_of(4.0, identity), demo_of(6.0, identity), demo_of(5.3, identity)});
  const auto s = core::demonstration_statistics(set);
  // Common duration: the mean (5.1 s) on the 50 Hz grid.
  CHECK(s.duration_s == Approx(5.1));
  REQUIRE(s.times_s.size() == 256);
  CHECK(s.times_s[1] == Approx(0.02));
  CHECK(max_variance(s) < 1e-6);
  CHECK(s.mean[0].front() == Approx(stroke(0, 0.0)));
  CHECK(s.mean[1].back() == Approx(stroke(1, 1.0)).margin(1e-12));

  // As recorded the three disagree in timing; normalising removes all of it.
  const auto report = core::variance_report(set);
  CHECK(report.as_recorded > 10.0);
  CHECK(report.normalised_removed_fraction() > 0.9999);
}

TEST_CASE("DTW: a time-warped copy aligns to (almost) zero spread", "[lasa][statistics]") {
  const auto set = set_of({demo_of(5.0, identity), demo_of(5.0, warp)});
  core::DemonstrationStatisticsOptions normalised;
  const auto before = core::demonstration_statistics(set, normalised);
  core::DemonstrationStatisticsOptions dtw;
  dtw.alignment = core::TimeAlignment::kDynamicTimeWarping;
  const auto after = core::demonstration_statistics(set, dtw);
  REQUIRE(after.aligned_demos.size() == 2);
  // Equal durations: normalisation leaves the warp's spread; DTW removes it
  // down to the resolution of its grid.
  CHECK(max_variance(before) > 10.0);
  CHECK(max_variance(after) < 1e-3 * max_variance(before));
  double max_gap = 0.0;
  for (int c = 0; c < 2; ++c)
    for (std::size_t k = 0; k < after.times_s.size(); ++k)
      max_gap = std::max(max_gap, std::abs(after.aligned_demos[0][static_cast<std::size_t>(c)][k] -
                                           after.aligned_demos[1][static_cast<std::size_t>(c)][k]));
  CHECK(max_gap < 0.2);  // against a stroke 60 units across
  const auto report = core::variance_report(set);
  CHECK(report.dtw < 1e-3 * report.normalised);
  CHECK(report.dtw_removed_fraction() > report.normalised_removed_fraction());
}

TEST_CASE("DTW path: known answer, ends, monotone steps", "[lasa][statistics]") {
  const std::vector<std::vector<double>> a{{0.0, 1.0, 2.0}}, b{{0.0, 0.0, 1.0, 2.0}};
  const auto p = core::dynamic_time_warping(a, b, 1.0);
  CHECK(p.cost == 0.0);
  const std::vector<std::pair<int, int>> expected{{0, 0}, {0, 1}, {1, 2}, {2, 3}};
  CHECK(p.pairs == expected);

  const std::vector<std::vector<double>> c{{0.0, 3.0, 1.0, 5.0, 2.0}}, d{{1.0, 4.0, 4.0, 2.0, 0.0, 1.0}};
  const auto q = core::dynamic_time_warping(c, d, 1.0);
  REQUIRE(!q.pairs.empty());
  CHECK(q.pairs.front() == std::make_pair(0, 0));
  CHECK(q.pairs.back() == std::make_pair(4, 5));
  double cost = 0.0;
  for (std::size_t k = 0; k < q.pairs.size(); ++k) {
    cost +=
        std::abs(c[0][static_cast<std::size_t>(q.pairs[k].first)] - d[0][static_cast<std::size_t>(q.pairs[k].second)]);
    if (k == 0) continue;
    const int di = q.pairs[k].first - q.pairs[k - 1].first, dj = q.pairs[k].second - q.pairs[k - 1].second;
    CHECK((di == 0 || di == 1));
    CHECK((dj == 0 || dj == 1));
    CHECK(di + dj >= 1);
  }
  CHECK(q.cost == Approx(cost));
}

TEST_CASE("per-sample mean and unbiased variance", "[lasa][statistics]") {
  const auto set = set_of({demo_of(2.0, [](double) { return 0.0; }), demo_of(2.0, [](double) { return 1.0; })});
  const auto s = core::demonstration_statistics(set);
  const double x0 = stroke(0, 0.0), x1 = stroke(0, 1.0);
  CHECK(s.mean[0][10] == Approx(0.5 * (x0 + x1)));
  CHECK(s.variance[0][10] == Approx((x0 - x1) * (x0 - x1) / 2.0));  // divisor n − 1 = 1
  CHECK(s.num_demos == 2);
}

TEST_CASE("bad demonstrations are rejected with a message", "[lasa][statistics]") {
  using Catch::Matchers::Contains;
  CHECK_THROWS_WITH(core::demonstration_statistics(set_of({})), Contains("no demonstrations"));
  auto d = demo_of(1.0, identity, 5);
  d.times_s[3] = d.times_s[2];
  CHECK_THROWS_WITH(core::demonstration_statistics(set_of({d})), Contains("demo 0") && Contains("strictly increasing"));
  auto e = demo_of(1.0, identity, 5);
  e.positions[1].pop_back();
  CHECK_THROWS_AS(core::demonstration_statistics(set_of({e})), core::SetupError);
}

namespace {

// The least cost over every monotone warping path from (i, j) to the end,
// by exhaustive recursion (no table): an independent check of the DP.
double brute_force_dtw(const std::vector<std::vector<double>>& a, const std::vector<std::vector<double>>& b,
                       std::size_t i, std::size_t j) {
  double d2 = 0.0;
  for (std::size_t c = 0; c < a.size(); ++c) d2 += (a[c][i] - b[c][j]) * (a[c][i] - b[c][j]);
  const double here = std::sqrt(d2);
  const std::size_t na = a[0].size(), nb = b[0].size();
  if (i + 1 == na && j + 1 == nb) return here;
  double best = std::numeric_limits<double>::infinity();
  if (i + 1 < na) best = std::min(best, brute_force_dtw(a, b, i + 1, j));
  if (j + 1 < nb) best = std::min(best, brute_force_dtw(a, b, i, j + 1));
  if (i + 1 < na && j + 1 < nb) best = std::min(best, brute_force_dtw(a, b, i + 1, j + 1));
  return here + best;
}

}  // namespace

TEST_CASE("DTW: the least cost over every warping path, checked by exhaustion", "[lasa][statistics]") {
  std::mt19937 rng(2026);
  std::uniform_int_distribution<int> length(1, 6);
  std::uniform_real_distribution<double> value(-2.0, 2.0);
  for (int trial = 0; trial < 60; ++trial) {
    const auto series = [&](int n) {
      std::vector<std::vector<double>> s(2, std::vector<double>(static_cast<std::size_t>(n)));
      for (auto& coordinate : s)
        for (double& v : coordinate) v = value(rng);
      return s;
    };
    const auto a = series(length(rng)), b = series(length(rng));
    CAPTURE(trial, a[0].size(), b[0].size());
    // A band as wide as the grid: every path is allowed.
    const auto p = core::dynamic_time_warping(a, b, 1.0);
    CHECK(p.cost == Approx(brute_force_dtw(a, b, 0, 0)).epsilon(1e-12));
  }
}
