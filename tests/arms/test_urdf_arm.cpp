// The arm files read into joint chains (setup/urdf_arm.hpp): the shipped
// URDF files against the built-in models they describe, the newcomer's
// three-link arm, the folding of fixed joints, and every refusal, each
// with a message that names the file and the joint or link at fault.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>

#include <unistd.h>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/setup/urdf_arm.hpp"
#include "support/temp_folder.hpp"

namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using gpmpc::core::JointChain;
using gpmpc::core::Matrix3;
using gpmpc::core::SerialArm;
using gpmpc::core::Vector3;
using gpmpc::setup::ConfigError;
using gpmpc::setup::MissingInputError;
using gpmpc::setup::read_urdf_arm;
using gpmpc::setup::UrdfArmOptions;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.141592653589793;

const fs::path kArmsDir = GPMPC_ARMS_DIR;
const fs::path kOwnArmDir = GPMPC_OWN_ARM_DIR;

// |a − b| relative to |b|, with a floor of 1e-3 in b's unit (kg·m², N·m, m,
// m/rad): below it the bound is 1e-15 absolute, a few roundings of the
// O(1–10) terms that make up every entry.
template <typename A, typename B>
double relative_difference(const A& a, const B& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-3);
}

constexpr double kSameArm = 1e-12;

// The same arm built twice must agree on everything the controller reads.
template <int Nq, typename Reference>
void check_same_dynamics(const SerialArm<Nq>& arm, const Reference& reference, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-2.0, 2.0), acceleration(-3.0, 3.0);
  using Vec = typename SerialArm<Nq>::JointVec;
  for (int sample = 0; sample < 50; ++sample) {
    Vec q, qd, qdd;
    for (int i = 0; i < Nq; ++i) {
      q(i) = angle(random);
      qd(i) = rate(random);
      qdd(i) = acceleration(random);
    }
    CAPTURE(sample, q.transpose(), qd.transpose());
    CHECK(relative_difference(arm.mass_matrix(q), reference.mass_matrix(q)) < kSameArm);
    CHECK(relative_difference(arm.bias_forces(q, qd), reference.bias_forces(q, qd)) < kSameArm);
    CHECK(relative_difference(arm.gravity_torques(q), reference.gravity_torques(q)) < kSameArm);
    CHECK(relative_difference(arm.inverse_dynamics(q, qd, qdd), reference.inverse_dynamics(q, qd, qdd)) < kSameArm);
    gpmpc::core::ToolKinematics<Nq> tool, reference_tool;
    arm.tool_kinematics(q, qd, tool);
    reference.tool_kinematics(q, qd, reference_tool);
    CHECK(relative_difference(tool.position_m, reference_tool.position_m) < kSameArm);
    CHECK(relative_difference(tool.jacobian, reference_tool.jacobian) < kSameArm);
    CHECK(relative_difference(arm.tool_position(q), reference.tool_position(q)) < kSameArm);
  }
}

using gpmpc::test::TempFolder;

// Pieces of small URDF files.
std::string robot(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<robot name=\"test_arm\">\n" + body + "</robot>\n";
}

std::string link(const std::string& name, double mass_kg = 1.0) {
  if (mass_kg == 0.0) return "<link name=\"" + name + "\"/>\n";
  return "<link name=\"" + name + "\"><inertial><origin xyz=\"0 0 0.1\"/><mass value=\"" + std::to_string(mass_kg) +
         "\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.002\"/></inertial></link>\n";
}

std::string joint(const std::string& name, const std::string& type, const std::string& parent, const std::string& child,
                  const std::string& extra = "") {
  std::string text = "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent +
                     "\"/><child link=\"" + child + "\"/><origin xyz=\"0 0 0.3\" rpy=\"0 0 0\"/>";
  if (type == "revolute" || type == "prismatic")
    text += "<limit lower=\"-2\" upper=\"2\" effort=\"10\" velocity=\"1\"/>";
  if (type != "fixed" && extra.find("<axis") == std::string::npos) text += "<axis xyz=\"0 1 0\"/>";
  return text + extra + "</joint>\n";
}

// base_link → j1 → link1 → ... → jN → linkN, all revolute about y.
std::string serial_body(int joints) {
  std::string body = link("base_link", 0.0);
  for (int i = 1; i <= joints; ++i) {
    const std::string parent = i == 1 ? "base_link" : "link" + std::to_string(i - 1);
    body += joint("j" + std::to_string(i), "revolute", parent, "link" + std::to_string(i));
    body += link("link" + std::to_string(i));
  }
  return body;
}

