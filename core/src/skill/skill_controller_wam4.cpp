// SkillController instantiations for the 4-dof WAM: task space (3 outputs)
// and joint space (4). N = 20 and 90 in task space give the step's growth
// with the horizon (gpmpc-bench-step --horizon).
#include "skill_controller_impl.hpp"

namespace gpmpc::core::skill_detail {
namespace {
using Wam4Shapes = ShapeList<Shape<20, 3>, Shape<45, 3>, Shape<90, 3>, Shape<45, 4>>;
}  // namespace

std::unique_ptr<SkillController> make_wam4_controller(const SkillSpec& spec) {
  return Wam4Shapes::make<SerialArm<kWam4Joints>>(spec);
}

std::vector<ControllerShape> wam4_controller_shapes() { return Wam4Shapes::list(ArmKind::kWam4); }

}  // namespace gpmpc::core::skill_detail
