// The arm files' dynamics against an independent implementation: Orocos
// KDL, which reads the same URDF through kdl_parser and keeps every link,
// fixed joints included, as a segment of its own (so the folding of fixed
// joints and the lumping of inertials are checked too). For each arm, at
// 50 random states, SerialArm<Nq>(read_urdf_arm(file)) against
//   M(q)           KDL::ChainDynParam::JntToMass
//   C(q, q̇) q̇      ChainDynParam::JntToCoriolis
//   g(q)           ChainDynParam::JntToGravity
//   τ(q, q̇, q̈)     ChainIdSolver_RNE, and TreeIdSolver_RNE on the whole tree
//   tool point     ChainFkSolverPos_recursive
//   J (linear)     ChainJntToJacSolver, reference point moved to the tool point
// KDL takes gravity as a vector in the base frame: (0, 0, −9.81), the
// reader's convention. The arms: the shipped planar2.urdf and wam4.urdf, the
// three-link arm of docs/own-arm, and a 7-joint chain written here with
// tilted axes, turned joint origins, products of inertia, off-axis COMs,
// fixed joints between moving ones and massive links fixed on and off the
// path. Links off the path are not in KDL's chain, only in its tree: that
// arm is compared with the tree's inverse dynamics.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include <unistd.h>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl/treeidsolver_recursive_newton_euler.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/setup/urdf_arm.hpp"
#include "support/temp_folder.hpp"

namespace {

namespace fs = std::filesystem;
using gpmpc::core::Matrix3;
using gpmpc::core::SerialArm;
using gpmpc::core::Vector3;
using gpmpc::setup::read_urdf_arm;
using gpmpc::setup::UrdfArmOptions;

constexpr double kPi = 3.141592653589793;
const fs::path kArmsDir = GPMPC_ARMS_DIR;
const fs::path kOwnArmDir = GPMPC_OWN_ARM_DIR;

// Two implementations of the same rigid-body algorithms in double precision
// differ by rounding only: ~1e-15 relative. 1e-9 leaves room for ill-
// conditioned sums and still catches any modelling difference (a product of
// inertia's sign moves the WAM's M by ~1e-2, a millimetre of COM by ~1e-3).
constexpr double kAgreement = 1e-9;

// |a − b| / max(|b|, 1e-3), b being KDL's: the floor, 1 mN·m, 1 mm or
// 1e-3 kg·m² (m/rad for J), stands for quantities that vanish at a state
// (g at the upright WAM, the planar arm's x row); there 1e-9 of the floor,
// 1e-12 absolute, is still ~1000 roundings of the O(1–10) terms summed.
double relative_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-3);
}

// The worst relative difference per quantity over the states of one arm.
struct Worst {
  std::map<std::string, double> by_quantity;
  void add(const std::string& quantity, double difference) {
    double& worst = by_quantity[quantity];
    worst = std::max(worst, difference);
  }
  double overall() const {
    double worst = 0.0;
    for (const auto& [quantity, difference] : by_quantity) worst = std::max(worst, difference);
    return worst;
  }
  std::string report(const std::string& arm) const {
    std::ostringstream out;
    out << "worst relative difference against KDL, " << arm << ":";
    out.precision(2);
    for (const auto& [quantity, difference] : by_quantity) out << " " << quantity << " " << difference;
    return out.str();
  }
};

KDL::JntArray to_kdl(const Eigen::VectorXd& v) {
  KDL::JntArray out(static_cast<unsigned>(v.size()));
  out.data = v;
  return out;
}

