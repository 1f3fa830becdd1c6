#include "gpmpc/core/skill/demonstration_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"

namespace gpmpc::core {
namespace {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  throw_setup_error("demonstrations", parts...);
}

using Series = std::vector<std::vector<double>>;  // [coordinate][sample]

void validate_options(const DemonstrationStatisticsOptions& o) {
  if (!(o.output_period_s > 0.0) || !std::isfinite(o.output_period_s))
    fail("output_period_s must be positive, got ", o.output_period_s);
  if (o.dtw_samples < 2) fail("dtw_samples must be at least 2, got ", o.dtw_samples);
  if (!(o.dtw_band_fraction > 0.0 && o.dtw_band_fraction <= 1.0))
    fail("dtw_band_fraction must be in (0, 1], got ", o.dtw_band_fraction);
}

double duration(const Demonstration& d) { return d.times_s.back() - d.times_s.front(); }

// The common duration: the mean, rounded to a whole number of periods.
double common_duration(const DemonstrationSet& set, double period_s) {
  double sum = 0.0;
  for (const auto& d : set.demos) sum += duration(d);
  const double mean = sum / static_cast<double>(set.demos.size());
  return std::max(1.0, std::round(mean / period_s)) * period_s;
}

std::vector<double> uniform_grid(double duration_s, int samples) {
  std::vector<double> t(static_cast<std::size_t>(samples));
  for (int k = 0; k < samples; ++k) t[static_cast<std::size_t>(k)] = duration_s * k / (samples - 1);
  return t;
}

// A demo on normalised time u in [0, 1], sampled at the given u values.
Series sample_normalised(const Demonstration& d, const std::vector<double>& u) {
  const int nc = static_cast<int>(d.positions.size());
  Series s(static_cast<std::size_t>(nc), std::vector<double>(u.size()));
  const double t0 = d.times_s.front(), span = duration(d);
  for (int c = 0; c < nc; ++c)
    for (std::size_t k = 0; k < u.size(); ++k) s[static_cast<std::size_t>(c)][k] = interpolate(d, c, t0 + u[k] * span);
  return s;
}

// Linear interpolation of a uniformly sampled series at fractional index x.
double at_fractional_index(const std::vector<double>& v, double x) {
  const double clamped = std::clamp(x, 0.0, static_cast<double>(v.size() - 1));
  const std::size_t i = std::min(static_cast<std::size_t>(clamped), v.size() - 2);
  const double w = clamped - static_cast<double>(i);
  return (1.0 - w) * v[i] + w * v[i + 1];
}

// Mean and unbiased variance over demos per sample, [demo][coordinate][sample].
void moments(const std::vector<Series>& demos, Series& mean, Series& variance) {
  const std::size_t nd = demos.size(), nc = demos[0].size(), ns = demos[0][0].size();
  mean.assign(nc, std::vector<double>(ns, 0.0));
  variance.assign(nc, std::vector<double>(ns, 0.0));
  for (std::size_t c = 0; c < nc; ++c)
    for (std::size_t k = 0; k < ns; ++k) {
      double m = 0.0;
      for (std::size_t d = 0; d < nd; ++d) m += demos[d][c][k];
      m /= static_cast<double>(nd);
      double v = 0.0;
      for (std::size_t d = 0; d < nd; ++d) v += (demos[d][c][k] - m) * (demos[d][c][k] - m);
      mean[c][k] = m;
      variance[c][k] = nd > 1 ? v / static_cast<double>(nd - 1) : 0.0;
    }
}

double mean_total_variance(const std::vector<Series>& demos) {
  Series mean, variance;
  moments(demos, mean, variance);
  double total = 0.0;
  for (const auto& v : variance)
    for (double x : v) total += x;
  return total / static_cast<double>(variance[0].size());
}

// Time-normalised demos on the output grid.
std::vector<Series> normalised_demos(const DemonstrationSet& set, const std::vector<double>& times_s) {
  std::vector<double> u(times_s.size());
  for (std::size_t k = 0; k < u.size(); ++k) u[k] = times_s[k] / times_s.back();
  std::vector<Series> out;
  for (const auto& d : set.demos) out.push_back(sample_normalised(d, u));
  return out;
}

struct DtwResult {
  std::vector<Series> demos;  // on the output grid
  int reference = 0;
};

DtwResult dtw_demos(const DemonstrationSet& set, const std::vector<double>& times_s,
                    const DemonstrationStatisticsOptions& o) {
  const int m = o.dtw_samples;
  std::vector<double> u(static_cast<std::size_t>(m));
  for (int k = 0; k < m; ++k) u[static_cast<std::size_t>(k)] = static_cast<double>(k) / (m - 1);
  std::vector<Series> fine;
  for (const auto& d : set.demos) fine.push_back(sample_normalised(d, u));
  const std::size_t nd = fine.size();

  // Medoid under the DTW cost.
  std::vector<double> total(nd, 0.0);
  for (std::size_t a = 0; a < nd; ++a)
    for (std::size_t b = a + 1; b < nd; ++b) {
      const double cost = dynamic_time_warping(fine[a], fine[b], o.dtw_band_fraction).cost;
      total[a] += cost;
      total[b] += cost;
    }
  const int reference = static_cast<int>(std::min_element(total.begin(), total.end()) - total.begin());
  const Series& ref = fine[static_cast<std::size_t>(reference)];

  DtwResult result;
  result.reference = reference;
  const std::size_t nc = ref.size();
  for (std::size_t d = 0; d < nd; ++d) {
    // Mean matched index of the demo for every reference index.
    std::vector<double> matched_sum(static_cast<std::size_t>(m), 0.0);
    std::vector<int> matched_count(static_cast<std::size_t>(m), 0);
    const WarpingPath path = dynamic_time_warping(ref, fine[d], o.dtw_band_fraction);
    for (const auto& [i, j] : path.pairs) {
      matched_sum[static_cast<std::size_t>(i)] += j;
      ++matched_count[static_cast<std::size_t>(i)];
    }
    Series warped(nc, std::vector<double>(static_cast<std::size_t>(m)));
    for (std::size_t i = 0; i < static_cast<std::size_t>(m); ++i) {
      const double j = matched_sum[i] / matched_count[i];
      for (std::size_t c = 0; c < nc; ++c) warped[c][i] = at_fractional_index(fine[d][c], j);
    }
    // Onto the output grid (the reference's normalised time).
    Series out(nc, std::vector<double>(times_s.size()));
    for (std::size_t k = 0; k < times_s.size(); ++k) {
      const double x = times_s[k] / times_s.back() * (m - 1);
      for (std::size_t c = 0; c < nc; ++c) out[c][k] = at_fractional_index(warped[c], x);
    }
    result.demos.push_back(std::move(out));
  }
  return result;
}

}  // namespace

