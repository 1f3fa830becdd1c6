#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Cholesky>

#include "gpmpc/core/gp/horizon_schedule.hpp"
#include "support/allocation_counter.hpp"

using Catch::Matchers::Contains;
using gpmpc::core::GpSettings;
using gpmpc::core::GpTrainingData;
using gpmpc::core::HorizonCovariance;
using gpmpc::core::HorizonGrid;
using gpmpc::core::HorizonSchedule;
using gpmpc::core::HorizonScheduleOptions;
using gpmpc::core::TimeGp;

namespace {

constexpr int kN = 20;
constexpr double kTrainingPeriod = 0.02;  // 50 Hz
constexpr double kControlPeriod = 0.01;   // 100 Hz
constexpr double kDuration = 8.0;

// The paper's planar joint-space set-up: a 2 s static region, then a smooth
// movement; sigma_f = 30, l = 0.2 s, noise std 1e3 on [0, 2), 0.75 on
// [2, 4), 0.05 after.
TimeGp planar_joint_gp(double (*reference)(double)) {
  GpTrainingData d;
  for (int i = 0; i * kTrainingPeriod <= kDuration + 1e-9; ++i) d.times_s.push_back(i * kTrainingPeriod);
  for (double t : d.times_s) d.targets.push_back(reference(t));
  d.noise_variances = gpmpc::core::noise_variances_by_region(d.times_s, {{0.0, 1e3}, {2.0, 0.75}, {4.0, 0.05}});
  GpSettings s;
  s.sigma_f = 30.0;
  s.length_scale_s = 0.2;
  return TimeGp(s, d);
}

double joint_reference(double t) {
  const double u = std::max(0.0, t - 2.0);
  return -1.2 + 0.8 * (1.0 - std::cos(0.9 * u)) + 0.3 * std::sin(2.1 * u);
}

HorizonGrid planar_grid() {
  HorizonGrid g;
  g.start_s = 0.0;
  g.period_s = kControlPeriod;
  g.num_steps = static_cast<int>(std::lround(kDuration / kControlPeriod)) + 1;
  return g;
}

Eigen::VectorXd horizon_times(const HorizonGrid& g, int step, int n) {
  Eigen::VectorXd t(n);
  for (int j = 0; j < n; ++j) t(j) = g.start_s + (step + 1 + j) * g.period_s;
  return t;
}

}  // namespace

TEST_CASE("windows of the paper's planar set-up are symmetric positive definite", "[gp]") {
  const TimeGp gp = planar_joint_gp(joint_reference);
  HorizonScheduleOptions options;
  options.report_latent_conditioning = true;
  const HorizonSchedule<kN> schedule(gp, planar_grid(), options);
  REQUIRE(schedule.num_steps() == 801);

  Eigen::LLT<Eigen::Matrix<double, kN, kN>> llt;
  int not_pd = 0;
  double asymmetry = 0.0;
  for (int k = 0; k < schedule.num_steps(); ++k) {
    const auto w = schedule.window(k);
    for (const auto* p : {&w.position_precision, &w.velocity_precision}) {
      asymmetry = std::max(asymmetry, (*p - p->transpose()).cwiseAbs().maxCoeff());
      llt.compute(*p);
      if (llt.info() != Eigen::Success) ++not_pd;
    }
  }
  CHECK(asymmetry == 0.0);
  CHECK(not_pd == 0);

  // What is inverted is well conditioned; the latent windows are not.
  const auto& c = schedule.conditioning();
  INFO("position cond " << c.position.min << " .. " << c.position.max << ", velocity " << c.velocity.min << " .. "
                        << c.velocity.max << ", latent position max " << c.latent_position.max
                        << ", latent velocity max " << c.latent_velocity.max);
  CHECK(c.position.min >= 1.0);
  CHECK(c.position.max < 1e8);
  CHECK(c.velocity.max < 1e8);
  REQUIRE(c.latent_reported);
  CHECK(c.latent_position.max > 1e9);
  CHECK(c.latent_velocity.max > 1e9);
}

TEST_CASE("variance in the 1e3 region is at least 1e4 times the 0.05 region's", "[gp]") {
  const TimeGp gp = planar_joint_gp(joint_reference);
  const HorizonSchedule<kN> schedule(gp, planar_grid());
  // Step 50 (0.5 s) has its whole horizon in [0, 2); step 550 (5.5 s) in [4, 8].
  const auto high = schedule.window(50);
  const auto low = schedule.window(550);
  const double high_var = high.position_std.array().square().minCoeff();
  const double low_var = low.position_std.array().square().maxCoeff();
  CAPTURE(high_var, low_var);
  CHECK(high_var >= 1e4 * low_var);
  // The latent posterior alone too: the noisy region hardly informs the GP.
  CHECK(gp.variance(1.0) >= 1e4 * gp.variance(6.0));
}

