// GP hyperparameters learned from the training data: the signal std σf and
// the length scale l of one output's squared-exponential kernel, chosen by
// maximising the log marginal likelihood of the targets (Rasmussen &
// Williams, eq. 5.8), with its analytic gradient (eq. 5.9), within bounds.
// The noise variances stay those of the data (the demonstrations'
// variance), and the prior mean stays the settings'.
//
//   log p(y | t) = −½ (y − μ)ᵀ (K + D)⁻¹ (y − μ) − ½ log det(K + D) − n/2 log 2π
//   ∂ log p / ∂θ = ½ tr((α αᵀ − (K + D)⁻¹) ∂K/∂θ),   α = (K + D)⁻¹ (y − μ)
//   with θ = log σf (∂K/∂θ = 2 K) and θ = log l (∂K/∂θ = K ∘ (tᵢ − tⱼ)²/l²).
//
// The optimiser works in log parameters (a scale-free problem: σf and l
// range over decades): projected BFGS on the box of the bounds with a
// backtracking (Armijo) line search along the projected path, from the
// given settings (clamped into the box) and from extra starts spread
// log-uniformly over it; the best end point wins. Deterministic: the same
// input gives the same result. One likelihood evaluation is one Cholesky
// of the n × n matrix K + D; a gradient, taken at accepted points only,
// adds the inverse (K + D)⁻¹, about six Choleskys' worth of work. A fit
// over n = 400 samples takes of the order of a second.
//
// Set-up work: allocates, may throw SetupError.
#pragma once

#include "gpmpc/core/gp/time_gp.hpp"

namespace gpmpc::core {

// The box the fit keeps σf (unit of the variable) and l (seconds) in.
// Valid: 0 < min ≤ max < inf for both (min == max pins that parameter).
struct HyperparameterBounds {
  double min_sigma_f = 1e-4;
  double max_sigma_f = 1e2;
  double min_length_scale_s = 0.01;
  double max_length_scale_s = 10.0;
};

struct HyperparameterFitOptions {
  HyperparameterBounds bounds;
  int max_iterations = 200;  // per start, ≥ 1
  // Starts: the given settings, plus this many more spread over the bounds
  // (the likelihood has local optima in l). ≥ 0.
  int extra_starts = 4;
  // Converged when the largest component of the projected gradient in log
  // parameters (components pushing out of the box at a bound do not count)
  // is at most this times max(1, |log p|). Relative, because log p sums n
  // terms and is computed to a relative precision only: with n = 400
  // samples |log p| is of the order 10³. > 0.
  double gradient_tolerance = 1e-6;
};

// The log marginal likelihood and its gradient with respect to log σf and
// log l.
struct LogLikelihood {
  double value = 0.0;
  double d_log_sigma_f = 0.0;
  double d_log_length_scale = 0.0;
};

// At the settings' σf, l and prior mean. Throws SetupError on invalid
// settings or data (as TimeGp does), or when K + D is not positive definite.
LogLikelihood log_marginal_likelihood(const GpSettings& settings, const GpTrainingData& data);

struct HyperparameterFit {
  GpSettings settings;                  // the fitted σf and l; the rest as given
  double log_likelihood = 0.0;          // at the fitted values
  double initial_log_likelihood = 0.0;  // at the given values (NaN: K + D not positive definite there)
  int iterations = 0;                   // over all starts
  int evaluations = 0;                  // likelihood evaluations over all starts
  bool converged = false;               // the best start met the gradient tolerance (or a bound)
  bool at_bound = false;                // a fitted value lies on its bound
};

// Throws SetupError on invalid data, settings, bounds or options (as
// TimeGp does), or when K + D is not positive definite at any start.
HyperparameterFit fit_hyperparameters(const GpSettings& initial, const GpTrainingData& data,
                                      const HyperparameterFitOptions& options = {});

}  // namespace gpmpc::core
