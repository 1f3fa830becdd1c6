#include "gpmpc/core/skill/skill_controller.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "skill_controller_impl.hpp"

namespace gpmpc::core {

using skill_detail::check_size;
using skill_detail::fail;

const char* to_string(ArmKind arm) noexcept {
  switch (arm) {
    case ArmKind::kPlanar2: return "planar2";
    case ArmKind::kWam4: return "wam4";
    case ArmKind::kChain: return "arm file";
  }
  return "unknown";
}

int joint_count(const ArmModel& model) noexcept {
  switch (model.kind) {
    case ArmKind::kPlanar2: return 2;
    case ArmKind::kWam4: return kWam4Joints;
    case ArmKind::kChain: return model.chain.num_joints();
  }
  return 0;
}

std::string describe(const ArmModel& model) {
  if (model.kind != ArmKind::kChain) return to_string(model.kind);
  return "arm '" + model.chain.name + "' (" + model.chain.source + ", " + std::to_string(model.chain.num_joints()) +
         " joints)";
}

std::vector<double> actuator_torque_limit_nm(const ArmModel& model) {
  if (model.kind == ArmKind::kPlanar2) return {40.0, 40.0};
  if (model.kind == ArmKind::kWam4) return {77.3, 160.6, 95.6, 29.4};
  std::vector<double> limits;
  for (const ChainJoint& joint : model.chain.joints) limits.push_back(joint.effort_limit_nm);
  return limits;
}

void set_limits_from_arm(const JointChain& chain, const char* context, SkillSpec& spec) {
  const std::vector<double> actuator = actuator_torque_limit_nm(spec.model);
  for (std::size_t j = 0; j < actuator.size(); ++j)
    if (!std::isfinite(actuator[j]))
      throw_setup_error(
          context, "joint ", j + 1, " (", j < chain.joints.size() ? chain.joints[j].name : std::string("?"),
          ") has no effort limit: give one in the arm file (<limit effort=...>); [skill.limits] may then lower it");
  spec.torque_max_nm = actuator;
  spec.torque_min_nm.clear();
  for (double limit : actuator) spec.torque_min_nm.push_back(-limit);
  bool any_joint_limit = false;
  for (const ChainJoint& joint : chain.joints)
    any_joint_limit = any_joint_limit || std::isfinite(joint.position_min_rad) || std::isfinite(joint.position_max_rad);
  spec.joint_min_rad.clear();
  spec.joint_max_rad.clear();
  if (any_joint_limit)
    for (const ChainJoint& joint : chain.joints) {
      spec.joint_min_rad.push_back(joint.position_min_rad);
      spec.joint_max_rad.push_back(joint.position_max_rad);
    }
}

const std::vector<ControllerShape>& built_controller_shapes() {
  static const std::vector<ControllerShape> shapes = [] {
    std::vector<ControllerShape> all;
    for (const skill_detail::BuiltShape& s : skill_detail::built_shapes()) all.push_back(s.shape);
    return all;
  }();
  return shapes;
}

void SkillController::warm_up() {
  const int nq = num_joints();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(nq), qd = Eigen::VectorXd::Zero(nq);
  for (int j = 0; j < nq; ++j) {
    const auto index = static_cast<std::size_t>(j);
    if (index < spec_.q0_rad.size()) q(j) = spec_.q0_rad[index];
    if (index < spec_.qd0_radps.size()) qd(j) = spec_.qd0_radps[index];
  }
  step(0.0, q, qd);
  reset();
}

bool controller_shape_built(int joints, int horizon, int outputs) {
  for (const ControllerShape& s : built_controller_shapes())
    if (s.joints == joints && s.horizon == horizon && s.outputs == outputs) return true;
  return false;
}

std::string supported_controller_shapes() {
  // Shapes that share joints and outputs are said together: "2 joints with
  // 2 outputs: N = 20, 45 or 90; 4 joints with 3 outputs: N = 20, 45 or 90;
  // ...".
  const auto join = [](const std::vector<int>& v) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i)
      out += (i == 0 ? "" : i + 1 == v.size() ? " or " : ", ") + std::to_string(v[i]);
    return out;
  };
  std::vector<std::pair<int, int>> groups;  // (joints, outputs), in order of first appearance
  for (const ControllerShape& s : built_controller_shapes())
    if (std::find(groups.begin(), groups.end(), std::make_pair(s.joints, s.outputs)) == groups.end())
      groups.emplace_back(s.joints, s.outputs);
  std::string text;
  for (const auto& [joints, outputs] : groups) {
    std::vector<int> horizons;
    for (const ControllerShape& s : built_controller_shapes())
      if (s.joints == joints && s.outputs == outputs) horizons.push_back(s.horizon);
    text += (text.empty() ? "" : "; ") + std::to_string(joints) + " joints with " + std::to_string(outputs) +
            " outputs: N = " + join(horizons);
  }
  return text + " (the build option " + kControllerShapesOption + " adds shapes as \"joints:outputs:N\")";
}