TEST_CASE("schedule windows equal the directly computed statistics", "[gp]") {
  const TimeGp gp = planar_joint_gp(joint_reference);
  const HorizonGrid grid = planar_grid();
  const HorizonSchedule<kN> schedule(gp, grid);
  // Steps across region boundaries, the column-block boundary and the end,
  // where the horizon runs past the training data.
  for (int step : {0, 185, 399, 511, 512, 700, 790, 800}) {
    CAPTURE(step);
    const Eigen::VectorXd t = horizon_times(grid, step, kN);
    const auto w = schedule.window(step);
    CHECK(w.time_s == Approx(step * kControlPeriod));
    CHECK((w.position_mean - gp.mean(t)).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((w.velocity_mean - gp.velocity_mean(t)).cwiseAbs().maxCoeff() < 1e-9);
    const auto direct = gpmpc::core::observation_covariances(gp, t);
    const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(kN, kN);
    CHECK((w.position_precision * direct.position - identity).cwiseAbs().maxCoeff() < 1e-6);
    CHECK((w.velocity_precision * direct.velocity - identity).cwiseAbs().maxCoeff() < 1e-6);
    CHECK((w.position_std.array().square().matrix() - direct.position.diagonal()).cwiseAbs().maxCoeff() <
          1e-9 * direct.position.diagonal().maxCoeff());
  }
}

TEST_CASE("the diagonal variant inverts only the diagonal", "[gp]") {
  const TimeGp gp = planar_joint_gp(joint_reference);
  const HorizonGrid grid = planar_grid();
  HorizonScheduleOptions options;
  options.covariance = HorizonCovariance::kDiagonal;
  const HorizonSchedule<kN> schedule(gp, grid, options);
  for (int step : {10, 300, 650}) {
    const auto w = schedule.window(step);
    const auto direct = gpmpc::core::observation_covariances(gp, horizon_times(grid, step, kN));
    const Eigen::Matrix<double, kN, kN> off =
        w.position_precision - Eigen::Matrix<double, kN, kN>(w.position_precision.diagonal().asDiagonal());
    CHECK(off.cwiseAbs().maxCoeff() == 0.0);
    CHECK((w.position_precision.diagonal().cwiseInverse() - direct.position.diagonal()).cwiseAbs().maxCoeff() <
          1e-9 * direct.position.diagonal().maxCoeff());
    CHECK((w.velocity_precision.diagonal().cwiseInverse() - direct.velocity.diagonal()).cwiseAbs().maxCoeff() <
          1e-9 * direct.velocity.diagonal().maxCoeff());
  }
  CHECK(schedule.conditioning().position.max >= 1.0);
}

TEST_CASE("past the last step a read returns the last window", "[gp]") {
  const TimeGp gp = planar_joint_gp(joint_reference);
  const HorizonSchedule<kN> schedule(gp, planar_grid());
  const auto last = schedule.window(schedule.num_steps() - 1);
  const auto past = schedule.window(schedule.num_steps() + 1000);
  const auto before = schedule.window(-3);
  CHECK(past.position_mean.data() == last.position_mean.data());
  CHECK(before.position_mean.data() == schedule.window(0).position_mean.data());
  // The horizon past the training data holds the end value still.
  CHECK(last.velocity_mean.cwiseAbs().maxCoeff() < 1e-12);
  CHECK((last.position_mean.array() - gp.mean(kDuration)).abs().maxCoeff() < 1e-12);
}

TEST_CASE("reading the schedule allocates nothing", "[gp][alloc]") {
  const TimeGp gp = planar_joint_gp(joint_reference);
  const HorizonSchedule<kN> schedule(gp, planar_grid());
  // What a controller does with a window: copy it into its own fixed-size
  // buffers (and past the end, which clamps).
  struct Buffers {
    Eigen::Matrix<double, kN, 1> mean, velocity_mean;
    Eigen::Matrix<double, kN, kN> precision, velocity_precision;
  };
  auto buffers = std::make_unique<Buffers>();
  double checksum = 0.0;
  gpmpc::test::NoAllocationGuard guard;
  for (int k = -2; k < schedule.num_steps() + 5; ++k) {
    const auto w = schedule.window(k);
    buffers->mean = w.position_mean;
    buffers->velocity_mean = w.velocity_mean;
    buffers->precision.noalias() = w.position_precision;
    buffers->velocity_precision.noalias() = w.velocity_precision;
    checksum += buffers->precision(0, 0) + buffers->mean(kN - 1);
  }
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
  CHECK(std::isfinite(checksum));
}

TEST_CASE("a grid that does not fit is rejected with a message", "[gp]") {
  const TimeGp gp = planar_joint_gp(joint_reference);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto grid_with = [](auto change) {
    HorizonGrid g = planar_grid();
    change(g);
    return g;
  };
  CHECK_THROWS_WITH(HorizonSchedule<kN>(gp, grid_with([](auto& g) { g.period_s = 0.0; })),
                    Contains("control period must be positive"));
  CHECK_THROWS_WITH(HorizonSchedule<kN>(gp, grid_with([=](auto& g) { g.period_s = nan; })),
                    Contains("control period must be positive"));
  CHECK_THROWS_WITH(HorizonSchedule<kN>(gp, grid_with([](auto& g) { g.num_steps = 0; })),
                    Contains("at least one control step"));
  CHECK_THROWS_WITH(HorizonSchedule<kN>(gp, grid_with([=](auto& g) { g.start_s = nan; })),
                    Contains("start time must be finite"));
  CHECK_THROWS_WITH(HorizonSchedule<kN>(gp, grid_with([](auto& g) { g.start_s = -1.0; })),
                    Contains("before the first training time"));
  CHECK_THROWS_WITH(HorizonSchedule<64>(gp, grid_with([](auto& g) { g.num_steps = 10'000'000; })), Contains("MiB"));
  CHECK_THROWS_WITH(gpmpc::core::HorizonScheduleData(gp, planar_grid(), 0, {}), Contains("horizon must be in"));
  CHECK_THROWS_WITH(gpmpc::core::HorizonScheduleData(gp, planar_grid(), gpmpc::core::kMaxHorizon + 1, {}),
                    Contains("horizon must be in"));
}

TEST_CASE("the allocation guard sees an allocation", "[gp][alloc]") {
  // Keeps the no-allocation tests honest: the counter is live in this binary.
  gpmpc::test::NoAllocationGuard guard;
  auto* heap = new std::vector<double>(16, 1.0);
  const auto allocations = guard.stop();
  delete heap;
  CHECK(allocations >= 2);
}