std::string error_of(const fs::path& file, const UrdfArmOptions& options = {}) {
  try {
    read_urdf_arm(file, options);
  } catch (const MissingInputError& e) {
    return std::string("MissingInputError: ") + e.what();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(read without error)";
}

}  // namespace

TEST_CASE("planar2.urdf is the paper's planar arm", "[model][urdf]") {
  const fs::path file = kArmsDir / "planar2.urdf";
  const JointChain chain = read_urdf_arm(file);
  CHECK(chain.name == "planar2");
  CHECK(chain.source == file.string());
  CHECK(chain.tool_link == "tool");
  REQUIRE(chain.num_joints() == 2);
  for (const auto& joint : chain.joints) {
    CHECK(joint.continuous);
    CHECK(joint.position_min_rad == -kInf);
    CHECK(joint.position_max_rad == kInf);
    CHECK(joint.effort_limit_nm == 40.0);
    CHECK(joint.velocity_limit_radps == kInf);  // velocity="0": none given
    CHECK(joint.rotor_inertia_kgm2 == 0.0);
  }
  CHECK(chain.joints[0].name == "shoulder");
  CHECK(chain.joints[1].link_name == "link2");

  const SerialArm<2> arm(chain);
  SECTION("against the built-in chain") {
    const SerialArm<2> builtin(gpmpc::core::planar_two_link_chain(gpmpc::core::PlanarTwoLinkParameters{}));
    check_same_dynamics(arm, builtin, 11);
  }
  SECTION("against the closed form") {
    const gpmpc::core::PlanarTwoLinkArm closed_form;
    check_same_dynamics(arm, closed_form, 12);
    // planar2.md §4's table: M and g at (π/4, −π/3).
    const SerialArm<2>::JointVec q(kPi / 4, -kPi / 3);
    CHECK(std::abs(arm.mass_matrix(q)(0, 0) - 1.166667) < 1e-6);
    CHECK(std::abs(arm.gravity_torques(q)(0) - 16.87712) < 1e-5);
  }
}

TEST_CASE("wam4.urdf is the recommended WAM model", "[model][urdf]") {
  const fs::path file = kArmsDir / "wam4.urdf";
  const JointChain chain = read_urdf_arm(file);
  CHECK(chain.name == "wam4");
  CHECK(chain.tool_link == "tool");
  REQUIRE(chain.num_joints() == 4);
  const double lower[] = {-2.6, -2.0, -2.8, -0.9}, upper[] = {2.6, 2.0, 2.8, 3.1};
  const double effort[] = {62.6, 84.2, 50.1, 26.8};
  const char* names[] = {"base_yaw", "shoulder_pitch", "shoulder_roll", "elbow"};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& joint = chain.joints[i];
    CAPTURE(i);
    CHECK(joint.name == names[i]);
    CHECK_FALSE(joint.continuous);
    CHECK(joint.position_min_rad == lower[i]);
    CHECK(joint.position_max_rad == upper[i]);
    CHECK(joint.effort_limit_nm == effort[i]);
    CHECK(joint.velocity_limit_radps == kInf);
  }
  // The masses as printed, and the tool 0.35 m along z4 (0.90 m up at q = 0).
  CHECK(chain.joints[0].link.mass_kg == 10.76768767);
  CHECK(chain.joints[3].link.mass_kg == 1.06513649);
  const SerialArm<4> arm(chain);
  CHECK((arm.tool_position(SerialArm<4>::JointVec::Zero()) - Vector3(0.0, 0.0, 0.90)).norm() < 1e-15);

  const SerialArm<4> builtin(gpmpc::core::wam4_parameters());
  check_same_dynamics(arm, builtin, 21);
  // And not the printed-sign variant: the products of inertia matter.
  gpmpc::core::Wam4Options printed;
  printed.products_of_inertia = gpmpc::core::Wam4ProductsOfInertia::kAsPrintedLibbarrett;
  const SerialArm<4> libbarrett(gpmpc::core::wam4_parameters(printed));
  const SerialArm<4>::JointVec q(0.3, 0.8, -0.4, 1.2);
  CHECK(relative_difference(arm.mass_matrix(q), libbarrett.mass_matrix(q)) > 1e-3);
}

