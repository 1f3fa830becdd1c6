#include "gpmpc/setup/urdf_arm.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include <Eigen/Geometry>
#include <console_bridge/console.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::setup {
namespace {

using core::Matrix3;
using core::Scalar;
using core::Vector3;

constexpr Scalar kInfinity = std::numeric_limits<Scalar>::infinity();

// urdfdom reports why it refused a file through console_bridge; while one
// file is parsed its errors are kept for the exception's message, and
// everything else goes where it went before.
class UrdfErrorCapture final : public console_bridge::OutputHandler {
 public:
  UrdfErrorCapture() : previous_(console_bridge::getOutputHandler()) { console_bridge::useOutputHandler(this); }
  ~UrdfErrorCapture() override {
    // Twice: console_bridge remembers the handler it replaces, and this one
    // must not be remembered once it is gone.
    console_bridge::useOutputHandler(previous_);
    console_bridge::useOutputHandler(previous_);
  }
  UrdfErrorCapture(const UrdfErrorCapture&) = delete;
  UrdfErrorCapture& operator=(const UrdfErrorCapture&) = delete;

  void log(const std::string& text, console_bridge::LogLevel level, const char* filename, int line) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      errors_.push_back(text);
    } else if (previous_ != nullptr) {
      previous_->log(text, level, filename, line);
    }
  }

  std::string joined() const {
    std::string all;
    for (const std::string& e : errors_) all += (all.empty() ? "" : "; ") + e;
    return all;
  }

 private:
  console_bridge::OutputHandler* previous_;
  std::vector<std::string> errors_;
};

// A rigid transform: x_parent = rotation · x_child + position.
struct Pose {
  Matrix3 rotation = Matrix3::Identity();
  Vector3 position = Vector3::Zero();
};

Pose compose(const Pose& a, const Pose& b) { return {a.rotation * b.rotation, a.rotation * b.position + a.position}; }

Pose to_pose(const urdf::Pose& pose) {
  const urdf::Rotation& r = pose.rotation;
  Pose out;
  out.rotation = Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
  out.position = Vector3(pose.position.x, pose.position.y, pose.position.z);
  return out;
}

const char* type_name(const urdf::Joint& joint) {
  switch (joint.type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "of unknown type";
  }
}

bool turns(const urdf::Joint& joint) {
  return joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS;
}

std::string in_quotes(const std::string& name) { return "'" + name + "'"; }

// One mass of a lumped link: its mass, COM and inertia about that COM, all
// in the moving link's frame.
struct MassPart {
  Scalar mass_kg = 0.0;
  Vector3 com_m = Vector3::Zero();
  Matrix3 inertia_kgm2 = Matrix3::Zero();
};

class UrdfArmReader {
 public:
  UrdfArmReader(const std::filesystem::path& file, const urdf::ModelInterface& model, const UrdfArmOptions& options)
      : file_(file), model_(model), options_(options) {}

  core::JointChain read() {
    find_base();
    collect_subtree(base_);
    find_tool();
    find_path();
    check_joints();
    assign_bodies();
    return build_chain();
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw ConfigError(file_.string() + ": " + what); }

  void find_base() {
    if (options_.base_link.empty()) {
      base_ = model_.getRoot();
      if (!base_) fail("the robot has no root link");
    } else {
      base_ = model_.getLink(options_.base_link);
      if (!base_) fail("there is no link " + in_quotes(options_.base_link) + " (the base link asked for)");
    }
  }

  // Every link at and below `root`, each after its parent, siblings in the
  // order urdfdom keeps them.
  void collect_subtree(const urdf::LinkConstSharedPtr& root) {
    std::vector<urdf::LinkConstSharedPtr> stack{root};
    while (!stack.empty()) {
      urdf::LinkConstSharedPtr link = stack.back();
      stack.pop_back();
      subtree_.push_back(link);
      for (auto it = link->child_links.rbegin(); it != link->child_links.rend(); ++it) stack.push_back(*it);
    }
  }

  bool has_moving_joint_below(const urdf::LinkConstSharedPtr& link) const {
    for (const urdf::LinkSharedPtr& child : link->child_links) {
      if (child->parent_joint->type != urdf::Joint::FIXED || has_moving_joint_below(child)) return true;
    }
    return false;
  }

