// Gaussian-process regression over time for one tracked state variable
// (a joint angle or an end-effector coordinate), and the derivative GP of its
// velocity.
//
// Model: f ~ GP(mu, k) with the squared-exponential kernel k and a constant
// prior mean mu (zero by default). The training inputs are times t_i, the
// targets y_i = f(t_i) + e_i with one noise variance per sample,
// e_i ~ N(0, sigma_n²(t_i)) (heteroscedastic: the demonstrations' variance
// there, or a value set per time region). Training factorises K + D once
// (Cholesky); afterwards
//   mean        m(t)        = mu + k(t, T) alpha,      alpha = (K + D)⁻¹ (y - mu)
//   covariance  S(a, b)     = k(a, b) - k(a, T) (K + D)⁻¹ k(T, b)
// and, differentiating the kernel (positions only are needed, nothing is
// differentiated numerically),
//   velocity mean        m'(t)    = ∂k(t, T)/∂t alpha
//   velocity covariance  S''(a, b) = ∂²k(a, b)/∂a∂b - ∂k(a, T)/∂a (K + D)⁻¹ ∂k(T, b)/∂b
//   cross covariance     cov(f(a), f'(b)) = ∂k(a, b)/∂b - k(a, T) (K + D)⁻¹ ∂k(T, b)/∂b.
//
// Outside the training interval [t_first, t_last] the behaviour is chosen
// by GpExtrapolation:
//   kHoldLast (default): the GP of g(t) = f(clamp(t, t_first, t_last)). The
//     mean holds the end value, the velocity mean and velocity covariance are
//     zero there (the variable is held still), the latent variance stays that
//     of the end point. This is what a skill that ends at a goal wants.
//   kRevertToPrior: the plain GP; the mean decays to mu and the variance
//     grows to sigma_f² within a few length scales.
//
// All of this is set-up work; it allocates and may throw SetupError. The
// per-step path reads a precomputed HorizonSchedule instead.
#pragma once

#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "gpmpc/core/gp/squared_exponential_kernel.hpp"

namespace gpmpc::core {

enum class GpExtrapolation { kHoldLast, kRevertToPrior };

const char* to_string(GpExtrapolation e) noexcept;

struct GpSettings {
  double sigma_f = 1.0;         // signal std, unit of the variable
  double length_scale_s = 0.2;  // l, seconds
  double prior_mean = 0.0;      // constant prior mean mu
  GpExtrapolation extrapolation = GpExtrapolation::kHoldLast;
};

// Training samples of one variable. noise_variances[i] is the VARIANCE
// sigma_n²(t_i) (square a standard deviation before putting it here).
struct GpTrainingData {
  std::vector<double> times_s;          // strictly increasing, s
  std::vector<double> targets;          // unit of the variable
  std::vector<double> noise_variances;  // > 0, unit²
};

// Noise given per time region: [start_s, next region's start) has std
// noise_std; the first region extends to -inf, the last to +inf.
struct NoiseRegion {
  double start_s;
  double noise_std;
};

// sigma_n² at each of the given times from a region table (sorted by
// start_s). Throws SetupError on an empty or unsorted table, or a
// non-positive std.
std::vector<double> noise_variances_by_region(const std::vector<double>& times_s,
                                              const std::vector<NoiseRegion>& regions);

// Throws SetupError naming the problem, as TimeGp's constructor does:
// empty data, mismatched sizes, NaN/Inf, non-increasing or duplicate
// times, non-positive sigma_f, l or noise.
void validate(const GpSettings& settings, const GpTrainingData& data);

class TimeGp {
 public:
  // Validates the settings and data and trains (Cholesky of K + D).
  // Throws SetupError naming the problem: empty data, mismatched sizes,
  // NaN/Inf, non-increasing or duplicate times, non-positive sigma_f, l or
  // noise, or K + D not positive definite.
  TimeGp(const GpSettings& settings, GpTrainingData data);

  const GpSettings& settings() const noexcept { return settings_; }
  const SquaredExponentialKernel& kernel() const noexcept { return kernel_; }
  int num_samples() const noexcept { return static_cast<int>(times_.size()); }
  double first_time_s() const noexcept { return times_(0); }
  double last_time_s() const noexcept { return times_(times_.size() - 1); }

  // Posterior at single times (latent f, without observation noise).
  double mean(double t_s) const;
  double velocity_mean(double t_s) const;
  double variance(double t_s) const;
  double velocity_variance(double t_s) const;

  // Posterior means and covariance matrices at batches of times.
  Eigen::VectorXd mean(const Eigen::VectorXd& t_s) const;
  Eigen::VectorXd velocity_mean(const Eigen::VectorXd& t_s) const;
  // cov(f(a_i), f(b_j))
  Eigen::MatrixXd covariance(const Eigen::VectorXd& a_s, const Eigen::VectorXd& b_s) const;
  // cov(f'(a_i), f'(b_j))
  Eigen::MatrixXd velocity_covariance(const Eigen::VectorXd& a_s, const Eigen::VectorXd& b_s) const;
  // cov(f(a_i), f'(b_j))
  Eigen::MatrixXd position_velocity_covariance(const Eigen::VectorXd& a_s, const Eigen::VectorXd& b_s) const;

  // The observation noise variance sigma_n²(t) at any time: linear
  // interpolation of the training samples' variances, held beyond the ends.
  // It makes the horizon covariances well posed (see HorizonSchedule).
  double noise_variance(double t_s) const noexcept;
  // The velocity counterpart, sigma_n²(t) / l²: the noise a velocity
  // estimated over one length scale from samples of that noise would carry.
  double velocity_noise_variance(double t_s) const noexcept;

  // Prepared kernel columns for a batch of query times: what every posterior
  // quantity at those times is built from. Exposed for HorizonSchedule.
  struct Columns {
    Eigen::VectorXd clamped;     // query times after extrapolation clamping
    Eigen::VectorXd inside;      // 1 where d(clamped)/dt = 1, else 0
    Eigen::MatrixXd whitened;    // L⁻¹ k(T, clamped), samples × queries
    Eigen::MatrixXd whitened_d;  // L⁻¹ ∂k(T, s)/∂s at s = clamped
  };
  Columns columns(const Eigen::VectorXd& t_s, bool with_derivative) const;

 private:
  double clamp_time(double t_s) const noexcept;
  bool inside(double t_s) const noexcept;

  GpSettings settings_;
  SquaredExponentialKernel kernel_;
  Eigen::VectorXd times_;            // T, s
  Eigen::VectorXd noise_variances_;  // D's diagonal
  Eigen::LLT<Eigen::MatrixXd> llt_;  // K + D = L Lᵀ
  Eigen::VectorXd alpha_;            // (K + D)⁻¹ (y - mu)
};

}  // namespace gpmpc::core
