// A serial chain of revolute joints in the form URDF describes one: each
// joint sits at a fixed pose in its parent link's frame and turns its child
// link about an axis through that pose,
//
//   parent_T_child(q_i) = [origin_rotation_i, origin_position_i] · Rot(axis_i, q_i),
//
// so link i's frame is the joint's frame turned by q_i, and link i's
// inertial (mass, COM, inertia about the COM) is given in that frame. Link
// 0 is the root, at base_rotation / base_position_m in the world; the tool
// point is a fixed point of the last link. This is the run-time description
// that arm files are read into (setup/urdf_arm.hpp) and that the
// simulator's plants are built from; SerialArm<Nq> turns it into the
// fixed-size, allocation-free model.
//
// Standard DH parameters are a special case: joint_chain_from_dh() gives
// the chain whose link i frame is DH frame i-1 turned by q_i + theta_i
// (joint i's axis is z_{i-1}), with each link's inertial and the tool point
// moved from the DH frame into that frame. The dynamics are the same; the
// link frames differ from the DH frames by a fixed transform.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "gpmpc/core/model/arm_types.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm_parameters.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"

namespace gpmpc::core {

// The smallest and largest chains the controller and the simulator build
// (arm_state_t carries up to 8 joints; 7 covers the common arms).
inline constexpr int kMinChainJoints = 2;
inline constexpr int kMaxChainJoints = 7;

struct ChainJoint {
  std::string name;                               // the joint's name, for messages
  std::string link_name;                          // its child link's name
  Matrix3 origin_rotation = Matrix3::Identity();  // joint frame in the parent link frame
  Vector3 origin_position_m = Vector3::Zero();    // joint origin in the parent link frame
  Vector3 axis = Vector3::UnitZ();                // unit axis in the joint (child link) frame
  LinkInertial link;                              // the child link, in its own frame
  Scalar rotor_inertia_kgm2 = 0.0;                // reflected rotor inertia, added to diag(M)
  Scalar position_min_rad = -std::numeric_limits<Scalar>::infinity();
  Scalar position_max_rad = std::numeric_limits<Scalar>::infinity();
  Scalar effort_limit_nm = std::numeric_limits<Scalar>::infinity();
  Scalar velocity_limit_radps = std::numeric_limits<Scalar>::infinity();
  bool continuous = false;  // no position limits (URDF "continuous")
};

struct JointChain {
  std::string name;    // the robot's name
  std::string source;  // where it came from: a file, or "builtin:planar2"
  std::vector<ChainJoint> joints;
  Matrix3 base_rotation = Matrix3::Identity();  // world_R_root
  Vector3 base_position_m = Vector3::Zero();    // the root's origin in the world
  Vector3 tool_point_m = Vector3::Zero();       // in the last link's frame
  std::string tool_link;                        // the link (or frame) the tool point was taken from
  Vector3 gravity_mps2{0.0, 0.0, -9.81};        // in the world

  int num_joints() const noexcept { return static_cast<int>(joints.size()); }
};

// Throws SetupError naming the chain's source and the first bad joint: a
// joint count outside [kMinChainJoints, kMaxChainJoints], non-finite
// numbers, an axis that is not of unit length (within 1e-9), a rotation
// that is not proper, a link whose inertial check_parameters() would
// refuse (mass > 0, symmetric, positive semidefinite, triangle
// inequality), a negative rotor inertia or effort limit, or min > max.
void validate(const JointChain& chain);

// The same arm as a chain (see the header comment for the frames). Limits
// stay unlimited: DH parameters carry none.
template <int Nq>
JointChain joint_chain_from_dh(const SerialArmParameters<Nq>& dh, const std::string& name);

// The built-in arms as chains: the planar arm through its DH form
// (planar_two_link_serial_parameters), the WAM from wam4_parameters(). Joint
// limits are left unlimited; the skills carry their own.
JointChain planar_two_link_chain(const PlanarTwoLinkParameters& parameters);
JointChain wam4_chain(const Wam4Options& options = {});

}  // namespace gpmpc::core

#include "gpmpc/core/model/detail/joint_chain-inl.hpp"
