// The reader of arm files: a URDF robot description (read with urdfdom)
// turned into core::JointChain, the run-time serial chain that
// core::SerialArm<Nq> and the simulator's plants are built from.
//
// What it reads, from base_link down to tool_link (arms/README.md has the
// user's view, with an example):
//   - revolute and continuous joints become the chain's joints, in order;
//     the axis (any non-zero length) is normalised; origin and axis are
//     taken as URDF defines them (origin in the parent link's frame, axis
//     in the joint frame, which is the child link's frame);
//   - fixed joints are folded in: a fixed joint before a moving joint
//     composes into that joint's origin, and every link rigidly attached to
//     a moving link (by fixed joints, on the path or hanging off it) has its
//     inertial lumped into that link's: masses add, the COM is the
//     mass-weighted mean, inertias are rotated onto the link's axes and
//     moved to the common COM (parallel-axis theorem);
//   - limits: revolute <limit lower upper> become the position limits,
//     continuous joints are unlimited (continuous = true); effort and
//     velocity come from <limit>, where 0 (or no <limit> on a continuous
//     joint) means "not given" and reads as unlimited (infinity);
//   - the tool point is tool_link's origin, plus tool_offset_m in that
//     link's frame, expressed in the last moving link's frame;
//   - the base link's frame is the world (base_rotation identity, base at
//     the origin), gravity (0, 0, −9.81) m/s²; chain.name is the robot's
//     name, chain.source the file as given.
// Links above base_link, and the base link's own inertial and everything
// rigidly attached to it, are the ground: they carry no dynamics.
//
// What it refuses, with a ConfigError that names the file and the joint or
// link at fault: a file urdfdom cannot parse (its own message is quoted),
// an unknown base or tool link, a tool link not below the base link, a
// prismatic, planar or floating joint on the path, a mimic joint, any
// moving joint off the path (the arm must be a serial chain), a zero axis,
// a revolute joint whose limits give no range (lower >= upper), a negative
// effort or velocity limit, a negative link mass, a moving link without
// mass after lumping, a joint count outside [core::kMinChainJoints,
// core::kMaxChainJoints], and whatever core::validate refuses (an inertia
// that violates the triangle inequality, say). A file that does not exist
// throws MissingInputError.
//
// Not read (URDF has no field for them, or the model has no use): rotor
// inertia (the chain's is zero: the direct-drive arm), <dynamics> damping
// and friction, <safety_controller>, <calibration>, visual and collision
// geometry, <transmission> and <gazebo> elements.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/setup/config.hpp"

namespace gpmpc::setup {

struct UrdfArmOptions {
  // The link whose frame is the world: empty for the file's root link.
  std::string base_link;
  // The link that carries the tool point: empty for the single leaf below
  // the chain's last moving joint (an error if there are several).
  std::string tool_link;
  // The tool point in tool_link's frame, in m; empty for the frame's origin.
  std::optional<core::Vector3> tool_offset_m;
};

// Throws ConfigError (MissingInputError for a file that does not exist);
// see the header comment for what is read and what is refused.
core::JointChain read_urdf_arm(const std::filesystem::path& file, const UrdfArmOptions& options = {});

}  // namespace gpmpc::setup
