// Fixed-step RK4 integration of the true arm dynamics with the joint torque
// held constant over each control period (zero-order hold):
//
//   q̈ = M(q)⁻¹ (τ − V(q, q̇) − B q̇),   τ = clamp(τ_cmd, −τ_max, τ_max),
//
// B the diagonal viscous joint friction (N·m·s/rad, zero by default) and
// τ_max the per-joint torque saturation (+∞ by default, i.e. none). The
// clamped torque is constant over the step() call; RK4 runs
// control_period_s / step_s substeps of step_s (default 1 ms, i.e. 1 kHz).
//
// Header-only over any model with the SerialArm member set (kNq, JointVec,
// forward_dynamics, kinetic_energy, potential_energy): SerialArm<Nq> or
// PlanarTwoLinkArm. The integrator keeps its own copy of the model, which
// should be the true one (never the controller's perturbed model).
// step() and integrate() are noexcept and allocate nothing.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::sim {

// How many steps of step_s make one control period: a whole number >= 1,
// within 1e-9 relative, or 0 when the period is not one (or either is not
// finite). Every plant steps a whole number of times per period.
inline int whole_steps_per_period(double control_period_s, double step_s) noexcept {
  const double ratio = control_period_s / step_s;
  if (!std::isfinite(ratio) || !(ratio >= 0.5) || ratio > static_cast<double>(std::numeric_limits<int>::max()))
    return 0;
  const int steps = static_cast<int>(std::lround(ratio));
  return std::abs(ratio - steps) <= 1e-9 * ratio ? steps : 0;
}

template <int Nq>
struct IntegratorSettings {
  using JointVec = Eigen::Matrix<double, Nq, 1>;

  double step_s = 1e-3;                              // RK4 step
  double control_period_s = 1e-2;                    // torque hold per step(); a multiple of step_s
  JointVec viscous_friction_nms = JointVec::Zero();  // per joint, >= 0
  JointVec torque_limit_nm = JointVec::Constant(std::numeric_limits<double>::infinity());  // per joint, > 0

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

template <class Model>
class ArmIntegrator {
 public:
  static constexpr int kNq = Model::kNq;
  using JointVec = typename Model::JointVec;
  using Settings = IntegratorSettings<kNq>;

  // Throws core::SetupError if the settings are not usable (step or period
  // not positive and finite, period not a whole number of steps, negative
  // friction, non-positive torque limit). Starts at rest at q = 0, t = 0.
  ArmIntegrator(const Model& model, const Settings& settings) : model_(model), settings_(settings) {
    const auto fail = [](const std::string& what) { throw core::SetupError("IntegratorSettings: " + what); };
    if (!(std::isfinite(settings.step_s) && settings.step_s > 0.0))
      fail("step_s must be finite and > 0, got " + std::to_string(settings.step_s));
    if (!(std::isfinite(settings.control_period_s) && settings.control_period_s > 0.0))
      fail("control_period_s must be finite and > 0, got " + std::to_string(settings.control_period_s));
    substeps_per_period_ = whole_steps_per_period(settings.control_period_s, settings.step_s);
    if (substeps_per_period_ < 1)
      fail("control_period_s (" + std::to_string(settings.control_period_s) + ") must be a whole number of step_s (" +
           std::to_string(settings.step_s) + ")");
    for (int i = 0; i < kNq; ++i) {
      if (!(std::isfinite(settings.viscous_friction_nms(i)) && settings.viscous_friction_nms(i) >= 0.0))
        fail("viscous_friction_nms[" + std::to_string(i) + "] must be finite and >= 0");
      if (!(settings.torque_limit_nm(i) > 0.0))
        fail("torque_limit_nm[" + std::to_string(i) + "] must be > 0 (+inf for none)");
    }
    reset(JointVec::Zero(), JointVec::Zero());
  }

  void reset(const JointVec& q_rad, const JointVec& qd_radps) noexcept {
    q_ = q_rad;
    qd_ = qd_radps;
    applied_torque_.setZero();
    substeps_ = 0;
  }

  // Holds the (saturated) torque for one control period.
  void step(const JointVec& torque_command_nm) noexcept { integrate(torque_command_nm, substeps_per_period_); }

  // Holds the (saturated) torque for the given number of RK4 substeps.
  void integrate(const JointVec& torque_command_nm, int substeps) noexcept {
    applied_torque_ = torque_command_nm.cwiseMax(-settings_.torque_limit_nm).cwiseMin(settings_.torque_limit_nm);
    const double h = settings_.step_s;
    for (int n = 0; n < substeps; ++n) {
      const JointVec k1_q = qd_;
      const JointVec k1_v = acceleration(q_, qd_);
      const JointVec k2_q = qd_ + 0.5 * h * k1_v;
      const JointVec k2_v = acceleration(q_ + 0.5 * h * k1_q, k2_q);
      const JointVec k3_q = qd_ + 0.5 * h * k2_v;
      const JointVec k3_v = acceleration(q_ + 0.5 * h * k2_q, k3_q);
      const JointVec k4_q = qd_ + h * k3_v;
      const JointVec k4_v = acceleration(q_ + h * k3_q, k4_q);
      q_ += (h / 6.0) * (k1_q + 2.0 * k2_q + 2.0 * k3_q + k4_q);
      qd_ += (h / 6.0) * (k1_v + 2.0 * k2_v + 2.0 * k3_v + k4_v);
      ++substeps_;
    }
  }

  const JointVec& q() const noexcept { return q_; }
  const JointVec& qd() const noexcept { return qd_; }
  // The torque held over the last step(), after saturation.
  const JointVec& applied_torque() const noexcept { return applied_torque_; }
  double time_s() const noexcept { return static_cast<double>(substeps_) * settings_.step_s; }
  int substeps_per_period() const noexcept { return substeps_per_period_; }
  const Settings& settings() const noexcept { return settings_; }
  const Model& model() const noexcept { return model_; }

  // Kinetic plus potential energy of the current state (J).
  double energy() const noexcept { return model_.kinetic_energy(q_, qd_) + model_.potential_energy(q_); }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  JointVec acceleration(const JointVec& q, const JointVec& qd) const noexcept {
    return model_.forward_dynamics(q, qd, JointVec(applied_torque_ - settings_.viscous_friction_nms.cwiseProduct(qd)));
  }

  Model model_;
  Settings settings_;
  int substeps_per_period_ = 1;
  JointVec q_;               // rad
  JointVec qd_;              // rad/s
  JointVec applied_torque_;  // N·m
  std::int64_t substeps_ = 0;
};

}  // namespace gpmpc::sim