  void leaves_below(const urdf::LinkConstSharedPtr& link, std::vector<urdf::LinkConstSharedPtr>& leaves) const {
    if (link->child_links.empty()) leaves.push_back(link);
    for (const urdf::LinkSharedPtr& child : link->child_links) leaves_below(child, leaves);
  }

  void find_tool() {
    if (!options_.tool_link.empty()) {
      tool_ = model_.getLink(options_.tool_link);
      if (!tool_) fail("there is no link " + in_quotes(options_.tool_link) + " (the tool link asked for)");
      for (urdf::LinkConstSharedPtr link = tool_; link != base_; link = link->getParent()) {
        if (!link)
          fail("the tool link " + in_quotes(tool_->name) + " is not below the base link " + in_quotes(base_->name));
      }
      return;
    }
    // Follow the moving joints down; a link where two branches lead to
    // moving joints is no serial chain.
    urdf::LinkConstSharedPtr link = base_;
    for (;;) {
      std::vector<urdf::LinkConstSharedPtr> moving_branches;
      for (const urdf::LinkSharedPtr& child : link->child_links) {
        if (child->parent_joint->type != urdf::Joint::FIXED || has_moving_joint_below(child))
          moving_branches.push_back(child);
      }
      if (moving_branches.empty()) break;
      if (moving_branches.size() > 1)
        fail("not a serial chain: below link " + in_quotes(link->name) + ", both joint " +
             in_quotes(moving_branches[0]->parent_joint->name) + " and joint " +
             in_quotes(moving_branches[1]->parent_joint->name) + " lead to moving joints");
      link = moving_branches.front();
    }
    std::vector<urdf::LinkConstSharedPtr> leaves;
    leaves_below(link, leaves);
    if (leaves.size() > 1) {
      std::string names;
      for (const auto& leaf : leaves) names += (names.empty() ? "" : ", ") + in_quotes(leaf->name);
      fail("several links end the chain below link " + in_quotes(link->name) + " (" + names +
           "); name the tool link (tool_link)");
    }
    tool_ = leaves.front();
  }

  // The joints from the base link down to the tool link, in order.
  void find_path() {
    std::vector<urdf::JointConstSharedPtr> reversed;
    for (urdf::LinkConstSharedPtr link = tool_; link != base_; link = link->getParent())
      reversed.push_back(link->parent_joint);
    path_.assign(reversed.rbegin(), reversed.rend());
  }

  void check_joints() const {
    std::map<std::string, bool> on_path;
    for (const auto& joint : path_) {
      on_path[joint->name] = true;
      if (joint->type != urdf::Joint::FIXED && !turns(*joint))
        fail("joint " + in_quotes(joint->name) + " is " + type_name(*joint) +
             "; only revolute and continuous joints are supported (fixed joints are folded in)");
      if (joint->mimic && turns(*joint))
        fail("joint " + in_quotes(joint->name) + " mimics joint " + in_quotes(joint->mimic->joint_name) +
             "; every joint of the chain must move on its own");
    }
    for (const auto& link : subtree_) {
      if (link == base_) continue;
      const urdf::Joint& joint = *link->parent_joint;
      if (joint.type == urdf::Joint::FIXED || on_path.count(joint.name) != 0) continue;
      bool below_tool = false;
      for (urdf::LinkConstSharedPtr above = link; above && !below_tool; above = above->getParent())
        below_tool = above == tool_;
      fail("not a serial chain: joint " + in_quotes(joint.name) + " (" + type_name(joint) + ", child link " +
           in_quotes(link->name) + ") is off the chain from link " + in_quotes(base_->name) + " to link " +
           in_quotes(tool_->name) +
           (below_tool ? "; it moves links below the tool link: choose a tool link at the chain's end"
                       : "; make it fixed or remove it"));
    }
    int count = 0;
    std::string names;
    for (const auto& joint : path_) {
      if (!turns(*joint)) continue;
      ++count;
      names += (names.empty() ? "" : ", ") + in_quotes(joint->name);
    }
    if (count < core::kMinChainJoints || count > core::kMaxChainJoints)
      fail("the chain from link " + in_quotes(base_->name) + " to link " + in_quotes(tool_->name) + " has " +
           std::to_string(count) + " revolute or continuous joints" + (names.empty() ? "" : " (" + names + ")") +
           "; an arm needs " + std::to_string(core::kMinChainJoints) + " to " + std::to_string(core::kMaxChainJoints));
  }