TEST_CASE("three-link-arm.urdf of docs/own-arm reads with its limits", "[model][urdf]") {
  const JointChain chain = read_urdf_arm(kOwnArmDir / "three-link-arm.urdf");
  CHECK(chain.name == "three_link_arm");
  CHECK(chain.tool_link == "tool");
  REQUIRE(chain.num_joints() == 3);
  const char* names[] = {"base_yaw", "shoulder", "elbow"};
  const double limit[] = {2.6, 2.0, 2.4}, effort[] = {60.0, 60.0, 30.0}, velocity[] = {2.0, 2.0, 2.5};
  const double mass[] = {4.0, 2.5, 1.2};
  const Vector3 axes[] = {Vector3::UnitZ(), Vector3::UnitY(), Vector3::UnitY()};
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& joint = chain.joints[i];
    CAPTURE(i);
    CHECK(joint.name == names[i]);
    CHECK_FALSE(joint.continuous);
    CHECK(joint.position_min_rad == -limit[i]);
    CHECK(joint.position_max_rad == limit[i]);
    CHECK(joint.effort_limit_nm == effort[i]);
    CHECK(joint.velocity_limit_radps == velocity[i]);
    CHECK(joint.link.mass_kg == mass[i]);
    CHECK(joint.axis == axes[i]);
    // Products of inertia and a COM off the link's axis.
    CHECK(joint.link.inertia_com_kgm2(0, 2) != 0.0);
    CHECK(joint.link.com_m.head<2>().norm() > 1e-3);
  }
  CHECK(chain.tool_point_m == Vector3(0.0, 0.0, 0.35));
  const SerialArm<3> arm(chain);
  // Straight up at q = 0: 0.05 + 0.15 + 0.40 + 0.35 m.
  CHECK((arm.tool_position(SerialArm<3>::JointVec::Zero()) - Vector3(0.0, 0.0, 0.95)).norm() < 1e-15);
  // Gravity pulls a forward-leaning arm further forward (toward +x: q > 0 about +y).
  const SerialArm<3>::JointVec leaning(0.0, 0.5, 0.3);
  CHECK(arm.gravity_torques(leaning)(1) < 0.0);
}

TEST_CASE("a urdf's fixed joints fold into origins and its inertials into the moving links", "[model][urdf]") {
  const TempFolder folder("gpmpc-urdf-arm");
  // base_link → (fixed, 0.1 up) pedestal → j1 → link1 → (fixed: 0.3 up, turned
  // ½π about z) mid → j2 (0.1 along mid's x) → link2 → {weight (fixed, off
  // the path), tool_joint → tool}.
  const std::string body = link("base_link", 0.0) + link("pedestal", 5.0) +
                           "<joint name=\"bolted\" type=\"fixed\"><parent link=\"base_link\"/><child "
                           "link=\"pedestal\"/><origin xyz=\"0 0 0.1\"/></joint>\n" +
                           joint("j1", "revolute", "pedestal", "link1") + link("link1") +
                           "<joint name=\"turn\" type=\"fixed\"><parent link=\"link1\"/><child link=\"mid\"/>"
                           "<origin xyz=\"0 0 0.3\" rpy=\"0 0 1.5707963267948966\"/></joint>\n" +
                           link("mid", 0.0) +
                           "<joint name=\"j2\" type=\"revolute\"><parent link=\"mid\"/><child link=\"link2\"/>"
                           "<origin xyz=\"0.1 0 0\"/><axis xyz=\"0 0 2\"/>"
                           "<limit lower=\"-1\" upper=\"1\" effort=\"0\" velocity=\"3\"/></joint>\n" +
                           link("link2") +
                           "<joint name=\"weld\" type=\"fixed\"><parent link=\"link2\"/><child link=\"weight\"/>"
                           "<origin xyz=\"0.2 0 0\" rpy=\"0 0 1.5707963267948966\"/></joint>\n"
                           "<link name=\"weight\"><inertial><mass value=\"1\"/><inertia ixx=\"0.002\" ixy=\"0\" "
                           "ixz=\"0\" iyy=\"0.004\" iyz=\"0\" izz=\"0.006\"/></inertial></link>\n"
                           "<joint name=\"tool_joint\" type=\"fixed\"><parent link=\"link2\"/><child link=\"tool\"/>"
                           "<origin xyz=\"0 0 0.5\"/></joint>\n" +
                           link("tool", 0.0);
  const fs::path file = folder.write("folded.urdf", robot(body));

  SECTION("two links end the chain: the tool must be named") {
    CHECK_THAT(error_of(file),
               Contains(file.string()) && Contains("'weight'") && Contains("'tool'") && Contains("tool_link"));
  }

  UrdfArmOptions options;
  options.tool_link = "tool";
  const JointChain chain = read_urdf_arm(file, options);
  REQUIRE(chain.num_joints() == 2);
  const auto& j1 = chain.joints[0];
  const auto& j2 = chain.joints[1];
  // The pedestal's bolt composes into j1's origin: 0.1 + 0.3 up.
  CHECK((j1.origin_position_m - Vector3(0.0, 0.0, 0.4)).norm() < 1e-15);
  CHECK(j1.origin_rotation.isIdentity(1e-15));
  // mid's frame, 0.3 up and turned ½π about z, carries j2: its x is link1's y.
  CHECK((j2.origin_position_m - Vector3(0.0, 0.1, 0.3)).norm() < 1e-15);
  CHECK((j2.origin_rotation - Eigen::AngleAxisd(kPi / 2, Vector3::UnitZ()).toRotationMatrix()).norm() < 1e-15);
  // Non-unit axes are normalised; effort 0 reads as unlimited.
  CHECK(j2.axis == Vector3::UnitZ());
  CHECK(j2.effort_limit_nm == kInf);
  CHECK(j2.velocity_limit_radps == 3.0);
  // link2 (1 kg at (0, 0, 0.1)) with the weight (1 kg at (0.2, 0, 0), its
  // inertia diag(0.002, 0.004, 0.006) turned ½π about z): 2 kg at (0.1, 0,
  // 0.05), and by the parallel-axis theorem, worked by hand,
  //   diag(0.01, 0.01, 0.002) + diag(0.004, 0.002, 0.006)
  //   + Σ m (|d|² 1 − d dᵀ), d = ∓(0.1, 0, −0.05).
  CHECK(j2.link.mass_kg == 2.0);
  CHECK((j2.link.com_m - Vector3(0.1, 0.0, 0.05)).norm() < 1e-15);
  Matrix3 expected;
  expected << 0.019, 0.0, 0.01,  //
      0.0, 0.037, 0.0,           //
      0.01, 0.0, 0.028;
  CHECK((j2.link.inertia_com_kgm2 - expected).norm() < 1e-15);
  // The tool point in link2's frame; an offset is taken in the tool's frame.
  CHECK((chain.tool_point_m - Vector3(0.0, 0.0, 0.5)).norm() < 1e-15);
  options.tool_offset_m = Vector3(0.0, 0.0, 0.02);
  CHECK((read_urdf_arm(file, options).tool_point_m - Vector3(0.0, 0.0, 0.52)).norm() < 1e-15);
  options.tool_link = "weight";
  options.tool_offset_m = Vector3(0.1, 0.0, 0.0);  // the weight's x is link2's y
  CHECK((read_urdf_arm(file, options).tool_point_m - Vector3(0.2, 0.1, 0.0)).norm() < 1e-15);
}

