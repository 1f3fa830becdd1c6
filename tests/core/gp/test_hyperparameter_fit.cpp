// The GP hyperparameter fit: the log marginal likelihood against a dense
// computation by another route, its analytic gradient against central
// finite differences, recovery of known σf and l from data sampled from
// such a GP, the bounds, and the refusals.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "gpmpc/core/gp/hyperparameter_fit.hpp"
#include "gpmpc/core/setup_error.hpp"

using Catch::Matchers::Contains;
using gpmpc::core::fit_hyperparameters;
using gpmpc::core::GpSettings;
using gpmpc::core::GpTrainingData;
using gpmpc::core::HyperparameterFit;
using gpmpc::core::HyperparameterFitOptions;
using gpmpc::core::log_marginal_likelihood;
using gpmpc::core::SetupError;

namespace {

constexpr double kPi = 3.14159265358979323846;

GpSettings settings(double sigma_f, double length_scale_s, double prior_mean = 0.0) {
  GpSettings s;
  s.sigma_f = sigma_f;
  s.length_scale_s = length_scale_s;
  s.prior_mean = prior_mean;
  return s;
}

// A smooth signal on irregular times with noise that varies per sample.
GpTrainingData wavy_data(int n) {
  GpTrainingData d;
  for (int i = 0; i < n; ++i) {
    const double t = 0.05 * i + 0.01 * std::sin(3.0 * i);
    d.times_s.push_back(t);
    d.targets.push_back(std::sin(2.5 * t) + 0.3 * std::cos(7.0 * t) + 0.5);
    d.noise_variances.push_back(0.002 + 0.003 * (i % 4));
  }
  return d;
}

// n samples at 50 Hz of a zero-mean GP with the given σf and l, plus noise
// of variance about noise_variance (varying by ±50 % over time), drawn
// from N(0, K + D) with a seeded generator.
GpTrainingData gp_sample(int n, double sigma_f, double length_scale_s, double noise_variance, unsigned seed) {
  GpTrainingData d;
  for (int i = 0; i < n; ++i) {
    d.times_s.push_back(0.02 * i);
    d.noise_variances.push_back(noise_variance * (1.0 + 0.5 * std::sin(0.1 * i)));
  }
  Eigen::MatrixXd covariance(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double r = d.times_s[i] - d.times_s[j];
      covariance(i, j) = sigma_f * sigma_f * std::exp(-0.5 * r * r / (length_scale_s * length_scale_s));
    }
  for (int i = 0; i < n; ++i) covariance(i, i) += d.noise_variances[i];
  const Eigen::LLT<Eigen::MatrixXd> llt(covariance);
  REQUIRE(llt.info() == Eigen::Success);
  std::mt19937 generator(seed);
  std::normal_distribution<double> normal;
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) w(i) = normal(generator);
  const Eigen::VectorXd y = llt.matrixL() * w;
  d.targets.assign(y.data(), y.data() + n);
  return d;
}

// log p(y) by another route: the quadratic form through LDLT, the log
// determinant as the sum of the logs of the eigenvalues of K + D.
double dense_log_likelihood(const GpSettings& s, const GpTrainingData& d) {
  const int n = static_cast<int>(d.times_s.size());
  Eigen::MatrixXd a(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double r = d.times_s[i] - d.times_s[j];
      a(i, j) = s.sigma_f * s.sigma_f * std::exp(-r * r / (2.0 * s.length_scale_s * s.length_scale_s));
    }
  for (int i = 0; i < n; ++i) a(i, i) += d.noise_variances[i];
  Eigen::VectorXd residual(n);
  for (int i = 0; i < n; ++i) residual(i) = d.targets[i] - s.prior_mean;
  const double quadratic = residual.dot(a.ldlt().solve(residual));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(a, Eigen::EigenvaluesOnly);
  const double log_det = eigen.eigenvalues().array().log().sum();
  return -0.5 * quadratic - 0.5 * log_det - 0.5 * n * std::log(2.0 * kPi);
}

// The message of the SetupError f throws, or a text saying it threw none.
template <typename F>
std::string setup_error_of(F f) {
  try {
    f();
  } catch (const SetupError& e) {
    return e.what();
  } catch (...) {
    return "(another exception than SetupError)";
  }
  return "(no exception)";
}

double value_at(double log_sigma_f, double log_length_scale, double prior_mean, const GpTrainingData& d) {
  return log_marginal_likelihood(settings(std::exp(log_sigma_f), std::exp(log_length_scale), prior_mean), d).value;
}

}  // namespace

