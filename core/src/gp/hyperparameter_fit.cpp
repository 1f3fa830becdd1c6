#include "gpmpc/core/gp/hyperparameter_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;  // log(2π)
// The Armijo constant of the line search, its halvings, and the longest
// step in log parameters (a factor e² ≈ 7.4 in σf or l) one iteration takes.
constexpr double kArmijo = 1e-4;
constexpr int kMaxHalvings = 40;
constexpr double kMaxLogStep = 2.0;
constexpr int kMaxExtraStarts = 1000;

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  throw_setup_error("GP hyperparameter fit", parts...);
}

void check_positive_finite(double value, const char* name) {
  if (!std::isfinite(value) || value <= 0.0) fail(name, " must be positive and finite, got ", value);
}

void validate(const HyperparameterFitOptions& options) {
  const HyperparameterBounds& b = options.bounds;
  check_positive_finite(b.min_sigma_f, "bounds.min_sigma_f");
  check_positive_finite(b.max_sigma_f, "bounds.max_sigma_f");
  check_positive_finite(b.min_length_scale_s, "bounds.min_length_scale_s");
  check_positive_finite(b.max_length_scale_s, "bounds.max_length_scale_s");
  if (b.min_sigma_f > b.max_sigma_f)
    fail("bounds.min_sigma_f (", b.min_sigma_f, ") is above bounds.max_sigma_f (", b.max_sigma_f, ")");
  if (b.min_length_scale_s > b.max_length_scale_s)
    fail("bounds.min_length_scale_s (", b.min_length_scale_s, " s) is above bounds.max_length_scale_s (",
         b.max_length_scale_s, " s)");
  if (options.max_iterations < 1) fail("max_iterations must be at least 1, got ", options.max_iterations);
  if (options.extra_starts < 0 || options.extra_starts > kMaxExtraStarts)
    fail("extra_starts must be in [0, ", kMaxExtraStarts, "], got ", options.extra_starts);
  check_positive_finite(options.gradient_tolerance, "gradient_tolerance");
}

using Point = std::array<double, 2>;  // (log σf, log l)

// The likelihood of one data set as a function of (log σf, log l), with
// its working memory. value() factorises; gradient() reuses the last
// factorisation.
class Likelihood {
 public:
  Likelihood(const GpTrainingData& data, double prior_mean) {
    const Eigen::Index n = static_cast<Eigen::Index>(data.times_s.size());
    const Eigen::Map<const Eigen::VectorXd> t(data.times_s.data(), n);
    squared_distances_.resize(n, n);
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j; i < n; ++i) squared_distances_(i, j) = (t(i) - t(j)) * (t(i) - t(j));
    noise_ = Eigen::Map<const Eigen::VectorXd>(data.noise_variances.data(), n);
    residual_ = Eigen::Map<const Eigen::VectorXd>(data.targets.data(), n).array() - prior_mean;
    kernel_.resize(n, n);
    gram_.resize(n, n);
    llt_ = Eigen::LLT<Eigen::MatrixXd>(n);
  }

  // The log likelihood at x; false (value untouched) when K + D is not
  // positive definite there.
  bool value(const Point& x, double& value) {
    ++evaluations_;
    const double signal_variance = std::exp(2.0 * x[0]);
    inv_l2_ = std::exp(-2.0 * x[1]);
    const Eigen::Index n = residual_.size();
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j; i < n; ++i)
        kernel_(i, j) = signal_variance * std::exp(-0.5 * squared_distances_(i, j) * inv_l2_);
    gram_.triangularView<Eigen::Lower>() = kernel_;
    gram_.diagonal() += noise_;
    llt_.compute(gram_);  // reads the lower triangle only
    if (llt_.info() != Eigen::Success) return false;
    alpha_ = llt_.solve(residual_);
    const double log_det = 2.0 * llt_.matrixLLT().diagonal().array().log().sum();
    const double v = -0.5 * residual_.dot(alpha_) - 0.5 * log_det - 0.5 * static_cast<double>(n) * kLog2Pi;
    if (!std::isfinite(v)) return false;
    value = v;
    return true;
  }

  // ∂/∂(log σf, log l) at the point of the last successful value().
  Point gradient() {
    const Eigen::Index n = residual_.size();
    inverse_ = llt_.solve(Eigen::MatrixXd::Identity(n, n));
    // ½ Σᵢⱼ (αᵢαⱼ − Wᵢⱼ) ∂Kᵢⱼ over the lower triangle, off-diagonal terms twice.
    double d_sigma = 0.0, d_length = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const double diagonal = (alpha_(j) * alpha_(j) - inverse_(j, j)) * kernel_(j, j);
      d_sigma += 0.5 * diagonal;  // the diagonal's (tᵢ − tⱼ)² is 0
      for (Eigen::Index i = j + 1; i < n; ++i) {
        const double weighted = (alpha_(i) * alpha_(j) - inverse_(i, j)) * kernel_(i, j);
        d_sigma += weighted;
        d_length += weighted * squared_distances_(i, j);
      }
    }
    // ∂K/∂log σf = 2K; ∂K/∂log l = K ∘ (tᵢ − tⱼ)²/l².
    return {2.0 * d_sigma, d_length * inv_l2_};
  }

  int evaluations() const noexcept { return evaluations_; }

 private:
  Eigen::MatrixXd squared_distances_;  // (tᵢ − tⱼ)², lower triangle
  Eigen::VectorXd noise_;              // D's diagonal
  Eigen::VectorXd residual_;           // y − μ
  Eigen::MatrixXd kernel_;             // K, lower triangle
  Eigen::MatrixXd gram_;               // K + D, lower triangle
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Eigen::VectorXd alpha_;    // (K + D)⁻¹ (y − μ)
  Eigen::MatrixXd inverse_;  // (K + D)⁻¹
  double inv_l2_ = 1.0;      // 1/l² of the last value()
  int evaluations_ = 0;
};

