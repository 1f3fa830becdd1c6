#include "gpmpc/core/model/serial_arm_parameters.hpp"

namespace gpmpc::core {

const char* to_string(ParameterError error) noexcept {
  switch (error) {
    case ParameterError::kNone: return "ok";
    case ParameterError::kNonFinite: return "a parameter is not finite";
    case ParameterError::kNonPositiveMass: return "mass must be > 0";
    case ParameterError::kInertiaNotSymmetric: return "inertia tensor is not symmetric";
    case ParameterError::kInertiaNotPositiveSemidefinite: return "inertia tensor has a negative principal moment";
    case ParameterError::kInertiaViolatesTriangleInequality: return "inertia tensor violates the triangle inequality";
    case ParameterError::kNegativeRotorInertia: return "rotor inertia must be >= 0";
    case ParameterError::kBaseRotationNotProper: return "base_rotation is not a proper rotation";
  }
  return "unknown parameter error";
}

std::string describe(const ParameterCheck& check) {
  const std::string where = check.link == 0 ? std::string("arm") : "link " + std::to_string(check.link);
  return where + ": " + to_string(check.error);
}

}  // namespace gpmpc::core
