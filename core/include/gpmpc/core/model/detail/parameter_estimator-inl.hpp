// Template bodies of ParameterEstimator<Nq>; included by parameter_estimator.hpp only.
#pragma once

#include <string>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

inline void validate(const ParameterEstimatorSettings& s) {
  const auto refuse = [](const std::string& what) { throw SetupError("adaptive model: " + what); };
  const auto positive = [&](Scalar value, const char* name) {
    if (!(std::isfinite(value) && value > 0.0)) refuse(std::string(name) + " must be > 0 and finite");
  };
  positive(s.period_s, "period_s");
  if (!(s.forgetting > 0.0 && s.forgetting <= 1.0)) refuse("forgetting must be in (0, 1]");
  positive(s.torque_noise_nm, "torque_noise_nm");
  positive(s.prior_relative, "prior_relative");
  positive(s.prior_floor_mass_kg, "prior_floor_mass_kg");
  positive(s.prior_floor_moment_kgm, "prior_floor_moment_kgm");
  positive(s.prior_floor_inertia_kgm2, "prior_floor_inertia_kgm2");
  positive(s.prior_floor_friction, "prior_floor_friction");
  if (!(std::isfinite(s.min_speed_radps) && s.min_speed_radps >= 0.0)) refuse("min_speed_radps must be >= 0");
  positive(s.max_step_fraction, "max_step_fraction");
  if (!(s.min_mass_fraction > 0.0 && s.min_mass_fraction < 1.0)) refuse("min_mass_fraction must be in (0, 1)");
  if (!(std::isfinite(s.min_second_moment_kgm2) && s.min_second_moment_kgm2 >= 0.0))
    refuse("min_second_moment_kgm2 must be >= 0");
  if (!(std::isfinite(s.fallback_residual_ratio) && s.fallback_residual_ratio >= 1.0))
    refuse("fallback_residual_ratio must be >= 1");
  if (s.warm_up_updates < 0) refuse("warm_up_updates must be >= 0");
  if (s.fallback_window_updates < 1) refuse("fallback_window_updates must be >= 1");
}

template <int Nq>
ParameterEstimator<Nq>::ParameterEstimator(const SerialArm<Nq>& arm, const Parameters& nominal,
                                           const ParameterEstimatorSettings& settings)
    : arm_(arm), settings_(settings), nominal_(nominal) {
  validate(settings_);
  for (int i = 0; i < Nq; ++i) {
    auto block = nominal_.template segment<kParametersPerJoint>(kParametersPerJoint * i);
    if (!block.allFinite() || !(block(kParameterMass) > 0.0))
      throw SetupError("adaptive model: the nominal parameters of joint " + std::to_string(i + 1) +
                       " are not finite or have no mass");
    Eigen::Matrix<Scalar, kParametersPerJoint, 1> copy = block;
    if (project_physical(copy, 0.0, 0.0).changed())
      throw SetupError("adaptive model: the nominal parameters of joint " + std::to_string(i + 1) +
                       " are not physical (negative friction or rotor, or an inertia outside its triangle bounds)");
    for (int e = 0; e < kParametersPerJoint; ++e) {
      Scalar floor = settings_.prior_floor_inertia_kgm2;
      bool free = true;
      if (e == kParameterMass) {
        floor = settings_.prior_floor_mass_kg;
      } else if (e >= kParameterFirstMoment && e < kParameterOriginInertia) {
        floor = settings_.prior_floor_moment_kgm;
      } else if (e == kParameterRotorInertia) {
        free = settings_.estimate_rotor;
      } else if (e == kParameterViscousFriction || e == kParameterCoulombFriction) {
        floor = settings_.prior_floor_friction;
        free = settings_.estimate_friction;
      }
      const int index = kParametersPerJoint * i + e;
      prior_scale_(index) = settings_.prior_relative * std::abs(nominal_(index)) + floor;
      prior_precision_(index) = 1.0 / (prior_scale_(index) * prior_scale_(index));
      free_(index) = free;
    }
  }
  reset();
}

template <int Nq>
void ParameterEstimator<Nq>::reset() noexcept {
  estimate_ = nominal_;
  information_.setZero();
  gradient_.setZero();
  estimate_residual_ = 0.0;
  nominal_residual_ = 0.0;
  data_count_ = 0;
  fallen_back_ = false;
}