struct Box {
  Point lower, upper;  // log bounds

  Point clamp(const Point& x) const {
    return {std::clamp(x[0], lower[0], upper[0]), std::clamp(x[1], lower[1], upper[1])};
  }
};

struct StartResult {
  bool ok = false;  // K + D positive definite at the start
  Point x{};
  double value = -std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool converged = false;
};

// Projected BFGS from x0 (clamped), maximising the likelihood, i.e.
// minimising φ = −log p with gradient G = −∇ log p.
StartResult maximise_from(Likelihood& likelihood, const Box& box, const Point& x0,
                          const HyperparameterFitOptions& options) {
  StartResult r;
  Point x = box.clamp(x0);
  double f = 0.0;
  if (!likelihood.value(x, f)) return r;
  r.ok = true;
  Point gradient = likelihood.gradient();
  Eigen::Matrix2d h = Eigen::Matrix2d::Identity();  // inverse Hessian estimate of φ
  bool first_update = true;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    const Eigen::Vector2d g(-gradient[0], -gradient[1]);
    // A parameter on a bound whose descent direction leaves the box is held.
    std::array<bool, 2> free{};
    double projected = 0.0;
    for (int i = 0; i < 2; ++i) {
      const bool pinned = box.lower[i] == box.upper[i];
      const bool held = (x[i] <= box.lower[i] && g(i) > 0.0) || (x[i] >= box.upper[i] && g(i) < 0.0);
      free[i] = !pinned && !held;
      if (free[i]) projected = std::max(projected, std::abs(g(i)));
    }
    if (projected <= options.gradient_tolerance * std::max(1.0, std::abs(f))) {
      r.converged = true;
      break;
    }
    ++r.iterations;
    bool accepted = false;
    Point next{};
    double next_f = 0.0;
    for (int attempt = 0; attempt < 2 && !accepted; ++attempt) {
      if (attempt == 1) {
        h.setIdentity();  // the quasi-Newton direction failed: steepest descent
        first_update = true;
      }
      Eigen::Vector2d d = Eigen::Vector2d::Zero();
      for (int i = 0; i < 2; ++i)
        for (int k = 0; k < 2; ++k)
          if (free[i] && free[k]) d(i) -= h(i, k) * g(k);
      if (d.dot(g) >= 0.0) {
        for (int i = 0; i < 2; ++i) d(i) = free[i] ? -g(i) : 0.0;
      }
      const double longest = d.cwiseAbs().maxCoeff();
      if (longest > kMaxLogStep) d *= kMaxLogStep / longest;
      double step = 1.0;
      for (int halving = 0; halving < kMaxHalvings; ++halving, step *= 0.5) {
        const Point trial = box.clamp({x[0] + step * d(0), x[1] + step * d(1)});
        if (trial == x) break;
        const double decrease = g(0) * (trial[0] - x[0]) + g(1) * (trial[1] - x[1]);  // < 0
        double trial_f = 0.0;
        if (likelihood.value(trial, trial_f) && -trial_f <= -f + kArmijo * decrease) {
          next = trial;
          next_f = trial_f;
          accepted = true;
          break;
        }
      }
      if (h == Eigen::Matrix2d::Identity()) break;  // steepest descent already tried
    }
    if (!accepted) break;  // no decrease along the gradient at this precision
    const Point next_gradient = likelihood.gradient();
    const Eigen::Vector2d s(next[0] - x[0], next[1] - x[1]);
    const Eigen::Vector2d y(-next_gradient[0] + gradient[0], -next_gradient[1] + gradient[1]);
    const double sy = s.dot(y);
    if (sy > 1e-12 * s.norm() * y.norm()) {
      if (first_update) {
        h = Eigen::Matrix2d::Identity() * (sy / y.squaredNorm());
        first_update = false;
      }
      const double rho = 1.0 / sy;
      const Eigen::Matrix2d left = Eigen::Matrix2d::Identity() - rho * s * y.transpose();
      h = left * h * left.transpose() + rho * s * s.transpose();
    }
    x = next;
    f = next_f;
    gradient = next_gradient;
  }
  r.x = x;
  r.value = f;
  return r;
}

