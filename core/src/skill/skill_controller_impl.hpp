// The controller behind SkillController for one compiled shape
// (skill_controller.cpp instantiates them, one translation unit per arm so
// that they build in parallel). Not part of the public interface.
#pragma once

#include <cmath>
#include <memory>
#include <new>
#include <optional>
#include <utility>
#include <vector>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"

namespace gpmpc::core::skill_detail {

template <typename... Parts>
[[noreturn]] inline void fail(const Parts&... parts) {
  throw_setup_error("skill", parts...);
}

inline void check_size(const std::vector<double>& v, std::size_t n, const char* name, bool may_be_empty) {
  if (v.empty() && may_be_empty) return;
  if (v.size() != n) fail(name, " has ", v.size(), " entries, the arm has ", n, " joints");
  for (std::size_t i = 0; i < v.size(); ++i)
    if (std::isnan(v[i])) fail(name, "[", i, "] is NaN");
}

template <int Nq>
Eigen::Matrix<double, Nq, 1> joint_vector(const std::vector<double>& v, double fill) {
  Eigen::Matrix<double, Nq, 1> out = Eigen::Matrix<double, Nq, 1>::Constant(fill);
  for (std::size_t i = 0; i < v.size() && i < static_cast<std::size_t>(Nq); ++i)
    out(static_cast<Eigen::Index>(i)) = v[i];
  return out;
}

// The controller's model of the skill's arm. The true arm is the world's
// (sim::make_simulated_arm).
template <class Model>
struct ArmModels;

template <>
struct ArmModels<PlanarTwoLinkArm> {
  static PlanarTwoLinkArm controller(const SkillSpec& s) { return PlanarTwoLinkArm(s.model.planar); }
};

template <int Nq>
struct ArmModels<SerialArm<Nq>> {
  static SerialArm<Nq> controller(const SkillSpec& s) {
    if constexpr (Nq == kWam4Joints)
      if (s.model.kind == ArmKind::kWam4) return SerialArm<Nq>(s.model.wam4);
    if constexpr (Nq == 2)
      if (s.model.kind == ArmKind::kPlanar2) return SerialArm<Nq>(planar_two_link_chain(s.model.planar));
    return SerialArm<Nq>(s.model.chain);
  }
};

template <class Model, int N, int Ny>
class SkillControllerImpl final : public SkillController {
  static constexpr int kNq = Model::kNq;
  using Mpc = GpMpc<Model, N, Ny>;
  using JointVec = Eigen::Matrix<double, kNq, 1>;

 public:
  // restored: the schedules to take (moved from, one per output), or null
  // to compute them.
  SkillControllerImpl(const SkillSpec& spec, std::vector<HorizonScheduleData>* restored) : SkillController(spec) {
    const HorizonGrid grid = skill_schedule_grid(spec);
    HorizonScheduleOptions options;
    options.covariance = spec.covariance;
    gps_.reserve(Ny);
    typename Mpc::Schedules pointers{};
    for (int i = 0; i < Ny; ++i) {
      const OutputSpec& o = spec.outputs[static_cast<std::size_t>(i)];
      try {
        gps_.emplace_back(o.gp, o.training);
        if (restored != nullptr)
          schedules_.push_back(
              std::make_unique<HorizonSchedule<N>>(std::move(restored->at(static_cast<std::size_t>(i)))));
        else
          schedules_.push_back(std::make_unique<HorizonSchedule<N>>(gps_.back(), grid, options));
      } catch (const SetupError& e) {
        fail("output ", i, " (", o.name, "): ", e.what());
      }
      pointers[static_cast<std::size_t>(i)] = schedules_.back().get();
    }
    MpcSettings<kNq, Ny> s;
    s.space = spec.space;
    if (spec.space == TrackingSpace::kTask)
      for (int i = 0; i < Ny; ++i)
        s.task_rows.rows[static_cast<std::size_t>(i)] = spec.task_rows[static_cast<std::size_t>(i)];
    s.period_s = spec.period_s;
    s.weights.position_weight = spec.position_weight;
    s.weights.velocity_weight = spec.velocity_weight;
    s.weights.torque_weight = joint_vector<kNq>(spec.torque_weight, 0.0);
    s.weights.joint_velocity_damping = spec.joint_velocity_damping;
    s.weights.acceleration_regularisation = spec.acceleration_regularisation;
    s.torque_min_nm = joint_vector<kNq>(spec.torque_min_nm, 0.0);
    s.torque_max_nm = joint_vector<kNq>(spec.torque_max_nm, 0.0);
    s.joint_min_rad = joint_vector<kNq>(spec.joint_min_rad, -MpcSettings<kNq, Ny>::kInf);
    s.joint_max_rad = joint_vector<kNq>(spec.joint_max_rad, MpcSettings<kNq, Ny>::kInf);
    for (int i = 0; i < Ny; ++i) {
      const OutputSpec& o = spec.outputs[static_cast<std::size_t>(i)];
      s.output_min(i) = o.min;
      s.output_max(i) = o.max;
      s.wrap_angle[static_cast<std::size_t>(i)] = o.wrap_angle;
    }
    s.velocity_weight_outside_limits = spec.velocity_weight_outside_limits;
    s.slack_linear_weight = spec.slack_linear_weight;
    s.slack_quadratic_weight = spec.slack_quadratic_weight;
    s.disturbance_observer = spec.disturbance_observer;
    s.disturbance_gain = spec.disturbance_gain;
    s.weights.torque_rate_weight = joint_vector<kNq>(spec.torque_rate_weight, 0.0);
    s.torque_rate_limit_nmps = joint_vector<kNq>(spec.torque_rate_limit_nmps, MpcSettings<kNq, Ny>::kInf);
    s.adaptive_model = spec.adaptive_model;
    s.adaptive = spec.adaptive;
    s.qp = spec.qp;
    mpc_ = std::make_unique<Mpc>(ArmModels<Model>::controller(spec), pointers, s);

    out_.emplace(mpc_->last_result());
  }

