#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "gpmpc/core/gp/time_gp.hpp"
#include "gpmpc/core/setup_error.hpp"

using Catch::Matchers::Contains;
using gpmpc::core::GpExtrapolation;
using gpmpc::core::GpSettings;
using gpmpc::core::GpTrainingData;
using gpmpc::core::NoiseRegion;
using gpmpc::core::SetupError;
using gpmpc::core::TimeGp;

namespace {

Eigen::VectorXd times(std::initializer_list<double> t) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(t.size()));
  Eigen::Index i = 0;
  for (double x : t) v(i++) = x;
  return v;
}

double se(double sigma_f, double l, double a, double b) {
  return sigma_f * sigma_f * std::exp(-(a - b) * (a - b) / (2 * l * l));
}

// A smooth signal sampled irregularly, with noise that varies per sample.
TimeGp wavy_gp(GpExtrapolation extrapolation) {
  GpTrainingData d;
  for (int i = 0; i < 25; ++i) {
    const double t = 0.08 * i + 0.01 * std::sin(3.0 * i);
    d.times_s.push_back(t);
    d.targets.push_back(std::sin(2.5 * t) + 0.3 * std::cos(7.0 * t));
    d.noise_variances.push_back(0.01 + 0.02 * (i % 3));
  }
  GpSettings s;
  s.sigma_f = 1.2;
  s.length_scale_s = 0.25;
  s.prior_mean = 0.1;
  s.extrapolation = extrapolation;
  return TimeGp(s, d);
}

}  // namespace

TEST_CASE("one training point gives the hand-derived posterior", "[gp]") {
  const double sf = 1.3, l = 0.7, t1 = 0.4, y1 = 0.9, v1 = 0.2, mu = -0.25;
  GpSettings s;
  s.sigma_f = sf;
  s.length_scale_s = l;
  s.prior_mean = mu;
  s.extrapolation = GpExtrapolation::kRevertToPrior;
  const TimeGp gp(s, {{t1}, {y1}, {v1}});

  for (double t : {-0.6, 0.4, 1.1, 2.9}) {
    CAPTURE(t);
    const double k = se(sf, l, t, t1);
    const double denom = sf * sf + v1;
    CHECK(gp.mean(t) == Approx(mu + k * (y1 - mu) / denom).epsilon(1e-12).margin(1e-14));
    CHECK(gp.variance(t) == Approx(sf * sf - k * k / denom).epsilon(1e-12).margin(1e-14));
    // m'(t) = ∂k(t, t1)/∂t (y1 - mu)/denom = -(t - t1)/l² k (y1 - mu)/denom.
    CHECK(gp.velocity_mean(t) == Approx(-(t - t1) / (l * l) * k * (y1 - mu) / denom).epsilon(1e-12).margin(1e-14));
    // var f'(t) = 1/l² sf² - (∂k/∂t)² / denom.
    const double dk = -(t - t1) / (l * l) * k;
    CHECK(gp.velocity_variance(t) == Approx(sf * sf / (l * l) - dk * dk / denom).epsilon(1e-12).margin(1e-14));
  }
}

TEST_CASE("two training points give the hand-derived posterior", "[gp]") {
  const double sf = 0.8, l = 0.3, ta = 0.0, tb = 0.25, ya = 1.0, yb = -0.5, va = 0.05, vb = 0.3;
  GpSettings s;
  s.sigma_f = sf;
  s.length_scale_s = l;
  s.extrapolation = GpExtrapolation::kRevertToPrior;
  const TimeGp gp(s, {{ta, tb}, {ya, yb}, {va, vb}});

  // (K + D)⁻¹ of a 2×2 matrix by hand.
  const double a = sf * sf + va, d = sf * sf + vb, b = se(sf, l, ta, tb);
  const double det = a * d - b * b;
  const double i11 = d / det, i22 = a / det, i12 = -b / det;
  for (double t : {-0.2, 0.1, 0.25, 0.6}) {
    CAPTURE(t);
    const double ka = se(sf, l, t, ta), kb = se(sf, l, t, tb);
    const double alpha_a = i11 * ya + i12 * yb, alpha_b = i12 * ya + i22 * yb;
    CHECK(gp.mean(t) == Approx(ka * alpha_a + kb * alpha_b).epsilon(1e-12).margin(1e-14));
    const double quad = ka * ka * i11 + 2 * ka * kb * i12 + kb * kb * i22;
    CHECK(gp.variance(t) == Approx(sf * sf - quad).epsilon(1e-12).margin(1e-14));
  }
  // Covariance between two query times.
  const double p = -0.1, q = 0.4;
  const double kpa = se(sf, l, p, ta), kpb = se(sf, l, p, tb), kqa = se(sf, l, q, ta), kqb = se(sf, l, q, tb);
  const double expected = se(sf, l, p, q) - (kpa * (i11 * kqa + i12 * kqb) + kpb * (i12 * kqa + i22 * kqb));
  CHECK(gp.covariance(times({p}), times({q}))(0, 0) == Approx(expected).epsilon(1e-12).margin(1e-14));
}