// One arm read both ways, compared at 50 random states. chain_dynamics:
// compare with KDL's chain solvers too (false when links hang off the
// path, which KDL's chain leaves out).
template <int Nq>
Worst compare_with_kdl(const fs::path& file, const UrdfArmOptions& options, bool chain_dynamics, unsigned seed) {
  const SerialArm<Nq> arm(read_urdf_arm(file, options));

  KDL::Tree tree;
  REQUIRE(kdl_parser::treeFromFile(file.string(), tree));
  const std::string base = options.base_link.empty() ? tree.getRootSegment()->first : options.base_link;
  const std::string tool = options.tool_link.empty() ? std::string("tool") : options.tool_link;
  KDL::Chain chain;
  REQUIRE(tree.getChain(base, tool, chain));
  REQUIRE(chain.getNrOfJoints() == static_cast<unsigned>(Nq));
  REQUIRE(tree.getNrOfJoints() == static_cast<unsigned>(Nq));
  const KDL::Vector gravity(0.0, 0.0, -9.81);
  KDL::ChainDynParam dynamics(chain, gravity);
  KDL::ChainIdSolver_RNE inverse_dynamics(chain, gravity);
  KDL::ChainFkSolverPos_recursive forward_kinematics(chain);
  KDL::ChainJntToJacSolver jacobian_solver(chain);
  KDL::TreeIdSolver_RNE tree_dynamics(tree, gravity);
  KDL::TreeIdSolver_RNE tree_dynamics_without_gravity(tree, KDL::Vector::Zero());

  // The tree numbers its joints in its own order: by joint name.
  const gpmpc::core::JointChain read = read_urdf_arm(file, options);
  std::vector<int> tree_index(static_cast<std::size_t>(Nq));
  for (const auto& [name, element] : tree.getSegments()) {
    const KDL::Segment& segment = GetTreeElementSegment(element);
    if (segment.getJoint().getType() == KDL::Joint::Fixed) continue;
    for (int i = 0; i < Nq; ++i) {
      if (read.joints[static_cast<std::size_t>(i)].name == segment.getJoint().getName())
        tree_index[static_cast<std::size_t>(i)] = static_cast<int>(GetTreeElementQNr(element));
    }
  }
  const auto to_tree = [&](const Eigen::VectorXd& v) {
    KDL::JntArray out(static_cast<unsigned>(Nq));
    for (int i = 0; i < Nq; ++i) out(static_cast<unsigned>(tree_index[static_cast<std::size_t>(i)])) = v(i);
    return out;
  };
  const auto from_tree = [&](const KDL::JntArray& v) {
    Eigen::VectorXd out(Nq);
    for (int i = 0; i < Nq; ++i) out(i) = v(static_cast<unsigned>(tree_index[static_cast<std::size_t>(i)]));
    return out;
  };
  const auto tree_torques = [&](KDL::TreeIdSolver_RNE& solver, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                const Eigen::VectorXd& qdd) {
    KDL::JntArray torques(static_cast<unsigned>(Nq));
    REQUIRE(solver.CartToJnt(to_tree(q), to_tree(qd), to_tree(qdd), KDL::WrenchMap(), torques) >= 0);
    return from_tree(torques);
  };

  const Vector3 offset = options.tool_offset_m.value_or(Vector3::Zero());
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-2.0, 2.0), acceleration(-3.0, 3.0);
  using Vec = typename SerialArm<Nq>::JointVec;
  Worst worst;
  for (int sample = 0; sample < 50; ++sample) {
    Vec q, qd, qdd;
    for (int i = 0; i < Nq; ++i) {
      q(i) = angle(random);
      qd(i) = rate(random);
      qdd(i) = acceleration(random);
    }
    CAPTURE(file.string(), sample, q.transpose(), qd.transpose(), qdd.transpose());
    const KDL::JntArray kq = to_kdl(q), kqd = to_kdl(qd), kqdd = to_kdl(qdd);

    // Kinematics: the chain's tip frame is the tool link's.
    KDL::Frame tip;
    REQUIRE(forward_kinematics.JntToCart(kq, tip) >= 0);
    const KDL::Vector tool_point = tip * KDL::Vector(offset.x(), offset.y(), offset.z());
    const Eigen::Vector3d kdl_tool(tool_point.x(), tool_point.y(), tool_point.z());
    KDL::Jacobian jacobian(static_cast<unsigned>(Nq));
    REQUIRE(jacobian_solver.JntToJac(kq, jacobian) >= 0);
    jacobian.changeRefPoint(tip.M * KDL::Vector(offset.x(), offset.y(), offset.z()));
    gpmpc::core::ToolKinematics<Nq> ours;
    arm.tool_kinematics(q, qd, ours);
    worst.add("tool", relative_difference(ours.position_m, kdl_tool));
    worst.add("J", relative_difference(ours.jacobian, jacobian.data.topRows<3>()));

    // Dynamics, whole tree.
    const Vec g = arm.gravity_torques(q);
    const Vec v = arm.bias_forces(q, qd);
    const Vec tau = arm.inverse_dynamics(q, qd, qdd);
    Eigen::MatrixXd tree_mass(Nq, Nq);
    for (int j = 0; j < Nq; ++j)
      tree_mass.col(j) =
          tree_torques(tree_dynamics_without_gravity, q, Eigen::VectorXd::Zero(Nq), Eigen::VectorXd::Unit(Nq, j));
    worst.add("M(tree)", relative_difference(arm.mass_matrix(q), tree_mass));
    worst.add("g(tree)", relative_difference(
                             g, tree_torques(tree_dynamics, q, Eigen::VectorXd::Zero(Nq), Eigen::VectorXd::Zero(Nq))));
    worst.add("tau(tree)", relative_difference(tau, tree_torques(tree_dynamics, q, qd, qdd)));
    if (!chain_dynamics) continue;

    // Dynamics, KDL's chain solvers.
    KDL::JntSpaceInertiaMatrix mass(static_cast<unsigned>(Nq));
    KDL::JntArray coriolis(static_cast<unsigned>(Nq)), gravity_torques(static_cast<unsigned>(Nq)),
        torques(static_cast<unsigned>(Nq));
    REQUIRE(dynamics.JntToMass(kq, mass) >= 0);
    REQUIRE(dynamics.JntToCoriolis(kq, kqd, coriolis) >= 0);
    REQUIRE(dynamics.JntToGravity(kq, gravity_torques) >= 0);
    REQUIRE(inverse_dynamics.CartToJnt(kq, kqd, kqdd, KDL::Wrenches(chain.getNrOfSegments()), torques) >= 0);
    worst.add("M", relative_difference(arm.mass_matrix(q), mass.data));
    worst.add("Cqd", relative_difference(v - g, coriolis.data));
    worst.add("C(q,qd)qd", relative_difference(arm.coriolis_matrix(q, qd) * qd, coriolis.data));
    worst.add("g", relative_difference(g, gravity_torques.data));
    worst.add("tau", relative_difference(tau, torques.data));
  }
  std::cout << worst.report(file.filename().string()) << "\n";
  return worst;
}