  // Each link's moving body (0: the base, i: the child of the i-th moving
  // joint of the path) and its pose in that body's frame.
  void assign_bodies() {
    int moving = 0;
    std::map<std::string, int> chain_index;
    for (const auto& joint : path_) {
      if (turns(*joint)) chain_index[joint->name] = ++moving;
    }
    for (const auto& link : subtree_) {
      if (link == base_) {
        body_[link->name] = 0;
        pose_[link->name] = Pose{};
        continue;
      }
      const urdf::Joint& joint = *link->parent_joint;
      if (turns(joint)) {
        body_[link->name] = chain_index.at(joint.name);
        pose_[link->name] = Pose{};
      } else {
        body_[link->name] = body_.at(joint.parent_link_name);
        pose_[link->name] = compose(pose_.at(joint.parent_link_name), to_pose(joint.parent_to_joint_origin_transform));
      }
    }
  }

  MassPart mass_part(const urdf::Link& link) const {
    const urdf::Inertial& inertial = *link.inertial;
    MassPart part;
    part.mass_kg = inertial.mass;
    Matrix3 inertia;
    inertia << inertial.ixx, inertial.ixy, inertial.ixz,  //
        inertial.ixy, inertial.iyy, inertial.iyz,         //
        inertial.ixz, inertial.iyz, inertial.izz;
    if (!std::isfinite(part.mass_kg) || !inertia.allFinite())
      fail("link " + in_quotes(link.name) + ": its <inertial> holds a number that is not finite");
    if (part.mass_kg < 0.0)
      fail("link " + in_quotes(link.name) + " has a negative mass (" + std::to_string(part.mass_kg) + " kg)");
    const Pose frame = compose(pose_.at(link.name), to_pose(inertial.origin));
    part.com_m = frame.position;
    part.inertia_kgm2 = frame.rotation * inertia * frame.rotation.transpose();
    return part;
  }

  // The parts of one body as one rigid body: mass, COM, inertia about it.
  static core::LinkInertial lump(const std::vector<MassPart>& parts) {
    core::LinkInertial out;
    Vector3 moment = Vector3::Zero();
    for (const MassPart& p : parts) {
      out.mass_kg += p.mass_kg;
      moment += p.mass_kg * p.com_m;
    }
    if (!(out.mass_kg > 0.0)) return out;
    out.com_m = moment / out.mass_kg;
    for (const MassPart& p : parts) {
      const Vector3 d = p.com_m - out.com_m;
      out.inertia_com_kgm2 += p.inertia_kgm2 + p.mass_kg * (d.squaredNorm() * Matrix3::Identity() - d * d.transpose());
    }
    // Exactly symmetric, whatever the rounding of the rotations.
    out.inertia_com_kgm2 = (0.5 * (out.inertia_com_kgm2 + out.inertia_com_kgm2.transpose())).eval();
    return out;
  }

  core::JointChain build_chain() const {
    core::JointChain chain;
    chain.name = model_.getName();
    chain.source = file_.string();
    for (const auto& joint : path_) {
      if (!turns(*joint)) continue;
      core::ChainJoint out;
      out.name = joint->name;
      out.link_name = joint->child_link_name;
      const Pose origin = compose(pose_.at(joint->parent_link_name), to_pose(joint->parent_to_joint_origin_transform));
      out.origin_rotation = origin.rotation;
      out.origin_position_m = origin.position;
      const Vector3 axis(joint->axis.x, joint->axis.y, joint->axis.z);
      if (!axis.allFinite() || !(axis.norm() > 1e-12))
        fail("joint " + in_quotes(joint->name) + " has a zero axis; give <axis xyz> a direction");
      out.axis = axis.normalized();
      read_limits(*joint, out);
      chain.joints.push_back(out);
    }
    // Every link's inertial into its body's.
    std::vector<std::vector<MassPart>> parts(chain.joints.size() + 1);
    for (const auto& link : subtree_) {
      if (link->inertial) parts[static_cast<std::size_t>(body_.at(link->name))].push_back(mass_part(*link));
    }
    for (std::size_t i = 0; i < chain.joints.size(); ++i) {
      core::ChainJoint& joint = chain.joints[i];
      joint.link = lump(parts[i + 1]);
      if (!(joint.link.mass_kg > 0.0))
        fail("link " + in_quotes(joint.link_name) + " (moved by joint " + in_quotes(joint.name) +
             ") has no mass, nor has any link fixed to it; give it an <inertial> with a mass > 0");
    }
    const Vector3 offset = options_.tool_offset_m.value_or(Vector3::Zero());
    if (!offset.allFinite()) fail("the tool offset is not finite");
    const Pose& tool = pose_.at(tool_->name);
    chain.tool_point_m = tool.rotation * offset + tool.position;
    chain.tool_link = tool_->name;
    chain.base_rotation = Matrix3::Identity();
    chain.base_position_m = Vector3::Zero();
    chain.gravity_mps2 = Vector3(0.0, 0.0, -9.81);
    return chain;
  }

