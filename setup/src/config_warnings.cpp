// Warnings about what loads but is probably not meant: the start state
// outside the joint or output limits, controller settings that interfere.
#include <string>
#include <type_traits>
#include <vector>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/setup/config.hpp"
#include "toml_text.hpp"

namespace gpmpc::setup {

std::vector<std::string> start_state_warnings(const core::World& world, const core::SkillSpec& s) {
  // Rounding of an inverse-kinematics start onto a limit is not a warning.
  constexpr double kTolerance = 1e-9;
  std::vector<std::string> out;
  const std::size_t nq = s.q0_rad.size();
  const auto format = [](double v) { return format_double(v); };
  for (std::size_t j = 0; j < nq; ++j) {
    const std::string q = "[skill.start] q_rad[" + std::to_string(j) + "] = " + format(s.q0_rad[j]) + " rad";
    if (j < s.joint_min_rad.size() && s.q0_rad[j] < s.joint_min_rad[j] - kTolerance)
      out.push_back(q + " is below joint_min_rad[" + std::to_string(j) + "] = " + format(s.joint_min_rad[j]) + " rad");
    if (j < s.joint_max_rad.size() && s.q0_rad[j] > s.joint_max_rad[j] + kTolerance)
      out.push_back(q + " is above joint_max_rad[" + std::to_string(j) + "] = " + format(s.joint_max_rad[j]) + " rad");
  }
  // The outputs at the start: the joints themselves, or the true arm's tool point.
  std::vector<double> y(s.outputs.size(), 0.0);
  if (s.space == core::TrackingSpace::kJoint) {
    for (std::size_t i = 0; i < y.size() && i < nq; ++i) y[i] = s.q0_rad[i];
  } else {
    core::Vector3 p = core::Vector3::Zero();
    if (world.arm == core::ArmKind::kPlanar2 && nq == 2) {
      p = core::PlanarTwoLinkArm(world.planar)
              .tool_position(core::PlanarTwoLinkArm::JointVec(s.q0_rad[0], s.q0_rad[1]));
    } else if (world.arm == core::ArmKind::kWam4 && nq == static_cast<std::size_t>(core::kWam4Joints)) {
      core::SerialArm<core::kWam4Joints>::JointVec q;
      for (std::size_t j = 0; j < nq; ++j) q(static_cast<Eigen::Index>(j)) = s.q0_rad[j];
      p = core::SerialArm<core::kWam4Joints>(core::wam4_parameters(world.wam4)).tool_position(q);
    } else if (world.arm == core::ArmKind::kChain && nq == static_cast<std::size_t>(world.chain.num_joints())) {
      p = core::with_serial_arm(world.chain, [&](const auto& arm) {
        typename std::decay_t<decltype(arm)>::JointVec q;
        for (std::size_t j = 0; j < nq; ++j) q(static_cast<Eigen::Index>(j)) = s.q0_rad[j];
        return arm.tool_position(q);
      });
    } else {
      return out;  // sizes validate() refuses
    }
    for (std::size_t i = 0; i < y.size() && i < s.task_rows.size(); ++i) y[i] = p(s.task_rows[i]);
  }
  const char* unit = s.space == core::TrackingSpace::kJoint ? " rad" : " m";
  for (std::size_t i = 0; i < y.size(); ++i) {
    const core::OutputSpec& o = s.outputs[i];
    const std::string at = "the start state's output " + o.name + " = " + format(y[i]) + unit +
                           (s.space == core::TrackingSpace::kTask ? " (the tool point)" : "");
    if (y[i] < o.min - kTolerance)
      out.push_back(at + " is below [skill.outputs] min[" + std::to_string(i) + "] = " + format(o.min) + unit);
    if (y[i] > o.max + kTolerance)
      out.push_back(at + " is above [skill.outputs] max[" + std::to_string(i) + "] = " + format(o.max) + unit);
  }
  return out;
}

std::vector<std::string> config_warnings(const core::World& world, const core::SkillSpec& skill) {
  std::vector<std::string> out = start_state_warnings(world, skill);
  if (skill.adaptive_model && skill.disturbance_observer)
    out.push_back(
        "[skill.adaptive] with the disturbance observer: both compensate the model error, and with a large one "
        "they can interfere (docs/beyond-the-paper.md measures it on LASA); one of them usually serves better");
  return out;
}

}  // namespace gpmpc::setup