void check(const Worst& worst) {
  for (const auto& [quantity, difference] : worst.by_quantity) {
    CAPTURE(quantity);
    CHECK(difference < kAgreement);
  }
}

// A 7-joint chain with nothing lined up, written to a file of its own
// (numbers drawn from a fixed seed, printed with 17 digits). with_branches
// hangs massive links off the path by fixed joints.
class SevenJointChain {
 public:
  explicit SevenJointChain(bool with_branches) : random_(7), with_branches_(with_branches) {}

  std::string urdf() {
    std::ostringstream out;
    out << std::setprecision(17);
    out << "<?xml version=\"1.0\"?>\n<robot name=\"seven_joint_chain\">\n";
    out << "  <link name=\"base_link\"/>\n";
    // A massive pedestal, fixed before the first joint: part of the ground.
    fixed(out, "pedestal_joint", "base_link", "pedestal");
    massive_link(out, "pedestal", 8.0);
    std::string parent = "pedestal";
    for (int i = 1; i <= 7; ++i) {
      const std::string name = "link" + std::to_string(i);
      out << "  <joint name=\"j" << i << "\" type=\"" << (i == 5 ? "continuous" : "revolute") << "\">\n"
          << "    <parent link=\"" << parent << "\"/><child link=\"" << name << "\"/>\n";
      origin(out, 0.1, 0.3);
      // A tilted axis of any length: the reader normalises it.
      const Eigen::Vector3d axis = random_direction() * uniform(0.5, 2.0);
      out << "    <axis xyz=\"" << axis.x() << " " << axis.y() << " " << axis.z() << "\"/>\n"
          << "    <limit lower=\"-2.5\" upper=\"2.5\" effort=\"50\" velocity=\"2\"/>\n  </joint>\n";
      massive_link(out, name, uniform(0.5, 4.0));
      parent = name;
      if (i == 4) {
        // A flange between joints 4 and 5: its mass lumps into link 4, its
        // pose into joint 5's origin.
        fixed(out, "flange_joint", parent, "flange");
        massive_link(out, "flange", 0.3);
        parent = "flange";
      }
      if (i == 2) {
        // A massless frame between joints 2 and 3.
        fixed(out, "bracket_joint", parent, "bracket");
        out << "  <link name=\"bracket\"/>\n";
        parent = "bracket";
      }
      if (with_branches_ && i == 3) {
        fixed(out, "camera_joint", name, "camera");
        massive_link(out, "camera", 0.4);
        fixed(out, "lens_joint", "camera", "lens");
        massive_link(out, "lens", 0.1);
      }
      if (with_branches_ && i == 6) {
        fixed(out, "cable_guide_joint", name, "cable_guide");
        massive_link(out, "cable_guide", 0.2);
      }
    }
    // A tool with mass, fixed to link 7: lumped into it.
    fixed(out, "tool_joint", parent, "tool");
    massive_link(out, "tool", 0.25);
    out << "</robot>\n";
    return out.str();
  }

