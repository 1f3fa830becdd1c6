#include "gpmpc/sim/simulated_arm.hpp"

#include <algorithm>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "gpmpc/core/model/damped_hold.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/sim/arm_integrator.hpp"
#include "gpmpc/sim/ode_arm.hpp"

namespace gpmpc::sim {

JointArray joint_array(const std::vector<double>& values, int num_joints, double fill_value, const char* name) {
  JointArray out{};
  if (values.empty()) {
    for (int i = 0; i < num_joints; ++i) out[i] = fill_value;
    return out;
  }
  if (static_cast<int>(values.size()) != num_joints)
    throw core::SetupError(std::string(name) + " has " + std::to_string(values.size()) + " entries, the arm has " +
                           std::to_string(num_joints) + " joints");
  for (int i = 0; i < num_joints; ++i) out[i] = values[static_cast<std::size_t>(i)];
  return out;
}

TorqueLimits torque_limits(const core::SkillSpec& spec) {
  const int nq = core::joint_count(spec.model);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  TorqueLimits limits;
  limits.min_nm = joint_array(spec.torque_min_nm, nq, -kInf, "torque_min_nm");
  limits.max_nm = joint_array(spec.torque_max_nm, nq, kInf, "torque_max_nm");
  for (int i = 0; i < nq; ++i)
    if (!(limits.min_nm[i] < limits.max_nm[i]))
      throw core::SetupError("torque limits of joint " + std::to_string(i) + " must satisfy min < max");
  return limits;
}

bool clip_torque(const JointArray& tau_nm, const TorqueLimits& limits, int num_joints,
                 JointArray& clipped_nm) noexcept {
  bool clipped = false;
  for (int i = 0; i < kMaxJoints; ++i) {
    if (i >= num_joints) {
      clipped_nm[i] = 0.0;
      continue;
    }
    const double value = std::clamp(tau_nm[i], limits.min_nm[i], limits.max_nm[i]);
    clipped = clipped || value != tau_nm[i];
    clipped_nm[i] = value;
  }
  return clipped;
}

namespace {

template <class Model>
class IntegratedArm final : public SimulatedArm {
 public:
  static constexpr int kNq = Model::kNq;
  static_assert(kNq <= kMaxJoints, "arm_state_t carries at most 8 joints");
  using JointVec = typename Model::JointVec;

  IntegratedArm(const Model& model, const IntegratorSettings<kNq>& settings) : integrator_(model, settings) {
    q_.fill(0.0);
    qd_.fill(0.0);
  }

  int num_joints() const noexcept override { return kNq; }

  void reset(const JointArray& q_rad, const JointArray& qd_radps) noexcept override {
    integrator_.reset(to_vec(q_rad), to_vec(qd_radps));
    substeps_ = 0;
    copy_state();
  }

  void step(const JointArray& tau_nm) noexcept override {
    integrator_.step(to_vec(tau_nm));
    substeps_ += integrator_.substeps_per_period();
    copy_state();
  }

  void substep(const JointArray& tau_nm) noexcept override {
    integrator_.integrate(to_vec(tau_nm), 1);
    ++substeps_;
    copy_state();
  }

  bool hold_substep(double damping_nms, const TorqueLimits& limits, JointArray& tau_nm) noexcept override {
    JointVec hold;
    core::damped_hold_torque(integrator_.model().gravity_torques(integrator_.q()), integrator_.qd(), damping_nms, hold);
    JointArray tau{};
    for (int i = 0; i < kNq; ++i) tau[i] = hold(i);
    const bool clipped = clip_torque(tau, limits, kNq, tau_nm);
    substep(tau_nm);
    return clipped;
  }

  const JointArray& q_rad() const noexcept override { return q_; }
  const JointArray& qd_radps() const noexcept override { return qd_; }
  core::Vector3 tool_position() const noexcept override { return integrator_.model().tool_position(integrator_.q()); }
  std::int64_t substeps() const noexcept override { return substeps_; }
  int substeps_per_period() const noexcept override { return integrator_.substeps_per_period(); }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  static JointVec to_vec(const JointArray& a) noexcept {
    JointVec v;
    for (int i = 0; i < kNq; ++i) v(i) = a[i];
    return v;
  }

  void copy_state() noexcept {
    for (int i = 0; i < kNq; ++i) {
      q_[i] = integrator_.q()(i);
      qd_[i] = integrator_.qd()(i);
    }
  }

  ArmIntegrator<Model> integrator_;
  JointArray q_;   // rad, mirror of the integrator's state
  JointArray qd_;  // rad/s
  std::int64_t substeps_ = 0;
};

template <int Nq>
IntegratorSettings<Nq> integrator_settings(const core::World& world, double control_period_s) {
  IntegratorSettings<Nq> settings;
  settings.step_s = world.sim_step_s;
  settings.control_period_s = control_period_s;
  const JointArray friction = joint_array(world.viscous_friction_nms, Nq, 0.0, "viscous_friction_nms");
  for (int i = 0; i < Nq; ++i) settings.viscous_friction_nms(i) = friction[static_cast<std::size_t>(i)];
  return settings;
}

}  // namespace

std::unique_ptr<SimulatedArm> make_simulated_arm(const core::World& world, double control_period_s) {
  if (world.plant == core::PlantEngine::kOde) return make_ode_arm(world, control_period_s);
  switch (world.arm) {
    case core::ArmKind::kPlanar2:
      return std::make_unique<IntegratedArm<core::PlanarTwoLinkArm>>(core::PlanarTwoLinkArm(world.planar),
                                                                     integrator_settings<2>(world, control_period_s));
    case core::ArmKind::kWam4:
      return std::make_unique<IntegratedArm<core::SerialArm<core::kWam4Joints>>>(
          core::SerialArm<core::kWam4Joints>(core::wam4_parameters(world.wam4)),
          integrator_settings<core::kWam4Joints>(world, control_period_s));
    case core::ArmKind::kChain:
      return core::with_serial_arm(world.chain, [&](const auto& arm) -> std::unique_ptr<SimulatedArm> {
        using Model = std::decay_t<decltype(arm)>;
        return std::make_unique<IntegratedArm<Model>>(arm, integrator_settings<Model::kNq>(world, control_period_s));
      });
  }
  throw core::SetupError("unknown arm kind");
}

}  // namespace gpmpc::sim