const char* to_string(TimeAlignment alignment) noexcept {
  switch (alignment) {
    case TimeAlignment::kNormalised: return "normalised";
    case TimeAlignment::kDynamicTimeWarping: return "dtw";
  }
  return "unknown";
}

double VarianceReport::normalised_removed_fraction() const noexcept {
  return as_recorded > 0.0 ? 1.0 - normalised / as_recorded : 0.0;
}
double VarianceReport::dtw_removed_fraction() const noexcept {
  return as_recorded > 0.0 ? 1.0 - dtw / as_recorded : 0.0;
}

void validate(const DemonstrationSet& set) {
  if (set.demos.empty()) fail(set.name, ": no demonstrations");
  const std::size_t nc = set.coordinate_names.size();
  if (nc == 0) fail(set.name, ": no coordinates");
  for (std::size_t d = 0; d < set.demos.size(); ++d) {
    const Demonstration& demo = set.demos[d];
    const std::size_t ns = demo.times_s.size();
    if (ns < 2) fail(set.name, ": demo ", d, " has ", ns, " samples, at least 2 are needed");
    if (demo.positions.size() != nc)
      fail(set.name, ": demo ", d, " has ", demo.positions.size(), " coordinates, expected ", nc);
    for (std::size_t k = 0; k < ns; ++k) {
      if (!std::isfinite(demo.times_s[k])) fail(set.name, ": demo ", d, " time ", k, " is not finite");
      if (k > 0 && !(demo.times_s[k] > demo.times_s[k - 1]))
        fail(set.name, ": demo ", d, " times are not strictly increasing at sample ", k);
    }
    for (std::size_t c = 0; c < nc; ++c) {
      if (demo.positions[c].size() != ns)
        fail(set.name, ": demo ", d, " coordinate ", c, " has ", demo.positions[c].size(), " samples, times have ", ns);
      for (std::size_t k = 0; k < ns; ++k)
        if (!std::isfinite(demo.positions[c][k]))
          fail(set.name, ": demo ", d, " coordinate ", c, " sample ", k, " is not finite");
    }
  }
}

double interpolate(const Demonstration& demo, int coordinate, double t_s) {
  const auto& t = demo.times_s;
  const auto& p = demo.positions[static_cast<std::size_t>(coordinate)];
  if (t_s <= t.front()) return p.front();
  if (t_s >= t.back()) return p.back();
  const std::size_t hi = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t_s) - t.begin());
  const std::size_t lo = hi - 1;
  const double w = (t_s - t[lo]) / (t[hi] - t[lo]);
  return (1.0 - w) * p[lo] + w * p[hi];
}