void validate(const SkillSpec& s) {
  if (s.model.kind == ArmKind::kChain) validate(s.model.chain);
  const std::size_t nq = static_cast<std::size_t>(joint_count(s.model));
  const std::size_t ny = s.outputs.size();
  if (ny == 0) fail("no tracked outputs");
  if (s.space == TrackingSpace::kJoint && ny != nq)
    fail("joint-space tracking needs one output per joint (", nq, "), got ", ny);
  if (s.space == TrackingSpace::kTask) {
    if (s.task_rows.size() != ny) fail("task space: ", ny, " outputs but ", s.task_rows.size(), " task rows");
    for (std::size_t i = 0; i < ny; ++i)
      if (s.task_rows[i] < 0 || s.task_rows[i] > 2)
        fail("task row ", i, " must be 0, 1 or 2 (x, y, z), got ", s.task_rows[i]);
  }
  // Before anything is trained: a shape that is not compiled cannot run.
  if (!controller_shape_built(static_cast<int>(nq), s.horizon, static_cast<int>(ny)))
    fail("no controller is built for ", describe(s.model), " with ", nq, " joints, horizon N = ", s.horizon, " and ",
         ny, " outputs; built: ", supported_controller_shapes());
  if (!(s.period_s > 0.0) || !std::isfinite(s.period_s)) fail("period_s must be positive, got ", s.period_s);
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s)) fail("duration_s must be positive, got ", s.duration_s);
  if (s.period_s > kMaxControlPeriodS) fail("period_s must be at most ", kMaxControlPeriodS, " s, got ", s.period_s);
  // Before any step count is rounded to an int.
  if (!(s.duration_s / s.period_s <= kMaxSkillSteps))
    fail("duration_s / period_s must be at most ", kMaxSkillSteps, " control periods, got ", s.duration_s / s.period_s,
         " (duration_s ", s.duration_s, " s, period_s ", s.period_s, " s)");
  check_size(s.torque_weight, nq, "torque_weight", true);
  check_size(s.torque_rate_weight, nq, "torque_rate_weight", true);
  check_size(s.torque_rate_limit_nmps, nq, "torque_rate_limit_nmps", true);
  for (std::size_t k = 0; k < s.torque_rate_weight.size(); ++k)
    if (!(s.torque_rate_weight[k] >= 0.0 && std::isfinite(s.torque_rate_weight[k])))
      fail("torque_rate_weight[", k, "] must be >= 0 and finite, got ", s.torque_rate_weight[k]);
  for (std::size_t k = 0; k < s.torque_rate_limit_nmps.size(); ++k)
    if (!(s.torque_rate_limit_nmps[k] > 0.0))
      fail("torque_rate_limit_nmps[", k, "] must be > 0 (inf: none), got ", s.torque_rate_limit_nmps[k]);
  if (s.adaptive_model) {
    ParameterEstimatorSettings adaptive = s.adaptive;
    adaptive.period_s = s.period_s;
    try {
      validate(adaptive);
    } catch (const SetupError& e) {
      fail("adaptive: ", e.what());
    }
  }
  check_size(s.torque_min_nm, nq, "torque_min_nm", false);
  check_size(s.torque_max_nm, nq, "torque_max_nm", false);
  check_size(s.joint_min_rad, nq, "joint_min_rad", true);
  check_size(s.joint_max_rad, nq, "joint_max_rad", true);
  check_size(s.q0_rad, nq, "q0_rad", false);
  check_size(s.qd0_radps, nq, "qd0_radps", true);
  if (s.joint_min_rad.empty() != s.joint_max_rad.empty()) fail("joint_min_rad and joint_max_rad: give both or neither");
  for (std::size_t k = 0; k < nq; ++k) {
    if (!std::isfinite(s.q0_rad[k])) fail("q0_rad[", k, "] is not finite");
    if (!s.joint_min_rad.empty() && !(s.joint_min_rad[k] <= s.joint_max_rad[k]))
      fail("joint ", k, ": joint_min_rad > joint_max_rad");
  }
  for (std::size_t i = 0; i < ny; ++i)
    if (!(s.outputs[i].min <= s.outputs[i].max)) fail("output ", i, " (", s.outputs[i].name, "): min > max");
}