template <int Nq>
bool ParameterEstimator<Nq>::update(const JointVec& q_start, const JointVec& qd_start, const JointVec& q_end,
                                    const JointVec& qd_end, const JointVec& tau_applied) noexcept {
  if (!(q_start.allFinite() && qd_start.allFinite() && q_end.allFinite() && qd_end.allFinite() &&
        tau_applied.allFinite()))
    return false;
  const JointVec q_mid = 0.5 * (q_start + q_end);
  const JointVec qd_mid = 0.5 * (qd_start + qd_end);
  if (qd_mid.cwiseAbs().maxCoeff() < settings_.min_speed_radps) {
    ++counters_.skipped_no_excitation;
    return false;
  }
  const JointVec qdd_mean = (qd_end - qd_start) / settings_.period_s;
  arm_.inertial_regressor(q_mid, qd_mid, qdd_mean, regressor_);

  // A priori residuals of the estimate in use and of θ₀: the fallback's evidence.
  // A running mean at first, then exponential weighting over the window.
  const Scalar mix =
      1.0 / static_cast<Scalar>(std::min<std::int64_t>(data_count_ + 1, settings_.fallback_window_updates));
  const JointVec nominal_error = tau_applied - regressor_ * nominal_;
  const JointVec estimate_error = tau_applied - regressor_ * estimate_;
  nominal_residual_ = (1.0 - mix) * nominal_residual_ + mix * nominal_error.squaredNorm() / Nq;
  estimate_residual_ = (1.0 - mix) * estimate_residual_ + mix * estimate_error.squaredNorm() / Nq;

  const Scalar inverse_noise = 1.0 / (settings_.torque_noise_nm * settings_.torque_noise_nm);
  information_ *= settings_.forgetting;
  information_.noalias() += inverse_noise * regressor_.transpose() * regressor_;
  gradient_ *= settings_.forgetting;
  gradient_.noalias() += inverse_noise * regressor_.transpose() * nominal_error;
  ++counters_.updates;
  ++data_count_;

  // Solve for the deviation from θ₀; a held entry's row and column are the
  // identity's, so its deviation is 0.
  system_ = information_;
  system_.diagonal() += prior_precision_;
  Parameters rhs = gradient_;
  for (int i = 0; i < kNp; ++i) {
    if (free_(i)) continue;
    system_.row(i).setZero();
    system_.col(i).setZero();
    system_(i, i) = 1.0;
    rhs(i) = 0.0;
  }
  cholesky_.compute(system_);
  Parameters target = nominal_;
  if (cholesky_.info() == Eigen::Success) target.noalias() += cholesky_.solve(rhs);
  if (cholesky_.info() != Eigen::Success || !target.allFinite()) {
    ++counters_.resets;
    reset();
    return true;
  }

  // Bounded change, then physical consistency per link.
  const Parameters limit = settings_.max_step_fraction * prior_scale_;
  const Parameters step = (target - estimate_).cwiseMax(-limit).cwiseMin(limit);
  if (step != target - estimate_) ++counters_.steps_bounded;
  const Parameters previous = estimate_;
  estimate_ += step;
  bool projected = false;
  for (int i = 0; i < Nq; ++i) {
    const Scalar min_mass = settings_.min_mass_fraction * nominal_(kParametersPerJoint * i + kParameterMass);
    projected |= project_physical(estimate_.template segment<kParametersPerJoint>(kParametersPerJoint * i), min_mass,
                                  settings_.min_second_moment_kgm2)
                     .changed();
  }
  if (projected) ++counters_.projections;

  // Fall back while the estimate explains the torque clearly worse than θ₀.
  if (data_count_ > settings_.warm_up_updates) {
    const bool worse = estimate_residual_ > settings_.fallback_residual_ratio * nominal_residual_;
    if (worse && !fallen_back_) ++counters_.fallbacks;
    if (worse)
      fallen_back_ = true;
    else if (estimate_residual_ <= std::sqrt(settings_.fallback_residual_ratio) * nominal_residual_)
      fallen_back_ = false;
  }
  return estimate_ != previous;
}

}  // namespace gpmpc::core