WarpingPath dynamic_time_warping(const std::vector<std::vector<double>>& a, const std::vector<std::vector<double>>& b,
                                 double band_fraction) {
  if (a.empty() || a.size() != b.size()) fail("DTW: the series have different coordinate counts");
  const int na = static_cast<int>(a[0].size()), nb = static_cast<int>(b[0].size());
  if (na < 1 || nb < 1) fail("DTW: empty series");
  // Band around the diagonal, wide enough to join the two corners.
  const double slope = nb > 1 && na > 1 ? static_cast<double>(nb - 1) / (na - 1) : 0.0;
  const int band = std::max(1, static_cast<int>(std::ceil(band_fraction * std::max(na, nb))));
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> cost(static_cast<std::size_t>(na) * nb, inf);
  auto at = [&](int i, int j) -> double& { return cost[static_cast<std::size_t>(i) * nb + j]; };
  auto distance = [&](int i, int j) {
    double s = 0.0;
    for (std::size_t c = 0; c < a.size(); ++c) {
      const double e = a[c][static_cast<std::size_t>(i)] - b[c][static_cast<std::size_t>(j)];
      s += e * e;
    }
    return std::sqrt(s);
  };
  for (int i = 0; i < na; ++i) {
    const int centre = static_cast<int>(std::lround(i * slope));
    for (int j = std::max(0, centre - band); j <= std::min(nb - 1, centre + band); ++j) {
      double best = (i == 0 && j == 0) ? 0.0 : inf;
      if (i > 0) best = std::min(best, at(i - 1, j));
      if (j > 0) best = std::min(best, at(i, j - 1));
      if (i > 0 && j > 0) best = std::min(best, at(i - 1, j - 1));
      if (best < inf) at(i, j) = best + distance(i, j);
    }
  }
  WarpingPath path;
  path.cost = at(na - 1, nb - 1);
  if (!std::isfinite(path.cost)) fail("DTW: the band (", band_fraction, ") does not join the two ends");
  int i = na - 1, j = nb - 1;
  path.pairs.emplace_back(i, j);
  while (i > 0 || j > 0) {
    // Prefer the diagonal on ties: it keeps the warp as short as possible.
    double best = inf;
    int bi = i, bj = j;
    if (i > 0 && j > 0 && at(i - 1, j - 1) <= best) best = at(i - 1, j - 1), bi = i - 1, bj = j - 1;
    if (i > 0 && at(i - 1, j) < best) best = at(i - 1, j), bi = i - 1, bj = j;
    if (j > 0 && at(i, j - 1) < best) best = at(i, j - 1), bi = i, bj = j - 1;
    i = bi;
    j = bj;
    path.pairs.emplace_back(i, j);
  }
  std::reverse(path.pairs.begin(), path.pairs.end());
  return path;
}

DemonstrationStatistics demonstration_statistics(const DemonstrationSet& set,
                                                 const DemonstrationStatisticsOptions& options) {
  validate(set);
  validate_options(options);
  DemonstrationStatistics s;
  s.name = set.name;
  s.coordinate_names = set.coordinate_names;
  s.position_unit = set.position_unit;
  s.alignment = options.alignment;
  s.num_demos = static_cast<int>(set.demos.size());
  s.duration_s = common_duration(set, options.output_period_s);
  // Before the sample count is rounded to an int.
  if (!(s.duration_s / options.output_period_s <= kMaxSkillSteps))
    fail("the demonstrations last ", s.duration_s, " s: more than ", kMaxSkillSteps, " samples of ",
         options.output_period_s, " s");
  const int samples = static_cast<int>(std::lround(s.duration_s / options.output_period_s)) + 1;
  s.times_s = uniform_grid(s.duration_s, samples);
  if (options.alignment == TimeAlignment::kNormalised) {
    s.aligned_demos = normalised_demos(set, s.times_s);
  } else {
    DtwResult r = dtw_demos(set, s.times_s, options);
    s.aligned_demos = std::move(r.demos);
    s.reference_demo = r.reference;
  }
  moments(s.aligned_demos, s.mean, s.variance);
  return s;
}

VarianceReport variance_report(const DemonstrationSet& set, const DemonstrationStatisticsOptions& options) {
  validate(set);
  validate_options(options);
  VarianceReport r;
  // As recorded: own clocks from 0, held at the end, over the longest demo.
  double longest = 0.0;
  for (const auto& d : set.demos) longest = std::max(longest, duration(d));
  const int raw_samples = static_cast<int>(std::ceil(longest / options.output_period_s)) + 1;
  std::vector<Series> raw;
  for (const auto& d : set.demos) {
    Series s(d.positions.size(), std::vector<double>(static_cast<std::size_t>(raw_samples)));
    for (std::size_t c = 0; c < d.positions.size(); ++c)
      for (int k = 0; k < raw_samples; ++k)
        s[c][static_cast<std::size_t>(k)] =
            interpolate(d, static_cast<int>(c), d.times_s.front() + k * options.output_period_s);
    raw.push_back(std::move(s));
  }
  r.as_recorded = mean_total_variance(raw);
  DemonstrationStatisticsOptions o = options;
  o.alignment = TimeAlignment::kNormalised;
  r.normalised = mean_total_variance(demonstration_statistics(set, o).aligned_demos);
  o.alignment = TimeAlignment::kDynamicTimeWarping;
  r.dtw = mean_total_variance(demonstration_statistics(set, o).aligned_demos);
  return r;
}

}  // namespace gpmpc::core
