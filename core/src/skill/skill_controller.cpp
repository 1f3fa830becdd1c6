#include "gpmpc/core/skill/skill_controller.hpp"

#include <algorithm>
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
  }
  return "unknown";
}

int joint_count(ArmKind arm) noexcept { return arm == ArmKind::kPlanar2 ? 2 : kWam4Joints; }

std::vector<double> actuator_torque_limit_nm(ArmKind arm) {
  if (arm == ArmKind::kPlanar2) return {40.0, 40.0};
  return {77.3, 160.6, 95.6, 29.4};
}

const std::vector<ControllerShape>& built_controller_shapes() {
  static const std::vector<ControllerShape> shapes = [] {
    std::vector<ControllerShape> all = skill_detail::planar_controller_shapes();
    for (const ControllerShape& s : skill_detail::wam4_controller_shapes()) all.push_back(s);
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

bool controller_shape_built(ArmKind arm, int horizon, int outputs) {
  for (const ControllerShape& s : built_controller_shapes())
    if (s.arm == arm && s.horizon == horizon && s.outputs == outputs) return true;
  return false;
}

std::string supported_controller_shapes() {
  // Output counts that share their horizons are said together:
  // "planar2: N = 20, 45 or 90 with 2 outputs; wam4: N = 20, 45 or 90 with 3
  // outputs, N = 45 with 4 outputs".
  const auto join = [](const std::vector<int>& v) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i)
      out += (i == 0 ? "" : i + 1 == v.size() ? " or " : ", ") + std::to_string(v[i]);
    return out;
  };
  std::string text;
  for (ArmKind arm : {ArmKind::kPlanar2, ArmKind::kWam4}) {
    std::vector<std::pair<std::vector<int>, std::vector<int>>> groups;  // (horizons, output counts)
    std::vector<int> counts;
    for (const ControllerShape& s : built_controller_shapes())
      if (s.arm == arm && std::find(counts.begin(), counts.end(), s.outputs) == counts.end())
        counts.push_back(s.outputs);
    for (int ny : counts) {
      std::vector<int> horizons;
      for (const ControllerShape& s : built_controller_shapes())
        if (s.arm == arm && s.outputs == ny) horizons.push_back(s.horizon);
      auto same = std::find_if(groups.begin(), groups.end(), [&](const auto& g) { return g.first == horizons; });
      if (same == groups.end())
        groups.push_back({horizons, {ny}});
      else
        same->second.push_back(ny);
    }
    if (groups.empty()) continue;
    text += (text.empty() ? "" : "; ") + std::string(to_string(arm)) + ":";
    for (std::size_t g = 0; g < groups.size(); ++g)
      text += (g == 0 ? " " : ", ") + std::string("N = ") + join(groups[g].first) + " with " + join(groups[g].second) +
              " outputs";
  }
  return text;
}

void validate(const SkillSpec& s) {
  const std::size_t nq = static_cast<std::size_t>(joint_count(s.model.kind));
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
  if (!controller_shape_built(s.model.kind, s.horizon, static_cast<int>(ny)))
    fail("no controller is built for ", to_string(s.model.kind), " with horizon N = ", s.horizon, " and ", ny,
         " outputs; supported: ", supported_controller_shapes());
  if (!(s.period_s > 0.0) || !std::isfinite(s.period_s)) fail("period_s must be positive, got ", s.period_s);
  if (!(s.duration_s > 0.0) || !std::isfinite(s.duration_s)) fail("duration_s must be positive, got ", s.duration_s);
  if (s.period_s > kMaxControlPeriodS) fail("period_s must be at most ", kMaxControlPeriodS, " s, got ", s.period_s);
  // Before any step count is rounded to an int.
  if (!(s.duration_s / s.period_s <= kMaxSkillSteps))
    fail("duration_s / period_s must be at most ", kMaxSkillSteps, " control periods, got ", s.duration_s / s.period_s,
         " (duration_s ", s.duration_s, " s, period_s ", s.period_s, " s)");
  check_size(s.torque_weight, nq, "torque_weight", true);
  check_size(s.torque_min_nm, nq, "torque_min_nm", false);
  check_size(s.torque_max_nm, nq, "torque_max_nm", false);
  check_size(s.joint_min_rad, nq, "joint_min_rad", true);
  check_size(s.joint_max_rad, nq, "joint_max_rad", true);
  check_size(s.q0_rad, nq, "q0_rad", false);
  check_size(s.qd0_radps, nq, "qd0_radps", true);
  for (std::size_t k = 0; k < nq; ++k) {
    if (!std::isfinite(s.q0_rad[k])) fail("q0_rad[", k, "] is not finite");
    if (!s.joint_min_rad.empty() && !(s.joint_min_rad[k] <= s.joint_max_rad[k]))
      fail("joint ", k, ": joint_min_rad > joint_max_rad");
  }
  for (std::size_t i = 0; i < ny; ++i)
    if (!(s.outputs[i].min <= s.outputs[i].max)) fail("output ", i, " (", s.outputs[i].name, "): min > max");
}

std::unique_ptr<SkillController> make_skill_controller(const SkillSpec& spec, double hold_damping_nms) {
  validate(spec);
  const int ny = static_cast<int>(spec.outputs.size());
  std::unique_ptr<SkillController> controller = spec.model.kind == ArmKind::kPlanar2
                                                    ? skill_detail::make_planar_controller(spec)
                                                    : skill_detail::make_wam4_controller(spec);
  if (controller) {
    controller->set_hold_damping(hold_damping_nms);
    return controller;
  }
  fail("no controller is built for ", to_string(spec.model.kind), " with horizon N = ", spec.horizon, " and ", ny,
       " outputs; supported: ", supported_controller_shapes());
}

}  // namespace gpmpc::core
