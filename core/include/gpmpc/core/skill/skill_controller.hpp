// A running skill: the trained GPs, their horizon schedules and the GP-MPC
// controller, behind one interface whose sizes are chosen at run time.
//
// The controller underneath is GpMpc<Model, N, Ny> for one of the compiled
// combinations (supported_controller_shapes()); its result is seen through
// SkillStepOutput, in run-time sizes. step() is allocation-free and
// noexcept, like GpMpc::step.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/model/damped_hold.hpp"
#include "gpmpc/core/mpc/gp_mpc.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"

namespace gpmpc::core {

// What one step produced (MpcStepResult), in run-time sizes (nq joints,
// ny outputs, N steps): the status is the step's, the arrays are views of
// the controller's own result, valid while the controller lives and
// updated by its every step. Nothing is copied but the status.
struct SkillStepOutput : MpcStepStatus {
  using VectorView = Eigen::Map<const Eigen::VectorXd>;
  using MatrixView = Eigen::Map<const Eigen::MatrixXd>;

  template <int Nq, int N, int Ny>
  explicit SkillStepOutput(const MpcStepResult<Nq, N, Ny>& r)
      : MpcStepStatus(r),
        torque_nm(r.torque_nm.data(), Nq),
        planned_acceleration(r.planned_acceleration.data(), Nq),
        predicted_q(r.predicted_q.data(), N, Nq),
        predicted_qd(r.predicted_qd.data(), N, Nq),
        predicted_y(r.predicted_y.data(), N, Ny),
        predicted_yd(r.predicted_yd.data(), N, Ny),
        gp_mean(r.gp_mean.data(), Ny),
        gp_std(r.gp_std.data(), Ny),
        tracking_error(r.tracking_error.data(), Ny),
        disturbance(r.disturbance.data(), Nq) {}

  VectorView torque_nm;                        // nq, within limits
  VectorView planned_acceleration;             // nq
  MatrixView predicted_q;                      // N × nq, horizon steps 1..N
  MatrixView predicted_qd;                     // N × nq
  MatrixView predicted_y;                      // N × ny
  MatrixView predicted_yd;                     // N × ny
  VectorView gp_mean, gp_std, tracking_error;  // ny, at the current time
  VectorView disturbance;                      // nq
};

// The adaptive model of a running skill (SkillSpec::adaptive_model), seen
// from outside: what its estimator did and the parameters θ it holds (13
// per joint, model/inertial_parameters.hpp). Views, valid while the
// controller lives.
struct AdaptiveModelView {
  const ParameterEstimatorCounters* counters = nullptr;  // null: the skill has no adaptive model
  Eigen::Map<const Eigen::VectorXd> estimate{nullptr, 0};
  Eigen::Map<const Eigen::VectorXd> nominal{nullptr, 0};
  bool fallen_back = false;        // the controller predicts with the nominal θ
  double estimate_residual = 0.0;  // mean squared torque residuals, N²·m² (ParameterEstimator)
  double nominal_residual = 0.0;
};

class SkillController {
 public:
  virtual ~SkillController() = default;

  const SkillSpec& spec() const noexcept { return spec_; }
  int num_joints() const noexcept { return joint_count(spec_.model); }
  int num_outputs() const noexcept { return static_cast<int>(spec_.outputs.size()); }
  int horizon() const noexcept { return spec_.horizon; }

  // One control step at skill time t_s from the measured state (nq each).
  virtual const SkillStepOutput& step(double t_s, const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& qd) noexcept = 0;
  virtual void reset() noexcept = 0;
  // Start-up, before the first real state: every path of step() once from
  // the skill's start state (q0_rad, qd0_radps), at several skill times and
  // relaxed, then reset (GpMpc::warm_up). Afterwards the controller answers
  // as a fresh one does, and its first real step costs what any step does.
  // This default, for other implementations: one step at the start state,
  // then reset().
  virtual void warm_up();
  // While the loop waits for its first state, once a period: the first real
  // step (the start state at the skill's start), then forgotten
  // (GpMpc::rehearse_first_step), so that the first real step finds the
  // caches as a running loop leaves them. Allocation-free. This default,
  // for other implementations, does nothing.
  virtual void rehearse_first_step() noexcept {}
  // K_d of the fallback's damped hold (model/damped_hold.hpp), start-up.
  virtual void set_hold_damping(double damping_nms) noexcept = 0;

  // Gravity torques of the controller's model (the hold mode's feed-forward), nq.
  virtual void model_gravity(const Eigen::Ref<const Eigen::VectorXd>& q,
                             Eigen::Ref<Eigen::VectorXd> tau) const noexcept = 0;

  // The adaptive model's state; counters null without one.
  virtual AdaptiveModelView adaptive_model() const noexcept { return {}; }

  // The GPs and schedules, per output.
  virtual const TimeGp& gp(int output) const = 0;
  virtual const HorizonScheduleData& schedule(int output) const = 0;

 protected:
  explicit SkillController(SkillSpec spec) : spec_(std::move(spec)) {}
  SkillSpec spec_;
};

// A compiled controller: GpMpc<Model, horizon, outputs> for an arm of
// `joints` joints. Only these shapes can run; a configuration asks for one
// by its arm, horizon and number of tracked outputs. The build option
// GPMPC_CONTROLLER_SHAPES lists them (core/CMakeLists.txt); each shape
// serves every arm of its joint count: SerialArm<joints> for the WAM and
// arm files, and, with 2 joints, the planar arm's closed form too.
struct ControllerShape {
  int joints = 0;   // Nq
  int outputs = 0;  // tracked outputs
  int horizon = 0;  // N
};

// The build option that lists the shapes, for messages.
inline constexpr const char* kControllerShapesOption = "GPMPC_CONTROLLER_SHAPES";

// Every shape make_skill_controller builds, in the option's order.
const std::vector<ControllerShape>& built_controller_shapes();
// Whether make_skill_controller builds this shape.
bool controller_shape_built(int joints, int horizon, int outputs);

// Validates the spec, trains one GP per output, precomputes the schedules
// and builds the controller, whose fallback holds with hold_damping_nms
// ([run] hold_damping_nms). Throws SetupError with a message naming the
// problem.
std::unique_ptr<SkillController> make_skill_controller(const SkillSpec& spec,
                                                       double hold_damping_nms = kDefaultHoldDampingNms);

// The control grid of a skill's schedules: from 0 s, one step per period,
// duration_s / period_s + 1 steps.
HorizonGrid skill_schedule_grid(const SkillSpec& spec);

// The same controller from schedules computed before (one per output, in
// order, HorizonScheduleData::restore): the GPs are trained from the
// spec's data (cheap), the schedules taken as they are, not recomputed.
// Throws SetupError as the other overload does, and when the schedules do
// not belong to the spec: another count than its outputs, or a grid,
// horizon or covariance form other than the spec's (compared exactly).
std::unique_ptr<SkillController> make_skill_controller(const SkillSpec& spec, double hold_damping_nms,
                                                       std::vector<HorizonScheduleData> schedules);

}  // namespace gpmpc::core