 private:
  double uniform(double low, double high) { return std::uniform_real_distribution<double>(low, high)(random_); }

  Eigen::Vector3d random_direction() {
    Eigen::Vector3d v;
    do {
      v = Eigen::Vector3d(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    } while (v.norm() < 0.2 || v.norm() > 1.0);
    return v.normalized();
  }

  void origin(std::ostringstream& out, double min_z, double max_z) {
    out << "    <origin xyz=\"" << uniform(-0.05, 0.05) << " " << uniform(-0.05, 0.05) << " " << uniform(min_z, max_z)
        << "\" rpy=\"" << uniform(-0.6, 0.6) << " " << uniform(-0.6, 0.6) << " " << uniform(-0.6, 0.6) << "\"/>\n";
  }

  void fixed(std::ostringstream& out, const std::string& name, const std::string& parent, const std::string& child) {
    out << "  <joint name=\"" << name << "\" type=\"fixed\">\n"
        << "    <parent link=\"" << parent << "\"/><child link=\"" << child << "\"/>\n";
    origin(out, 0.0, 0.1);
    out << "  </joint>\n";
  }

  // A rigid body's inertial: principal moments that obey the triangle
  // inequality, on turned axes (products of inertia), in a turned inertial
  // frame, at a COM off the link's axis.
  void massive_link(std::ostringstream& out, const std::string& name, double mass_kg) {
    const double a = uniform(0.005, 0.05), b = uniform(0.005, 0.05);
    const double c = uniform(std::abs(a - b) + 1e-3, a + b - 1e-3);
    const Matrix3 turn = Eigen::AngleAxisd(uniform(0.3, 2.5), random_direction()).toRotationMatrix();
    const Matrix3 inertia = turn * Eigen::Vector3d(a, b, c).asDiagonal() * turn.transpose();
    out << "  <link name=\"" << name << "\">\n    <inertial>\n";
    out << "      <origin xyz=\"" << uniform(-0.03, 0.03) << " " << uniform(-0.03, 0.03) << " " << uniform(0.02, 0.15)
        << "\" rpy=\"" << uniform(-1.0, 1.0) << " " << uniform(-1.0, 1.0) << " " << uniform(-1.0, 1.0) << "\"/>\n";
    out << "      <mass value=\"" << mass_kg << "\"/>\n";
    out << "      <inertia ixx=\"" << inertia(0, 0) << "\" ixy=\"" << inertia(0, 1) << "\" ixz=\"" << inertia(0, 2)
        << "\" iyy=\"" << inertia(1, 1) << "\" iyz=\"" << inertia(1, 2) << "\" izz=\"" << inertia(2, 2) << "\"/>\n";
    out << "    </inertial>\n  </link>\n";
  }

  std::mt19937 random_;
  bool with_branches_;
};

using gpmpc::test::TempFolder;

}  // namespace

TEST_CASE("planar2.urdf agrees with KDL", "[model][urdf][kdl]") {
  check(compare_with_kdl<2>(kArmsDir / "planar2.urdf", {}, true, 101));
}

TEST_CASE("wam4.urdf agrees with KDL", "[model][urdf][kdl]") {
  check(compare_with_kdl<4>(kArmsDir / "wam4.urdf", {}, true, 102));
}

TEST_CASE("three-link-arm.urdf agrees with KDL", "[model][urdf][kdl]") {
  check(compare_with_kdl<3>(kOwnArmDir / "three-link-arm.urdf", {}, true, 103));
}

TEST_CASE("a 7-joint urdf chain with nothing lined up agrees with KDL", "[model][urdf][kdl]") {
  const TempFolder folder("gpmpc-kdl");
  SECTION("serial") {
    const fs::path file = folder.write("seven_joint_chain.urdf", SevenJointChain(false).urdf());
    check(compare_with_kdl<7>(file, {}, true, 104));
  }
  SECTION("with a tool offset") {
    const fs::path file = folder.write("seven_joint_chain.urdf", SevenJointChain(false).urdf());
    UrdfArmOptions options;
    options.tool_link = "tool";
    options.tool_offset_m = Vector3(0.03, -0.02, 0.07);
    check(compare_with_kdl<7>(file, options, true, 105));
  }
  SECTION("with links fixed off the path (KDL's tree)") {
    const fs::path file = folder.write("seven_joint_branches.urdf", SevenJointChain(true).urdf());
    UrdfArmOptions options;
    options.tool_link = "tool";
    check(compare_with_kdl<7>(file, options, false, 106));
  }
}