TEST_CASE("log marginal likelihood equals a dense computation by another route", "[gp][fit]") {
  const GpTrainingData d = wavy_data(60);
  for (const GpSettings& s : {settings(1.0, 0.2), settings(0.3, 0.05, 0.5), settings(4.0, 1.3, -1.0)}) {
    CAPTURE(s.sigma_f, s.length_scale_s, s.prior_mean);
    CHECK(log_marginal_likelihood(s, d).value == Approx(dense_log_likelihood(s, d)).epsilon(1e-10));
  }
}

TEST_CASE("log marginal likelihood gradient matches central finite differences", "[gp][fit]") {
  const GpTrainingData d = wavy_data(60);
  // Fourth-order central differences (error O(h⁴)) with a step large
  // enough that the rounding of the values (K + D is ill-conditioned at
  // long length scales) stays far below the tolerance.
  const double h = 1e-3;  // in log parameters
  const auto central = [h](const auto& f) { return (8.0 * (f(h) - f(-h)) - (f(2 * h) - f(-2 * h))) / (12.0 * h); };
  for (const GpSettings& s : {settings(1.0, 0.2), settings(0.3, 0.05, 0.5), settings(4.0, 1.3, -1.0),
                              settings(0.02, 0.5, 0.2), settings(2.0, 0.08)}) {
    CAPTURE(s.sigma_f, s.length_scale_s, s.prior_mean);
    const auto analytic = log_marginal_likelihood(s, d);
    const double x = std::log(s.sigma_f), z = std::log(s.length_scale_s), mu = s.prior_mean;
    const double fd_sigma = central([&](double e) { return value_at(x + e, z, mu, d); });
    const double fd_length = central([&](double e) { return value_at(x, z + e, mu, d); });
    CAPTURE(analytic.d_log_sigma_f, fd_sigma, analytic.d_log_length_scale, fd_length);
    CHECK(std::abs(analytic.d_log_sigma_f - fd_sigma) <= 1e-6 * std::abs(fd_sigma));
    CHECK(std::abs(analytic.d_log_length_scale - fd_length) <= 1e-6 * std::abs(fd_length));
  }
}

TEST_CASE("fit recovers sigma_f and l of the GP the data was sampled from", "[gp][fit]") {
  // 400 samples over 8 s, 32 length scales: the standard error of l̂ is a
  // few per cent, that of σ̂f (set by the number of independent stretches)
  // near 10 %; the tolerances are about 2-3 of them.
  const double sigma_f = 0.8, length_scale_s = 0.25;
  const GpTrainingData d = gp_sample(400, sigma_f, length_scale_s, 4e-4, 3);
  const GpSettings start = settings(2.0, 0.5);
  const HyperparameterFit fit = fit_hyperparameters(start, d);
  CAPTURE(fit.settings.sigma_f, fit.settings.length_scale_s, fit.log_likelihood, fit.iterations, fit.evaluations);
  CHECK(fit.settings.length_scale_s == Approx(length_scale_s).epsilon(0.10));
  CHECK(fit.settings.sigma_f == Approx(sigma_f).epsilon(0.25));
  CHECK(fit.converged);
  CHECK_FALSE(fit.at_bound);
  CHECK(fit.settings.prior_mean == start.prior_mean);
  CHECK(fit.settings.extrapolation == start.extrapolation);
  // A maximum: at least the likelihood at the start and at the true values,
  // and a stationary point.
  CHECK(fit.initial_log_likelihood == Approx(log_marginal_likelihood(start, d).value).epsilon(1e-12));
  CHECK(fit.log_likelihood >= fit.initial_log_likelihood);
  CHECK(fit.log_likelihood >= log_marginal_likelihood(settings(sigma_f, length_scale_s), d).value);
  const auto at_fit = log_marginal_likelihood(fit.settings, d);
  CHECK(at_fit.value == Approx(fit.log_likelihood).epsilon(1e-12));
  const double tolerance = HyperparameterFitOptions{}.gradient_tolerance * std::abs(fit.log_likelihood);
  CHECK(std::abs(at_fit.d_log_sigma_f) <= tolerance);
  CHECK(std::abs(at_fit.d_log_length_scale) <= tolerance);
  CHECK(fit.iterations > 0);
  CHECK(fit.evaluations > fit.iterations);
}

