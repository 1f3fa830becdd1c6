// A running skill: the trained GPs, their horizon schedules and the GP-MPC
// controller, behind one interface whose sizes are chosen at run time.
//
// The controller underneath is GpMpc<Model, N, Ny> for one of the compiled
// combinations (supported_controller_shapes()); the wrapper copies its
// results into preallocated vectors. step() is allocation-free and
// noexcept, like GpMpc::step.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/skill/skill_spec.hpp"

namespace gpmpc::core {

// What one step produced, in run-time sizes (nq joints, ny outputs, N steps).
struct SkillStepOutput {
  int step = 0;
  Eigen::VectorXd torque_nm;            // nq, within limits
  Eigen::VectorXd planned_acceleration; // nq
  bool torque_clipped = false;
  Eigen::MatrixXd predicted_q;          // N × nq, horizon steps 1..N
  Eigen::MatrixXd predicted_y;          // N × ny
  Eigen::MatrixXd predicted_yd;         // N × ny
  QpStatus qp_status = QpStatus::kNotSetUp;
  int qp_iterations = 0;
  int active_set_size = 0;
  bool relaxed = false;
  double max_slack = 0.0;
  MpcFallback fallback = MpcFallback::kNone;
  bool velocity_weight_raised = false;
  Eigen::VectorXd gp_mean, gp_std, tracking_error;  // ny, at the current time
  Eigen::VectorXd disturbance;                      // nq
  double gp_read_us = 0.0, condense_us = 0.0, qp_us = 0.0, total_us = 0.0;
};

class SkillController {
 public:
  virtual ~SkillController() = default;

  const SkillSpec& spec() const noexcept { return spec_; }
  int num_joints() const noexcept { return joint_count(spec_.arm); }
  int num_outputs() const noexcept { return static_cast<int>(spec_.outputs.size()); }
  int horizon() const noexcept { return spec_.horizon; }

  // One control step at skill time t_s from the measured state (nq each).
  virtual const SkillStepOutput& step(double t_s, const Eigen::Ref<const Eigen::VectorXd>& q,
                                      const Eigen::Ref<const Eigen::VectorXd>& qd) noexcept = 0;
  virtual void reset() noexcept = 0;

  // The tracked outputs of a joint state with the TRUE arm's kinematics
  // (what was actually achieved; for metrics), ny.
  virtual void true_outputs(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> y) const noexcept = 0;
  // Gravity torques of the controller's model (the hold mode's feed-forward), nq.
  virtual void model_gravity(const Eigen::Ref<const Eigen::VectorXd>& q,
                             Eigen::Ref<Eigen::VectorXd> tau) const noexcept = 0;

  // The GPs and schedules, per output.
  virtual const TimeGp& gp(int output) const = 0;
  virtual const HorizonScheduleData& schedule(int output) const = 0;

 protected:
  explicit SkillController(SkillSpec spec) : spec_(std::move(spec)) {}
  SkillSpec spec_;
};

// A compiled controller: GpMpc<Model of arm, horizon, outputs>. Only these
// shapes can run; a configuration asks for one by its arm, horizon and
// number of tracked outputs.
struct ControllerShape {
  ArmKind arm = ArmKind::kPlanar2;
  int horizon = 0;  // N
  int outputs = 0;  // tracked outputs
};

// Every shape make_skill_controller builds, arm by arm.
const std::vector<ControllerShape>& built_controller_shapes();
// Whether make_skill_controller builds this shape.
bool controller_shape_built(ArmKind arm, int horizon, int outputs);

// Validates the spec, trains one GP per output, precomputes the schedules
// and builds the controller. Throws SetupError with a message naming the
// problem.
std::unique_ptr<SkillController> make_skill_controller(const SkillSpec& spec);

}  // namespace gpmpc::core