TEST_CASE("the derivative GP equals finite differences of the position GP", "[gp]") {
  const TimeGp gp = wavy_gp(GpExtrapolation::kRevertToPrior);
  const double h = 1e-4;  // s; l = 0.25 s, so truncation error ~ (h/l)² ~ 2e-7
  const Eigen::VectorXd a = times({0.13, 0.5, 1.02, 1.9, 2.3});
  const Eigen::VectorXd b = times({0.2, 0.71, 1.0, 1.5, 2.5});

  SECTION("velocity mean") {
    for (Eigen::Index i = 0; i < a.size(); ++i) {
      const double t = a(i);
      const double fd = (gp.mean(t + h) - gp.mean(t - h)) / (2 * h);
      CAPTURE(t);
      CHECK(gp.velocity_mean(t) == Approx(fd).epsilon(1e-6).margin(1e-9));
    }
  }
  SECTION("velocity covariance") {
    const Eigen::MatrixXd analytic = gp.velocity_covariance(a, b);
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(a.size());
    const Eigen::VectorXd ones_b = Eigen::VectorXd::Ones(b.size());
    const Eigen::MatrixXd fd =
        (gp.covariance(a + h * ones, b + h * ones_b) - gp.covariance(a + h * ones, b - h * ones_b) -
         gp.covariance(a - h * ones, b + h * ones_b) + gp.covariance(a - h * ones, b - h * ones_b)) /
        (4 * h * h);
    const double scale = analytic.cwiseAbs().maxCoeff();
    CHECK((analytic - fd).cwiseAbs().maxCoeff() / scale < 1e-6);
  }
  SECTION("position-velocity cross covariance") {
    const Eigen::MatrixXd analytic = gp.position_velocity_covariance(a, b);
    const Eigen::VectorXd ones_b = Eigen::VectorXd::Ones(b.size());
    const Eigen::MatrixXd fd = (gp.covariance(a, b + h * ones_b) - gp.covariance(a, b - h * ones_b)) / (2 * h);
    const double scale = analytic.cwiseAbs().maxCoeff();
    CHECK((analytic - fd).cwiseAbs().maxCoeff() / scale < 1e-6);
  }
  SECTION("the velocity variance is the diagonal of the velocity covariance") {
    const Eigen::MatrixXd c = gp.velocity_covariance(a, a);
    for (Eigen::Index i = 0; i < a.size(); ++i) CHECK(gp.velocity_variance(a(i)) == Approx(c(i, i)).epsilon(1e-12));
  }
}

TEST_CASE("extrapolation past the training data", "[gp]") {
  SECTION("hold last: the end value is held still") {
    const TimeGp gp = wavy_gp(GpExtrapolation::kHoldLast);
    const double last = gp.last_time_s();
    for (double t : {last + 0.01, last + 1.0, last + 100.0}) {
      CAPTURE(t);
      CHECK(gp.mean(t) == Approx(gp.mean(last)).epsilon(1e-14));
      CHECK(gp.variance(t) == Approx(gp.variance(last)).epsilon(1e-12));
      CHECK(gp.velocity_mean(t) == 0.0);
      CHECK(gp.velocity_variance(t) == 0.0);
    }
    // Before the first sample too.
    CHECK(gp.mean(gp.first_time_s() - 1.0) == Approx(gp.mean(gp.first_time_s())).epsilon(1e-14));
    // Inside, the same as the plain GP.
    const TimeGp plain = wavy_gp(GpExtrapolation::kRevertToPrior);
    CHECK(gp.mean(0.77) == Approx(plain.mean(0.77)).epsilon(1e-14));
    CHECK(gp.velocity_mean(0.77) == Approx(plain.velocity_mean(0.77)).epsilon(1e-14));
  }
  SECTION("revert to prior: mean and variance return to the prior") {
    const TimeGp gp = wavy_gp(GpExtrapolation::kRevertToPrior);
    const double far = gp.last_time_s() + 20 * gp.settings().length_scale_s;
    CHECK(gp.mean(far) == Approx(gp.settings().prior_mean).margin(1e-12));
    CHECK(gp.variance(far) == Approx(gp.kernel().signal_variance()).epsilon(1e-12));
  }
}