HorizonGrid skill_schedule_grid(const SkillSpec& spec) {
  HorizonGrid grid;
  grid.start_s = 0.0;
  grid.period_s = spec.period_s;
  grid.num_steps = static_cast<int>(std::lround(spec.duration_s / spec.period_s)) + 1;
  return grid;
}

namespace {

// The shape's controller for a validated spec; restored: schedules to take, or null.
std::unique_ptr<SkillController> build_controller(const SkillSpec& spec, double hold_damping_nms,
                                                  std::vector<HorizonScheduleData>* restored) {
  const int nq = joint_count(spec.model);
  const int ny = static_cast<int>(spec.outputs.size());
  for (const skill_detail::BuiltShape& s : skill_detail::built_shapes()) {
    if (s.shape.joints != nq || s.shape.outputs != ny || s.shape.horizon != spec.horizon) continue;
    std::unique_ptr<SkillController> controller = s.make(spec, restored);
    controller->set_hold_damping(hold_damping_nms);
    return controller;
  }
  fail("no controller is built for ", describe(spec.model), " with horizon N = ", spec.horizon, " and ", ny,
       " outputs; built: ", supported_controller_shapes());
}

}  // namespace

std::unique_ptr<SkillController> make_skill_controller(const SkillSpec& spec, double hold_damping_nms,
                                                       std::vector<HorizonScheduleData> schedules) {
  validate(spec);
  if (schedules.size() != spec.outputs.size())
    fail(schedules.size(), " schedules restored for ", spec.outputs.size(), " outputs");
  const HorizonGrid grid = skill_schedule_grid(spec);
  for (std::size_t i = 0; i < schedules.size(); ++i) {
    const HorizonScheduleData& s = schedules[i];
    if (s.horizon() != spec.horizon)
      fail("the schedule of output ", i, " has horizon ", s.horizon(), ", the skill ", spec.horizon);
    if (s.grid().start_s != grid.start_s || s.grid().period_s != grid.period_s || s.grid().num_steps != grid.num_steps)
      fail("the schedule of output ", i, " covers ", s.grid().num_steps, " steps of ", s.grid().period_s, " s from ",
           s.grid().start_s, " s, the skill ", grid.num_steps, " steps of ", grid.period_s, " s from ", grid.start_s,
           " s");
    if (s.covariance_form() != spec.covariance)
      fail("the schedule of output ", i, " uses the ", to_string(s.covariance_form()), " covariance, the skill the ",
           to_string(spec.covariance));
  }
  return build_controller(spec, hold_damping_nms, &schedules);
}

std::unique_ptr<SkillController> make_skill_controller(const SkillSpec& spec, double hold_damping_nms) {
  validate(spec);
  return build_controller(spec, hold_damping_nms, nullptr);
}

}  // namespace gpmpc::core
