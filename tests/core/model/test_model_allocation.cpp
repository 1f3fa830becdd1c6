// Every per-step evaluation of the models allocates nothing on the heap
// (counting allocator, and Eigen's EIGEN_RUNTIME_NO_MALLOC check).
#include <cmath>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "model_checks.hpp"
#include "support/allocation_counter.hpp"

namespace {

// Counts the allocations of each evaluation separately; results are summed
// into a sink so that nothing is optimised away.
template <class Model>
void require_evaluations_do_not_allocate(const Model& model) {
  using JointVec = typename Model::JointVec;
  using JointMat = typename Model::JointMat;
  const auto s = gpmpc::test::random_state<Model::kNq>(11);
  JointVec vector_sink = JointVec::Zero();
  JointMat matrix_sink = JointMat::Zero();
  double scalar_sink = 0.0;
  gpmpc::core::ToolKinematics<Model::kNq> tool;

  const auto count = [](auto&& call) {
    gpmpc::test::NoAllocationGuard guard;
    call();
    return guard.stop();
  };
  CHECK(count([&] { matrix_sink += model.mass_matrix(s.q); }) == 0);
  CHECK(count([&] { vector_sink += model.bias_forces(s.q, s.qd); }) == 0);
  CHECK(count([&] { vector_sink += model.gravity_torques(s.q); }) == 0);
  CHECK(count([&] { vector_sink += model.inverse_dynamics(s.q, s.qd, s.qdd); }) == 0);
  CHECK(count([&] { vector_sink += model.forward_dynamics(s.q, s.qd, s.qdd); }) == 0);
  CHECK(count([&] { model.tool_kinematics(s.q, s.qd, tool); }) == 0);
  CHECK(count([&] { matrix_sink += model.coriolis_matrix(s.q, s.qd); }) == 0);
  CHECK(count([&] { scalar_sink += model.kinetic_energy(s.q, s.qd) + model.potential_energy(s.q); }) == 0);
  CHECK(std::isfinite(vector_sink.sum() + matrix_sink.sum() + scalar_sink + tool.jacobian.sum()));
}

}  // namespace

TEST_CASE("DoesNotAllocate: WAM model evaluation", "[model][alloc]") {
  const gpmpc::core::SerialArm<4> arm(gpmpc::core::wam4_parameters());
  require_evaluations_do_not_allocate(arm);

  gpmpc::core::TaskKinematics<4, 2> task;
  const auto s = gpmpc::test::random_state<4>(5);
  gpmpc::test::NoAllocationGuard guard;
  arm.task_kinematics(s.q, s.qd, gpmpc::core::TaskRows<2>{{0, 2}}, task);
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
}

TEST_CASE("DoesNotAllocate: planar models evaluation", "[model][alloc][planar]") {
  const gpmpc::core::PlanarTwoLinkParameters parameters;
  require_evaluations_do_not_allocate(gpmpc::core::PlanarTwoLinkArm(parameters));
  require_evaluations_do_not_allocate(
      gpmpc::core::SerialArm<2>(gpmpc::core::planar_two_link_serial_parameters(parameters)));

  const gpmpc::core::PlanarTwoLinkArm arm(parameters);
  gpmpc::core::TaskKinematics<2, 2> task;
  const auto s = gpmpc::test::random_state<2>(5);
  gpmpc::test::NoAllocationGuard guard;
  arm.task_kinematics(s.q, s.qd, task);
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
}