TEST_CASE("noise variance per region and between samples", "[gp]") {
  const std::vector<double> t = {0.0, 1.0, 1.99, 2.0, 3.5, 4.0, 7.0};
  const auto v = gpmpc::core::noise_variances_by_region(t, {{0.0, 1e3}, {2.0, 0.75}, {4.0, 0.05}});
  REQUIRE(v.size() == t.size());
  CHECK(v[0] == 1e6);
  CHECK(v[2] == 1e6);
  CHECK(v[3] == Approx(0.5625));
  CHECK(v[4] == Approx(0.5625));
  CHECK(v[5] == Approx(0.0025));
  CHECK(v[6] == Approx(0.0025));

  GpSettings s;
  const TimeGp gp(s, {{0.0, 1.0, 2.0}, {0.0, 0.0, 0.0}, {1.0, 3.0, 2.0}});
  CHECK(gp.noise_variance(-5.0) == 1.0);
  CHECK(gp.noise_variance(0.5) == Approx(2.0));
  CHECK(gp.noise_variance(1.75) == Approx(2.25));
  CHECK(gp.noise_variance(9.0) == 2.0);
  CHECK(gp.velocity_noise_variance(0.5) == Approx(2.0 / (0.2 * 0.2)));
}

TEST_CASE("bad training input is rejected with a message naming the problem", "[gp]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const GpTrainingData good{{0.0, 0.1, 0.2}, {1.0, 2.0, 3.0}, {0.1, 0.1, 0.1}};
  GpSettings s;

  auto with = [&](auto change) {
    GpTrainingData d = good;
    change(d);
    return d;
  };
  CHECK_THROWS_WITH(TimeGp(s, GpTrainingData{}), Contains("training data is empty"));
  CHECK_THROWS_WITH(TimeGp(s, with([](auto& d) { d.targets.pop_back(); })), Contains("3 times but 2 targets"));
  CHECK_THROWS_WITH(TimeGp(s, with([](auto& d) { d.times_s[1] = 0.2; })), Contains("time 2 duplicates time 1"));
  CHECK_THROWS_WITH(TimeGp(s, with([](auto& d) { d.times_s[2] = 0.05; })),
                    Contains("strictly increasing") && Contains("time 2"));
  CHECK_THROWS_WITH(TimeGp(s, with([=](auto& d) { d.times_s[1] = nan; })), Contains("training time 1 is not finite"));
  CHECK_THROWS_WITH(TimeGp(s, with([=](auto& d) { d.targets[0] = inf; })), Contains("training target 0 is not finite"));
  CHECK_THROWS_WITH(TimeGp(s, with([](auto& d) { d.noise_variances[2] = 0.0; })),
                    Contains("noise variance 2 must be positive"));
  CHECK_THROWS_WITH(TimeGp(s, with([=](auto& d) { d.noise_variances[0] = nan; })),
                    Contains("noise variance 0 must be positive"));
  CHECK_THROWS_AS(TimeGp(s, with([](auto& d) { d.noise_variances[1] = -1.0; })), SetupError);

  GpSettings bad = s;
  bad.sigma_f = 0.0;
  CHECK_THROWS_WITH(TimeGp(bad, good), Contains("sigma_f must be positive"));
  bad = s;
  bad.sigma_f = -2.0;
  CHECK_THROWS_WITH(TimeGp(bad, good), Contains("sigma_f must be positive"));
  bad = s;
  bad.length_scale_s = 0.0;
  CHECK_THROWS_WITH(TimeGp(bad, good), Contains("length scale l (seconds) must be positive"));
  bad = s;
  bad.length_scale_s = inf;
  CHECK_THROWS_WITH(TimeGp(bad, good), Contains("length scale"));
  bad = s;
  bad.prior_mean = nan;
  CHECK_THROWS_WITH(TimeGp(bad, good), Contains("prior mean must be finite"));

  CHECK_THROWS_WITH(gpmpc::core::noise_variances_by_region({0.0}, {}), Contains("table is empty"));
  CHECK_THROWS_WITH(gpmpc::core::noise_variances_by_region({0.0}, {{1.0, 1.0}, {0.5, 1.0}}), Contains("sorted"));
  CHECK_THROWS_WITH(gpmpc::core::noise_variances_by_region({0.0}, {{0.0, -1.0}}), Contains("standard deviation"));
}