  void read_limits(const urdf::Joint& joint, core::ChainJoint& out) const {
    const urdf::JointLimits* limits = joint.limits.get();
    if (joint.type == urdf::Joint::CONTINUOUS) {
      out.continuous = true;
      out.position_min_rad = -kInfinity;
      out.position_max_rad = kInfinity;
    } else {
      // urdfdom refuses a revolute joint without <limit>.
      if (limits == nullptr) fail("joint " + in_quotes(joint.name) + " is revolute but has no <limit>");
      if (!(limits->lower < limits->upper)) {
        std::ostringstream m;
        m.precision(17);
        m << "joint " << in_quotes(joint.name) << " is revolute with limits lower " << limits->lower << ", upper "
          << limits->upper << ": no range of motion (make it continuous if it has no limits)";
        fail(m.str());
      }
      out.position_min_rad = limits->lower;
      out.position_max_rad = limits->upper;
    }
    if (limits == nullptr) return;
    // URDF requires effort and velocity in <limit>; 0 is read as not given.
    const auto limit = [&](Scalar value, const char* what) {
      if (std::isnan(value) || value < 0.0) {
        std::ostringstream m;
        m.precision(17);
        m << "joint " << in_quotes(joint.name) << " has " << what << " limit " << value
          << "; it must be >= 0 (0: none)";
        fail(m.str());
      }
      return value == 0.0 ? kInfinity : value;
    };
    out.effort_limit_nm = limit(limits->effort, "an effort");
    out.velocity_limit_radps = limit(limits->velocity, "a velocity");
  }

  const std::filesystem::path& file_;
  const urdf::ModelInterface& model_;
  const UrdfArmOptions& options_;
  urdf::LinkConstSharedPtr base_;
  urdf::LinkConstSharedPtr tool_;
  std::vector<urdf::LinkConstSharedPtr> subtree_;
  std::vector<urdf::JointConstSharedPtr> path_;
  std::map<std::string, int> body_;
  std::map<std::string, Pose> pose_;
};

}  // namespace

core::JointChain read_urdf_arm(const std::filesystem::path& file, const UrdfArmOptions& options) {
  const std::string where = file.string();
  std::error_code error;
  if (!std::filesystem::exists(file, error)) throw MissingInputError(where + ": no such file");
  // A device or a folder is no arm file, and /dev/zero would never end.
  if (!std::filesystem::is_regular_file(file, error)) throw ConfigError(where + ": not a regular file");
  constexpr std::uintmax_t kMaxArmFileBytes = 16u << 20;
  if (const std::uintmax_t bytes = std::filesystem::file_size(file, error); error || bytes > kMaxArmFileBytes)
    throw ConfigError(where + ": larger than " + std::to_string(kMaxArmFileBytes >> 20) +
                      " MiB, or its size cannot be read");
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  if (!in || !(text << in.rdbuf())) throw ConfigError(where + ": cannot be read");

  urdf::ModelInterfaceSharedPtr model;
  {
    UrdfErrorCapture capture;
    try {
      model = urdf::parseURDF(text.str());
    } catch (const std::exception& e) {
      throw ConfigError(where + ": not a valid URDF file: " + e.what());
    }
    if (!model) {
      const std::string why = capture.joined();
      throw ConfigError(where + ": not a valid URDF file" + (why.empty() ? std::string() : ": " + why));
    }
  }

  core::JointChain chain = UrdfArmReader(file, *model, options).read();
  try {
    core::validate(chain);
  } catch (const core::SetupError& e) {
    const std::string what = e.what();
    throw ConfigError(what.find(where) == std::string::npos ? where + ": " + what : what);
  }
  return chain;
}

}  // namespace gpmpc::setup
