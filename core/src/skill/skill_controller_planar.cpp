// SkillController instantiations for the planar two-link arm.
#include "skill_controller_impl.hpp"

namespace gpmpc::core::skill_detail {
namespace {
using PlanarShapes = ShapeList<Shape<20, 2>, Shape<45, 2>, Shape<90, 2>>;
}  // namespace

std::unique_ptr<SkillController> make_planar_controller(const SkillSpec& spec) {
  return PlanarShapes::make<PlanarTwoLinkArm>(spec);
}

std::vector<ControllerShape> planar_controller_shapes() { return PlanarShapes::list(ArmKind::kPlanar2); }

}  // namespace gpmpc::core::skill_detail