// The j-th of k extra starts: l stratified over its log range, σf along a
// golden-ratio sequence over its own, so that no two starts share either.
Point extra_start(const Box& box, int j, int k) {
  constexpr double kGoldenFraction = 0.6180339887498949;
  const double u_length = (j + 0.5) / k;
  const double u_sigma = std::fmod(0.5 + (j + 1) * kGoldenFraction, 1.0);
  return {box.lower[0] + u_sigma * (box.upper[0] - box.lower[0]),
          box.lower[1] + u_length * (box.upper[1] - box.lower[1])};
}

// exp(x), or the bound itself when x is the bound's logarithm.
double from_log(double x, double log_lower, double log_upper, double lower, double upper) {
  if (x == log_lower) return lower;
  if (x == log_upper) return upper;
  return std::exp(x);
}

}  // namespace

LogLikelihood log_marginal_likelihood(const GpSettings& settings, const GpTrainingData& data) {
  validate(settings, data);
  Likelihood likelihood(data, settings.prior_mean);
  const Point x{std::log(settings.sigma_f), std::log(settings.length_scale_s)};
  LogLikelihood result;
  if (!likelihood.value(x, result.value))
    fail("K + D is not positive definite for ", data.times_s.size(), " samples (sigma_f = ", settings.sigma_f,
         ", l = ", settings.length_scale_s, " s): the noise variances are too small for samples this close");
  const Point gradient = likelihood.gradient();
  result.d_log_sigma_f = gradient[0];
  result.d_log_length_scale = gradient[1];
  return result;
}

HyperparameterFit fit_hyperparameters(const GpSettings& initial, const GpTrainingData& data,
                                      const HyperparameterFitOptions& options) {
  validate(initial, data);
  validate(options);
  const HyperparameterBounds& b = options.bounds;
  const Box box{{std::log(b.min_sigma_f), std::log(b.min_length_scale_s)},
                {std::log(b.max_sigma_f), std::log(b.max_length_scale_s)}};
  Likelihood likelihood(data, initial.prior_mean);

  HyperparameterFit fit;
  fit.settings = initial;
  const Point given{std::log(initial.sigma_f), std::log(initial.length_scale_s)};
  if (!likelihood.value(given, fit.initial_log_likelihood))
    fit.initial_log_likelihood = std::numeric_limits<double>::quiet_NaN();

  StartResult best;
  for (int j = -1; j < options.extra_starts; ++j) {
    const Point start = j < 0 ? given : extra_start(box, j, options.extra_starts);
    const StartResult r = maximise_from(likelihood, box, start, options);
    fit.iterations += r.iterations;
    if (r.ok && (!best.ok || r.value > best.value)) best = r;
  }
  fit.evaluations = likelihood.evaluations();
  if (!best.ok)
    fail("K + D is not positive definite at any start for ", data.times_s.size(),
         " samples: the noise variances are too small for samples this close");
  fit.settings.sigma_f = from_log(best.x[0], box.lower[0], box.upper[0], b.min_sigma_f, b.max_sigma_f);
  fit.settings.length_scale_s =
      from_log(best.x[1], box.lower[1], box.upper[1], b.min_length_scale_s, b.max_length_scale_s);
  fit.log_likelihood = best.value;
  fit.converged = best.converged;
  fit.at_bound =
      best.x[0] == box.lower[0] || best.x[0] == box.upper[0] || best.x[1] == box.lower[1] || best.x[1] == box.upper[1];
  return fit;
}

}  // namespace gpmpc::core