TEST_CASE("fit is deterministic and every start ends at the same optimum on unimodal data", "[gp][fit]") {
  const GpTrainingData d = gp_sample(200, 1.5, 0.3, 1e-3, 11);
  const HyperparameterFit a = fit_hyperparameters(settings(1.0, 0.2), d);
  const HyperparameterFit b = fit_hyperparameters(settings(1.0, 0.2), d);
  CHECK(a.settings.sigma_f == b.settings.sigma_f);
  CHECK(a.settings.length_scale_s == b.settings.length_scale_s);
  CHECK(a.log_likelihood == b.log_likelihood);
  CHECK(a.iterations == b.iterations);
  CHECK(a.evaluations == b.evaluations);
  HyperparameterFitOptions single;
  single.extra_starts = 0;
  const HyperparameterFit c = fit_hyperparameters(settings(0.01, 3.0), d, single);
  CHECK(c.settings.sigma_f == Approx(a.settings.sigma_f).epsilon(1e-4));
  CHECK(c.settings.length_scale_s == Approx(a.settings.length_scale_s).epsilon(1e-4));
}

TEST_CASE("fit clamps a start outside the bounds into them", "[gp][fit]") {
  const GpTrainingData d = gp_sample(200, 1.5, 0.3, 1e-3, 5);
  HyperparameterFitOptions options;
  options.extra_starts = 0;  // only the given start, clamped
  options.bounds.max_sigma_f = 10.0;
  options.bounds.max_length_scale_s = 2.0;
  const GpSettings outside = settings(500.0, 50.0);
  const HyperparameterFit fit = fit_hyperparameters(outside, d, options);
  CHECK(fit.settings.sigma_f <= options.bounds.max_sigma_f);
  CHECK(fit.settings.length_scale_s <= options.bounds.max_length_scale_s);
  CHECK(fit.converged);
  CHECK_FALSE(fit.at_bound);
  // initial_log_likelihood is at the given values, outside the box.
  CHECK(fit.initial_log_likelihood == Approx(log_marginal_likelihood(outside, d).value).epsilon(1e-12));
  const HyperparameterFit inside = fit_hyperparameters(settings(1.0, 0.2), d, options);
  CHECK(fit.settings.sigma_f == Approx(inside.settings.sigma_f).epsilon(1e-4));
  CHECK(fit.settings.length_scale_s == Approx(inside.settings.length_scale_s).epsilon(1e-4));
}

TEST_CASE("fit that wants to leave the bounds stops on them and says at_bound", "[gp][fit]") {
  const GpTrainingData d = gp_sample(200, 1.5, 0.3, 1e-3, 5);
  const HyperparameterFit free = fit_hyperparameters(settings(1.0, 0.2), d);
  REQUIRE_FALSE(free.at_bound);
  REQUIRE(free.settings.length_scale_s > 0.2);
  REQUIRE(free.settings.sigma_f > 0.5);

  SECTION("the length scale") {
    HyperparameterFitOptions options;
    options.bounds.max_length_scale_s = 0.2;
    const HyperparameterFit fit = fit_hyperparameters(settings(1.0, 0.1), d, options);
    CHECK(fit.settings.length_scale_s == 0.2);
    CHECK(fit.settings.sigma_f < options.bounds.max_sigma_f);
    CHECK(fit.at_bound);
    CHECK(fit.converged);
    CHECK(fit.log_likelihood < free.log_likelihood);
  }
  SECTION("sigma_f") {
    HyperparameterFitOptions options;
    options.bounds.max_sigma_f = 0.5;
    const HyperparameterFit fit = fit_hyperparameters(settings(0.1, 0.3), d, options);
    CHECK(fit.settings.sigma_f == 0.5);
    CHECK(fit.at_bound);
    CHECK(fit.converged);
  }
  SECTION("sigma_f towards zero: targets that are the prior mean") {
    GpTrainingData flat = d;
    for (double& y : flat.targets) y = 0.7;
    HyperparameterFitOptions options;
    options.bounds.min_sigma_f = 1e-3;
    const HyperparameterFit fit = fit_hyperparameters(settings(1.0, 0.2, 0.7), flat, options);
    CHECK(fit.settings.sigma_f == 1e-3);
    CHECK(fit.at_bound);
    CHECK(fit.log_likelihood >= fit.initial_log_likelihood);
  }
  SECTION("pinned bounds return them") {
    HyperparameterFitOptions options;
    options.bounds = {0.9, 0.9, 0.4, 0.4};
    const HyperparameterFit fit = fit_hyperparameters(settings(1.0, 0.2), d, options);
    CHECK(fit.settings.sigma_f == 0.9);
    CHECK(fit.settings.length_scale_s == 0.4);
    CHECK(fit.iterations == 0);
    CHECK(fit.at_bound);
    CHECK(fit.converged);
    CHECK(fit.log_likelihood == Approx(log_marginal_likelihood(settings(0.9, 0.4), d).value).epsilon(1e-12));
  }
}

