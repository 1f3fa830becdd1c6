#include "gpmpc/core/model/joint_chain.hpp"

#include <cmath>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {
namespace {

bool proper_rotation(const Matrix3& r) {
  const Matrix3 orthogonality = r.transpose() * r - Matrix3::Identity();
  return r.allFinite() && orthogonality.cwiseAbs().maxCoeff() <= 1e-9 && r.determinant() > 0.0;
}

}  // namespace

void validate(const JointChain& chain) {
  const std::string where = chain.source.empty() ? std::string("arm") : "arm " + chain.source;
  const int n = chain.num_joints();
  if (n < kMinChainJoints || n > kMaxChainJoints)
    throw_setup_error(where.c_str(), "the chain has ", n, " revolute joints; the controller is built for ",
                      kMinChainJoints, " to ", kMaxChainJoints);
  if (!proper_rotation(chain.base_rotation))
    throw_setup_error(where.c_str(), "the base rotation is not a proper rotation");
  if (!chain.base_position_m.allFinite() || !chain.tool_point_m.allFinite() || !chain.gravity_mps2.allFinite())
    throw_setup_error(where.c_str(), "the base position, tool point or gravity is not finite");
  for (int i = 0; i < n; ++i) {
    const ChainJoint& joint = chain.joints[static_cast<std::size_t>(i)];
    const std::string what = where + ": joint " + std::to_string(i + 1) + " (" + joint.name + ")";
    if (!proper_rotation(joint.origin_rotation)) throw_setup_error(what.c_str(), "its origin rotation is not proper");
    if (!joint.origin_position_m.allFinite() || !joint.axis.allFinite())
      throw_setup_error(what.c_str(), "its origin or axis is not finite");
    if (std::abs(joint.axis.norm() - 1.0) > 1e-9)
      throw_setup_error(what.c_str(), "its axis must have unit length, has ", joint.axis.norm());
    // The link checks of the DH form, on a one-link parameter set.
    SerialArmParameters<1> one;
    one.links[0] = joint.link;
    one.rotor_inertia_kgm2(0) = joint.rotor_inertia_kgm2;
    const ParameterCheck check = check_parameters(one);
    if (!check.ok()) throw_setup_error(what.c_str(), "link ", joint.link_name, ": ", to_string(check.error));
    if (std::isnan(joint.position_min_rad) || std::isnan(joint.position_max_rad) ||
        !(joint.position_min_rad <= joint.position_max_rad))
      throw_setup_error(what.c_str(), "its position limits must satisfy lower <= upper, got [", joint.position_min_rad,
                        ", ", joint.position_max_rad, "]");
    if (!(joint.effort_limit_nm > 0.0))
      throw_setup_error(what.c_str(), "its effort limit must be > 0, got ", joint.effort_limit_nm);
    if (!(joint.velocity_limit_radps > 0.0))
      throw_setup_error(what.c_str(), "its velocity limit must be > 0, got ", joint.velocity_limit_radps);
  }
}

JointChain planar_two_link_chain(const PlanarTwoLinkParameters& parameters) {
  JointChain chain = joint_chain_from_dh(planar_two_link_serial_parameters(parameters), "planar2");
  chain.source = "builtin:planar2";
  return chain;
}

JointChain wam4_chain(const Wam4Options& options) {
  JointChain chain = joint_chain_from_dh(wam4_parameters(options), "wam4");
  chain.source = "builtin:wam4";
  return chain;
}

}  // namespace gpmpc::core
