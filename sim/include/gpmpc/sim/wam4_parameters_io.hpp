// Reads the 4-DOF WAM's parameters from wam4.json (format "wam4-params 1",
// shared/reference/wam4.md §10) into the struct the core models use. The
// options select the same choices as core::wam4_parameters() does, each
// from its own key of the file:
//   products_of_inertia  links[i].inertia_tensor_com (physical) or
//                        links[i].inertia_tensor_com_as_in_libbarrett
//   tool                 tool (a, alpha, d, theta after frame 4) or
//                        tool.alternatives.libbarrett_toolplate_d
//   rotor_inertia        transmission.rotor_inertia_joint_space_diagonal
// Gravity comes from conventions.gravity_vector_in_frame0; the base pose is
// the identity (frame 0 is the world).
//
// Set-up only: it allocates, and on a missing file, bad JSON or a missing or
// mistyped key it throws core::SetupError naming the file and the key.
#pragma once

#include <string>

#include "gpmpc/core/model/serial_arm_parameters.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"

namespace gpmpc::sim {

core::SerialArmParameters<core::kWam4Joints> load_wam4_parameters(const std::string& path,
                                                                  const core::Wam4Options& options = {});

}  // namespace gpmpc::sim