TEST_CASE("fit and likelihood refuse invalid data, settings, bounds and options", "[gp][fit]") {
  const GpTrainingData good = wavy_data(10);
  const GpSettings s = settings(1.0, 0.2);
  const auto refuses = [&](const GpTrainingData& d, const std::string& text) {
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, d); }), Contains(text));
    CHECK_THAT(setup_error_of([&] { log_marginal_likelihood(s, d); }), Contains(text));
  };
  SECTION("empty data") { refuses(GpTrainingData{}, "the training data is empty"); }
  SECTION("mismatched sizes") {
    GpTrainingData d = good;
    d.targets.pop_back();
    refuses(d, "10 times but 9 targets and 10 noise variances");
  }
  SECTION("non-positive noise") {
    GpTrainingData d = good;
    d.noise_variances[3] = 0.0;
    refuses(d, "noise variance 3 must be positive and finite, got 0");
    d.noise_variances[3] = -1e-3;
    refuses(d, "noise variance 3 must be positive and finite");
  }
  SECTION("non-finite target") {
    GpTrainingData d = good;
    d.targets[2] = std::numeric_limits<double>::quiet_NaN();
    refuses(d, "training target 2 is not finite");
  }
  SECTION("duplicate time") {
    GpTrainingData d = good;
    d.times_s[5] = d.times_s[4];
    refuses(d, "time 5 duplicates time 4");
  }
  SECTION("K + D not positive definite") {
    GpTrainingData d;
    d.times_s = {0.0, 1e-12, 2e-12};
    d.targets = {0.0, 1.0, 0.0};
    d.noise_variances = {1e-40, 1e-40, 1e-40};
    refuses(d, "not positive definite");
  }
  SECTION("settings") {
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(settings(0.0, 0.2), good); }),
               Contains("sigma_f must be positive and finite, got 0"));
    CHECK_THAT(setup_error_of([&] { log_marginal_likelihood(settings(1.0, -0.2), good); }),
               Contains("the length scale l (seconds) must be positive and finite"));
    CHECK_THAT(
        setup_error_of([&] { fit_hyperparameters(settings(1.0, 0.2, std::numeric_limits<double>::infinity()), good); }),
        Contains("the prior mean must be finite"));
  }
  SECTION("bounds") {
    HyperparameterFitOptions o;
    o.bounds.min_sigma_f = 0.0;
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }),
               Contains("bounds.min_sigma_f must be positive and finite, got 0"));
    o = {};
    o.bounds.max_length_scale_s = std::numeric_limits<double>::infinity();
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }),
               Contains("bounds.max_length_scale_s must be positive and finite"));
    o = {};
    o.bounds.min_length_scale_s = 2.0;
    o.bounds.max_length_scale_s = 1.0;
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }),
               Contains("bounds.min_length_scale_s (2 s) is above bounds.max_length_scale_s (1 s)"));
    o = {};
    o.bounds.min_sigma_f = 3.0;
    o.bounds.max_sigma_f = 2.0;
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }),
               Contains("bounds.min_sigma_f (3) is above bounds.max_sigma_f (2)"));
  }
  SECTION("options") {
    HyperparameterFitOptions o;
    o.max_iterations = 0;
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }),
               Contains("max_iterations must be at least 1, got 0"));
    o = {};
    o.extra_starts = -1;
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }), Contains("extra_starts must be in [0, 1000]"));
    o = {};
    o.gradient_tolerance = 0.0;
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }),
               Contains("gradient_tolerance must be positive and finite"));
  }
  SECTION("messages name the fit") {
    HyperparameterFitOptions o;
    o.extra_starts = -1;
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, good, o); }), Contains("GP hyperparameter fit: "));
    // The data is checked as a GP checks it, with its messages.
    CHECK_THAT(setup_error_of([&] { fit_hyperparameters(s, GpTrainingData{}); }), Contains("GP set-up: "));
  }
}