TEST_CASE("a urdf's base link and tool link choose the chain", "[model][urdf]") {
  const TempFolder folder("gpmpc-urdf-arm");
  const fs::path file = folder.write("long.urdf", robot(serial_body(4)));
  UrdfArmOptions options;
  options.base_link = "link1";  // j1 and the links above link1 are not the arm's
  const JointChain chain = read_urdf_arm(file, options);
  REQUIRE(chain.num_joints() == 3);
  CHECK(chain.joints[0].name == "j2");
  CHECK(chain.joints[2].name == "j4");
  CHECK(chain.tool_link == "link4");
  // A tool link with moving joints below it leaves them out of the model.
  options.tool_link = "link3";
  CHECK_THAT(error_of(file, options), Contains(file.string()) && Contains("not a serial chain") &&
                                          Contains("joint 'j4'") && Contains("below the tool link"));
}

TEST_CASE("urdf files that are not serial chains of revolute joints are refused", "[model][urdf]") {
  const TempFolder folder("gpmpc-urdf-arm");

  SECTION("a prismatic joint") {
    std::string body = serial_body(2) + joint("slide", "prismatic", "link2", "link3") + link("link3");
    const fs::path file = folder.write("prismatic.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("joint 'slide' is prismatic") &&
                                   Contains("only revolute and continuous joints"));
  }
  SECTION("a floating joint") {
    std::string body = serial_body(2) + joint("loose", "floating", "link2", "link3") + link("link3");
    const fs::path file = folder.write("floating.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("joint 'loose' is floating"));
  }
  SECTION("a branch with a moving joint") {
    std::string body = serial_body(3) + joint("side", "revolute", "link1", "side_link") + link("side_link");
    const fs::path file = folder.write("branch.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("not a serial chain") && Contains("'link1'") &&
                                   Contains("'j2'") && Contains("'side'"));
    UrdfArmOptions options;
    options.tool_link = "link3";
    CHECK_THAT(error_of(file, options),
               Contains(file.string()) && Contains("not a serial chain") && Contains("joint 'side'"));
  }
  SECTION("a mimic joint") {
    std::string body = serial_body(2) +
                       joint("copy", "revolute", "link2", "link3", "<mimic joint=\"j2\" multiplier=\"1\"/>") +
                       link("link3");
    const fs::path file = folder.write("mimic.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("joint 'copy' mimics joint 'j2'"));
  }
  SECTION("too few joints") {
    const fs::path file = folder.write("one.urdf", robot(serial_body(1)));
    CHECK_THAT(error_of(file),
               Contains(file.string()) && Contains("has 1 revolute or continuous joints") && Contains("2 to 7"));
  }
  SECTION("too many joints") {
    const fs::path file = folder.write("eight.urdf", robot(serial_body(8)));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("has 8 revolute or continuous joints") &&
                                   Contains("'j8'") && Contains("2 to 7"));
  }
  SECTION("a moving link without mass") {
    std::string body = serial_body(2) + joint("j3", "revolute", "link2", "empty") + link("empty", 0.0);
    const fs::path file = folder.write("massless.urdf", robot(body));
    CHECK_THAT(error_of(file),
               Contains(file.string()) && Contains("link 'empty'") && Contains("joint 'j3'") && Contains("no mass"));
  }
  SECTION("a negative mass") {
    std::string body = serial_body(2) + joint("j3", "revolute", "link2", "heavy") + link("heavy", -1.0);
    const fs::path file = folder.write("negative.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("link 'heavy'") && Contains("negative mass"));
  }
  SECTION("a zero axis") {
    std::string body =
        serial_body(2) + joint("j3", "revolute", "link2", "link3", "<axis xyz=\"0 0 0\"/>") + link("link3");
    const fs::path file = folder.write("zero_axis.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("joint 'j3' has a zero axis"));
  }
  SECTION("a revolute joint without range") {
    std::string body = serial_body(2) +
                       "<joint name=\"stuck\" type=\"revolute\"><parent link=\"link2\"/><child link=\"link3\"/>"
                       "<axis xyz=\"0 1 0\"/><limit effort=\"1\" velocity=\"1\"/></joint>\n" +
                       link("link3");
    const fs::path file = folder.write("stuck.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("joint 'stuck'") && Contains("no range"));
  }
  SECTION("a negative effort limit") {
    std::string body = serial_body(2) +
                       "<joint name=\"weak\" type=\"continuous\"><parent link=\"link2\"/><child link=\"link3\"/>"
                       "<axis xyz=\"0 1 0\"/><limit effort=\"-5\" velocity=\"1\"/></joint>\n" +
                       link("link3");
    const fs::path file = folder.write("weak.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("joint 'weak'") && Contains("effort limit -5"));
  }
  SECTION("an inertia that no body has (core::validate)") {
    std::string body = serial_body(2) + joint("j3", "revolute", "link2", "odd") +
                       "<link name=\"odd\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" "
                       "iyy=\"0.01\" iyz=\"0\" izz=\"0.05\"/></inertial></link>\n";
    const fs::path file = folder.write("triangle.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("j3") && Contains("odd") && Contains("triangle"));
  }
  SECTION("a missing file") {
    const fs::path file = folder.write("absent.urdf", "").parent_path() / "no-such-arm.urdf";
    CHECK_THAT(error_of(file), Contains("MissingInputError") && Contains(file.string()) && Contains("no such file"));
  }
  SECTION("malformed XML") {
    const fs::path file = folder.write("broken.urdf", "<?xml version=\"1.0\"?>\n<robot name=\"x\"><link name=\"a\">");
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("not a valid URDF file"));
  }
  SECTION("a joint that names a link the file does not have") {
    std::string body = serial_body(2) + joint("j3", "revolute", "link2", "ghost");
    const fs::path file = folder.write("ghost.urdf", robot(body));
    CHECK_THAT(error_of(file), Contains(file.string()) && Contains("not a valid URDF file") && Contains("ghost"));
  }
  SECTION("an unknown tool link") {
    const fs::path file = folder.write("two.urdf", robot(serial_body(2)));
    UrdfArmOptions options;
    options.tool_link = "gripper";
    CHECK_THAT(error_of(file, options), Contains(file.string()) && Contains("no link 'gripper'"));
  }
  SECTION("an unknown base link") {
    const fs::path file = folder.write("two.urdf", robot(serial_body(2)));
    UrdfArmOptions options;
    options.base_link = "table";
    CHECK_THAT(error_of(file, options), Contains(file.string()) && Contains("no link 'table'"));
  }
  SECTION("a tool link above the base link") {
    const fs::path file = folder.write("three.urdf", robot(serial_body(3)));
    UrdfArmOptions options;
    options.base_link = "link2";
    options.tool_link = "link1";
    CHECK_THAT(error_of(file, options),
               Contains(file.string()) && Contains("'link1' is not below the base link 'link2'"));
  }
}