  const SkillStepOutput& step(double t_s, const Eigen::Ref<const Eigen::VectorXd>& q,
                              const Eigen::Ref<const Eigen::VectorXd>& qd) noexcept override {
    const JointVec qf = q;
    const JointVec qdf = qd;
    const auto& r = mpc_->step(t_s, qf, qdf);
    static_cast<MpcStepStatus&>(*out_) = r;  // the arrays are views of r
    return *out_;
  }

  void reset() noexcept override { mpc_->reset(); }
  void warm_up() noexcept override {
    mpc_->warm_up(joint_vector<kNq>(spec_.q0_rad, 0.0), joint_vector<kNq>(spec_.qd0_radps, 0.0));
  }
  void rehearse_first_step() noexcept override {
    mpc_->rehearse_first_step(joint_vector<kNq>(spec_.q0_rad, 0.0), joint_vector<kNq>(spec_.qd0_radps, 0.0));
  }
  void set_hold_damping(double damping_nms) noexcept override { mpc_->set_hold_damping(damping_nms); }

  void model_gravity(const Eigen::Ref<const Eigen::VectorXd>& q,
                     Eigen::Ref<Eigen::VectorXd> tau) const noexcept override {
    const JointVec qf = q;
    tau = mpc_->model().gravity_torques(qf);
  }

  AdaptiveModelView adaptive_model() const noexcept override {
    AdaptiveModelView view;
    const auto* estimator = mpc_->parameter_estimator();
    if (estimator == nullptr) return view;
    view.counters = &estimator->counters();
    new (&view.estimate) Eigen::Map<const Eigen::VectorXd>(estimator->estimate().data(), estimator->estimate().size());
    new (&view.nominal) Eigen::Map<const Eigen::VectorXd>(estimator->nominal().data(), estimator->nominal().size());
    view.fallen_back = estimator->fallen_back();
    view.estimate_residual = estimator->estimate_residual();
    view.nominal_residual = estimator->nominal_residual();
    return view;
  }

  const TimeGp& gp(int output) const override { return gps_.at(static_cast<std::size_t>(output)); }
  const HorizonScheduleData& schedule(int output) const override {
    return schedules_.at(static_cast<std::size_t>(output))->data();
  }

 private:
  std::vector<TimeGp> gps_;
  std::vector<std::unique_ptr<HorizonSchedule<N>>> schedules_;
  std::unique_ptr<Mpc> mpc_;
  std::optional<SkillStepOutput> out_;  // views of *mpc_'s result, made once mpc_ is
};

// One compiled shape: the controller for an arm of `joints` joints with
// `outputs` outputs and horizon N. With two joints the built-in planar arm
// takes its closed form, every other arm (the WAM, arm files) SerialArm.
template <int Nq, int Ny, int N>
std::unique_ptr<SkillController> make_shape_controller(const SkillSpec& spec,
                                                       std::vector<HorizonScheduleData>* restored) {
  // The adaptive model needs the chain form (its parameter vector).
  if constexpr (Nq == 2)
    if (spec.model.kind == ArmKind::kPlanar2 && !spec.adaptive_model)
      return std::make_unique<SkillControllerImpl<PlanarTwoLinkArm, N, Ny>>(spec, restored);
  return std::make_unique<SkillControllerImpl<SerialArm<Nq>, N, Ny>>(spec, restored);
}

struct BuiltShape {
  ControllerShape shape;
  // restored: schedules to take instead of computing them, or null.
  std::unique_ptr<SkillController> (*make)(const SkillSpec& spec, std::vector<HorizonScheduleData>* restored);
};

// The shapes of GPMPC_CONTROLLER_SHAPES, generated at configure time
// (core/src/skill/controller_shapes.cpp.in): one translation unit per
// shape, so that they build in parallel.
const std::vector<BuiltShape>& built_shapes();

}  // namespace gpmpc::core::skill_detail
