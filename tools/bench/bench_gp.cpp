// gpmpc-bench-gp: how long the GP's start-up work takes (training, schedule
// precomputation) and how long the control loop's read of one step takes.
// Prints JSON on stdout, progress on stderr.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "gpmpc/core/gp/horizon_schedule.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using gpmpc::core::GpSettings;
using gpmpc::core::GpTrainingData;
using gpmpc::core::HorizonCovariance;
using gpmpc::core::HorizonGrid;
using gpmpc::core::HorizonSchedule;
using gpmpc::core::HorizonScheduleOptions;
using gpmpc::core::TimeGp;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
  return v[std::min(i, v.size() - 1)];
}

// The paper's planar joint-space set-up at 50 Hz over `duration_s`.
GpTrainingData training_data(int samples, double period_s) {
  GpTrainingData d;
  for (int i = 0; i < samples; ++i) {
    const double t = i * period_s;
    const double u = std::max(0.0, t - 2.0);
    d.times_s.push_back(t);
    d.targets.push_back(-1.2 + 0.8 * (1.0 - std::cos(0.9 * u)) + 0.3 * std::sin(2.1 * u));
  }
  d.noise_variances = gpmpc::core::noise_variances_by_region(d.times_s, {{0.0, 1e3}, {2.0, 0.75}, {4.0, 0.05}});
  return d;
}

GpSettings paper_settings() {
  GpSettings s;
  s.sigma_f = 30.0;
  s.length_scale_s = 0.2;
  return s;
}

nlohmann::json bench_training(int samples, int repetitions) {
  std::cerr << "training " << samples << " samples x" << repetitions << "\n";
  std::vector<double> ms;
  for (int r = 0; r < repetitions; ++r) {
    GpTrainingData d = training_data(samples, 0.02);
    const auto start = Clock::now();
    const TimeGp gp(paper_settings(), std::move(d));
    ms.push_back(1e3 * seconds_since(start));
  }
  return {{"samples", samples},
          {"repetitions", repetitions},
          {"median_ms", percentile(ms, 0.5)},
          {"min_ms", *std::min_element(ms.begin(), ms.end())},
          {"max_ms", *std::max_element(ms.begin(), ms.end())}};
}

nlohmann::json conditioning_json(const gpmpc::core::ScheduleConditioning& c) {
  auto range = [](const gpmpc::core::ConditionRange& r) {
    auto finite_or_null = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
    return nlohmann::json{
        {"min", finite_or_null(r.min)}, {"median", finite_or_null(r.median)}, {"max", finite_or_null(r.max)}};
  };
  nlohmann::json j = {{"position", range(c.position)}, {"velocity", range(c.velocity)}};
  if (c.latent_reported) {
    j["latent_position"] = range(c.latent_position);
    j["latent_velocity"] = range(c.latent_velocity);
    j["latent_position_windows_not_positive_definite"] = c.latent_position_nonpositive;
    j["latent_velocity_windows_not_positive_definite"] = c.latent_velocity_nonpositive;
  }
  return j;
}

template <int N>
nlohmann::json bench_schedule(HorizonCovariance form, int read_passes) {
  const double duration_s = 10.0;
  const TimeGp gp(paper_settings(), training_data(static_cast<int>(duration_s / 0.02) + 1, 0.02));
  HorizonGrid grid;
  grid.period_s = 0.01;
  grid.num_steps = static_cast<int>(std::lround(duration_s / grid.period_s)) + 1;
  HorizonScheduleOptions options;
  options.covariance = form;

  std::cerr << "schedule N=" << N << " " << to_string(form) << ": precompute\n";
  auto start = Clock::now();
  const HorizonSchedule<N> schedule(gp, grid, options);
  const double precompute_ms = 1e3 * seconds_since(start);

  // Conditioning of the latent windows, for comparison (diagnostics only).
  options.report_latent_conditioning = true;
  const HorizonSchedule<N> diagnosed(gp, grid, options);

  // The controller's read: one window copied into its own fixed-size buffers.
  struct Buffers {
    Eigen::Matrix<double, N, 1> mean, velocity_mean;
    Eigen::Matrix<double, N, N> precision, velocity_precision;
  };
  auto buffers = std::make_unique<Buffers>();
  std::cerr << "schedule N=" << N << " " << to_string(form) << ": " << read_passes << " read passes\n";
  std::vector<double> read_us;
  read_us.reserve(static_cast<std::size_t>(read_passes) * schedule.num_steps());
  double checksum = 0.0;
  for (int pass = 0; pass < read_passes; ++pass) {
    for (int k = 0; k < schedule.num_steps(); ++k) {
      start = Clock::now();
      const auto w = schedule.window(k);
      buffers->mean = w.position_mean;
      buffers->velocity_mean = w.velocity_mean;
      buffers->precision.noalias() = w.position_precision;
      buffers->velocity_precision.noalias() = w.velocity_precision;
      checksum += buffers->precision(N - 1, N - 1);
      read_us.push_back(1e6 * seconds_since(start));
    }
  }
  return {{"horizon", N},
          {"covariance", to_string(form)},
          {"skill_s", duration_s},
          {"training_samples", gp.num_samples()},
          {"control_steps", schedule.num_steps()},
          {"precompute_ms", precompute_ms},
          {"memory_mib", static_cast<double>(schedule.data().memory_bytes()) / (1 << 20)},
          {"read_us",
           {{"median", percentile(read_us, 0.5)},
            {"p99", percentile(read_us, 0.99)},
            {"max", *std::max_element(read_us.begin(), read_us.end())},
            {"reads", read_us.size()}}},
          {"condition_number", conditioning_json(diagnosed.conditioning())},
          {"checksum", checksum}};
}

}  // namespace

int main() {
  nlohmann::json out;
  out["benchmark"] = "gpmpc-bench-gp";
  out["setup"] =
      "sigma_f = 30, l = 0.2 s, noise std 1e3 / 0.75 / 0.05 on [0,2) / [2,4) / [4,inf) s, "
      "50 Hz training, 100 Hz control";
  out["training"] = {bench_training(300, 7), bench_training(2000, 3)};
  out["schedule"] = {bench_schedule<20>(HorizonCovariance::kFull, 20), bench_schedule<45>(HorizonCovariance::kFull, 20),
                     bench_schedule<20>(HorizonCovariance::kDiagonal, 20),
                     bench_schedule<45>(HorizonCovariance::kDiagonal, 20)};
  std::cout << out.dump(2) << "\n";
  return 0;
}
