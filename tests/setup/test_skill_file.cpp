// Skill files (setup/skill_file.hpp): a skill loaded from its file runs
// bit-identically to the one trained in process, without its schedules
// being computed again; the spec comes back field by field; and every
// damaged, foreign or misplaced file is refused with its reason.
#include <catch2/catch.hpp>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"
#include "gpmpc/setup/skill_file.hpp"
#include "support/skip.hpp"
#include "support/temp_folder.hpp"

namespace core = gpmpc::core;
namespace setup = gpmpc::setup;
namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

const std::string kConfigDir = GPMPC_CONFIG_DIR;
const std::string kThreeLinkArmConfig = std::string(GPMPC_OWN_ARM_DIR) + "/three-link-arm.toml";

std::uint64_t bits(double value) {
  std::uint64_t b;
  std::memcpy(&b, &value, sizeof b);
  return b;
}

std::vector<std::uint64_t> bits(const std::vector<double>& values) {
  std::vector<std::uint64_t> out;
  for (double v : values) out.push_back(bits(v));
  return out;
}

template <typename Derived>
std::vector<std::uint64_t> bits(const Eigen::MatrixBase<Derived>& m) {
  std::vector<std::uint64_t> out;
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    for (Eigen::Index r = 0; r < m.rows(); ++r) out.push_back(bits(m(r, c)));
  return out;
}

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// The payload's checksum written into the header again, after a test
// changed the payload on purpose.
void reseal(std::string& bytes) {
  const std::uint64_t checksum =
      XXH3_64bits(bytes.data() + setup::kSkillFileHeaderBytes, bytes.size() - setup::kSkillFileHeaderBytes);
  for (int i = 0; i < 8; ++i) bytes[24 + static_cast<std::size_t>(i)] = static_cast<char>(checksum >> (8 * i));
}

void check_same(const core::LinkInertial& a, const core::LinkInertial& b) {
  CHECK(bits(a.mass_kg) == bits(b.mass_kg));
  CHECK(bits(a.com_m) == bits(b.com_m));
  CHECK(bits(a.inertia_com_kgm2) == bits(b.inertia_com_kgm2));
}

// Every field of the spec, doubles by their bits.
void check_same(const core::SkillSpec& a, const core::SkillSpec& b) {
  CHECK(a.name == b.name);
  CHECK(a.model.kind == b.model.kind);
  const core::PlanarTwoLinkParameters &pa = a.model.planar, &pb = b.model.planar;
  CHECK(bits({pa.link1_length_m, pa.link2_length_m, pa.link1_mass_kg, pa.link2_mass_kg, pa.link1_com_m, pa.link2_com_m,
              pa.link1_inertia_kgm2, pa.link2_inertia_kgm2, pa.gravity_mps2}) ==
        bits({pb.link1_length_m, pb.link2_length_m, pb.link1_mass_kg, pb.link2_mass_kg, pb.link1_com_m, pb.link2_com_m,
              pb.link1_inertia_kgm2, pb.link2_inertia_kgm2, pb.gravity_mps2}));
  const auto &wa = a.model.wam4, &wb = b.model.wam4;
  for (std::size_t j = 0; j < wa.dh.size(); ++j) {
    CHECK(bits({wa.dh[j].a_m, wa.dh[j].alpha_rad, wa.dh[j].d_m, wa.dh[j].theta_offset_rad}) ==
          bits({wb.dh[j].a_m, wb.dh[j].alpha_rad, wb.dh[j].d_m, wb.dh[j].theta_offset_rad}));
    check_same(wa.links[j], wb.links[j]);
  }
  CHECK(bits(wa.rotor_inertia_kgm2) == bits(wb.rotor_inertia_kgm2));
  CHECK(bits(wa.tool_point_m) == bits(wb.tool_point_m));
  CHECK(bits(wa.base_rotation) == bits(wb.base_rotation));
  CHECK(bits(wa.base_position_m) == bits(wb.base_position_m));
  CHECK(bits(wa.gravity_mps2) == bits(wb.gravity_mps2));
  const core::JointChain &ca = a.model.chain, &cb = b.model.chain;
  CHECK(ca.name == cb.name);
  CHECK(ca.source == cb.source);
  REQUIRE(ca.joints.size() == cb.joints.size());
  for (std::size_t j = 0; j < ca.joints.size(); ++j) {
    const core::ChainJoint &ja = ca.joints[j], &jb = cb.joints[j];
    CHECK(ja.name == jb.name);
    CHECK(ja.link_name == jb.link_name);
    CHECK(bits(ja.origin_rotation) == bits(jb.origin_rotation));
    CHECK(bits(ja.origin_position_m) == bits(jb.origin_position_m));
    CHECK(bits(ja.axis) == bits(jb.axis));
    check_same(ja.link, jb.link);
    CHECK(bits({ja.rotor_inertia_kgm2, ja.position_min_rad, ja.position_max_rad, ja.effort_limit_nm,
                ja.velocity_limit_radps}) == bits({jb.rotor_inertia_kgm2, jb.position_min_rad, jb.position_max_rad,
                                                   jb.effort_limit_nm, jb.velocity_limit_radps}));
    CHECK(ja.continuous == jb.continuous);
  }
  CHECK(bits(ca.base_rotation) == bits(cb.base_rotation));
  CHECK(bits(ca.base_position_m) == bits(cb.base_position_m));
  CHECK(bits(ca.tool_point_m) == bits(cb.tool_point_m));
  CHECK(ca.tool_link == cb.tool_link);
  CHECK(bits(ca.gravity_mps2) == bits(cb.gravity_mps2));
  CHECK(a.space == b.space);
  CHECK(a.task_rows == b.task_rows);
  REQUIRE(a.outputs.size() == b.outputs.size());
  for (std::size_t i = 0; i < a.outputs.size(); ++i) {
    const core::OutputSpec &oa = a.outputs[i], &ob = b.outputs[i];
    CHECK(oa.name == ob.name);
    CHECK(bits(oa.training.times_s) == bits(ob.training.times_s));
    CHECK(bits(oa.training.targets) == bits(ob.training.targets));
    CHECK(bits(oa.training.noise_variances) == bits(ob.training.noise_variances));
    CHECK(bits({oa.gp.sigma_f, oa.gp.length_scale_s, oa.gp.prior_mean}) ==
          bits({ob.gp.sigma_f, ob.gp.length_scale_s, ob.gp.prior_mean}));
    CHECK(oa.gp.extrapolation == ob.gp.extrapolation);
    CHECK(oa.wrap_angle == ob.wrap_angle);
    CHECK(bits(oa.min) == bits(ob.min));
    CHECK(bits(oa.max) == bits(ob.max));
  }
  CHECK(a.horizon == b.horizon);
  CHECK(bits({a.period_s, a.duration_s, a.position_weight, a.velocity_weight, a.joint_velocity_damping,
              a.acceleration_regularisation, a.velocity_weight_outside_limits, a.slack_linear_weight,
              a.slack_quadratic_weight, a.disturbance_gain}) ==
        bits({b.period_s, b.duration_s, b.position_weight, b.velocity_weight, b.joint_velocity_damping,
              b.acceleration_regularisation, b.velocity_weight_outside_limits, b.slack_linear_weight,
              b.slack_quadratic_weight, b.disturbance_gain}));
  CHECK(a.covariance == b.covariance);
  CHECK(bits(a.torque_weight) == bits(b.torque_weight));
  CHECK(bits(a.torque_min_nm) == bits(b.torque_min_nm));
  CHECK(bits(a.torque_max_nm) == bits(b.torque_max_nm));
  CHECK(bits(a.joint_min_rad) == bits(b.joint_min_rad));
  CHECK(bits(a.joint_max_rad) == bits(b.joint_max_rad));
  CHECK(a.disturbance_observer == b.disturbance_observer);
  CHECK(a.qp.max_iterations == b.qp.max_iterations);
  CHECK(bits({a.qp.time_budget_s, a.qp.primal_tolerance, a.qp.dual_tolerance, a.qp.dependency_tolerance,
              a.qp.stale_warm_start_fraction}) == bits({b.qp.time_budget_s, b.qp.primal_tolerance, b.qp.dual_tolerance,
                                                        b.qp.dependency_tolerance, b.qp.stale_warm_start_fraction}));
  CHECK(a.qp.compute_kkt_residuals == b.qp.compute_kkt_residuals);
  CHECK(a.qp.full_violation_scan == b.qp.full_violation_scan);
  CHECK(a.qp.stale_warm_start_min_drops == b.qp.stale_warm_start_min_drops);
  CHECK(bits(a.q0_rad) == bits(b.q0_rad));
  CHECK(bits(a.qd0_radps) == bits(b.qd0_radps));
}

// Steps both controllers through the same states, warmed up as the daemon
// warms its controller: from the start state, each next state the trained
// controller's one-step prediction, nudged every 37 steps so that the QP
// meets more than one situation. Every torque and status must agree
// exactly. Returns the steps compared.
int check_bit_identical(core::SkillController& trained, core::SkillController& loaded, int steps) {
  const int nq = trained.num_joints();
  REQUIRE(loaded.num_joints() == nq);
  trained.warm_up();
  loaded.warm_up();
  const core::SkillSpec& spec = trained.spec();
  Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(spec.q0_rad.data(), nq);
  Eigen::VectorXd qd = Eigen::VectorXd::Zero(nq);
  for (std::size_t j = 0; j < spec.qd0_radps.size(); ++j) qd(static_cast<Eigen::Index>(j)) = spec.qd0_radps[j];
  int compared = 0;
  for (int k = 0; k < steps; ++k) {
    const double t = k * spec.period_s;
    const core::SkillStepOutput& a = trained.step(t, q, qd);
    const core::SkillStepOutput& b = loaded.step(t, q, qd);
    INFO("step " << k);
    REQUIRE(bits(Eigen::VectorXd(a.torque_nm)) == bits(Eigen::VectorXd(b.torque_nm)));
    REQUIRE(a.step == b.step);
    REQUIRE(a.torque_clipped == b.torque_clipped);
    REQUIRE(a.qp_status == b.qp_status);
    REQUIRE(a.qp_iterations == b.qp_iterations);
    REQUIRE(a.active_set_size == b.active_set_size);
    REQUIRE(a.relaxed == b.relaxed);
    REQUIRE(bits(a.max_slack) == bits(b.max_slack));
    REQUIRE(a.fallback == b.fallback);
    REQUIRE(a.velocity_weight_raised == b.velocity_weight_raised);
    REQUIRE(bits(Eigen::MatrixXd(a.predicted_q)) == bits(Eigen::MatrixXd(b.predicted_q)));
    REQUIRE(bits(Eigen::VectorXd(a.disturbance)) == bits(Eigen::VectorXd(b.disturbance)));
    q = a.predicted_q.row(0).transpose();
    qd = a.predicted_qd.row(0).transpose();
    if (k % 37 == 36) q.array() += 0.02;
    ++compared;
  }
  return compared;
}

// Trains the configuration's skill, writes it, loads it back and checks
// that the load computed no schedule and runs as the trained one does.
void check_round_trip(const setup::SystemConfig& config, const std::string& file_name, int steps) {
  const gpmpc::test::TempFolder folder("gpmpc-skill-file");
  const std::unique_ptr<core::SkillController> trained =
      core::make_skill_controller(config.skill, config.run.hold_damping_nms);
  const fs::path file = folder.path() / file_name;
  const setup::SkillFileWritten written = setup::write_skill_file(file.string(), config, *trained);
  CHECK(written.file_bytes == fs::file_size(file));

  const std::uint64_t computed_before = core::HorizonScheduleData::precomputed_count();
  setup::SkillFile skill = setup::read_skill_file(file.string());
  CHECK(skill.name == config.skill.name);
  CHECK(skill.arm == setup::arm_identity(config.skill.model));
  CHECK(skill.header.format_version == setup::kSkillFileFormatVersion);
  CHECK(skill.header.checksum == written.checksum);
  CHECK(skill.config_toml == setup::to_toml(config));
  CHECK(bits(skill.hold_damping_nms) == bits(config.run.hold_damping_nms));
  check_same(skill.spec, config.skill);
  REQUIRE(skill.schedules.size() == config.skill.outputs.size());
  for (int i = 0; i < trained->num_outputs(); ++i)
    for (int a = 0; a < core::kScheduleArrayCount; ++a) {
      const auto which = static_cast<core::ScheduleArray>(a);
      CHECK(bits(skill.schedules[static_cast<std::size_t>(i)].array(which)) == bits(trained->schedule(i).array(which)));
    }
  setup::check_arm(skill, config.skill.model);
  const std::unique_ptr<core::SkillController> loaded = setup::make_skill_controller(std::move(skill));
  CHECK(core::HorizonScheduleData::precomputed_count() == computed_before);
  CHECK(check_bit_identical(*trained, *loaded, steps) == steps);
}

// A skill with every field of its spec away from its default (and the
// arms it does not use filled in too), so that a field the file forgot
// shows.
setup::SystemConfig unusual_planar_config() {
  setup::SystemConfig config = setup::load_config(kConfigDir + "/planar-joint.toml");
  core::SkillSpec& s = config.skill;
  s.name = "every field";
  s.model.planar.link1_mass_kg *= 1.0 + 1e-15;
  s.model.wam4.dh[1].d_m = 0.123456789;
  s.model.wam4.links[2].com_m.y() = -0.0321;
  s.model.wam4.rotor_inertia_kgm2(3) = 0.0107;
  s.model.wam4.base_position_m.x() = 0.5;
  core::PlanarTwoLinkParameters chain_parameters;
  chain_parameters.link2_length_m = 0.45;
  s.model.chain = core::planar_two_link_chain(chain_parameters);
  s.model.chain.name = "a chain it does not use";
  s.model.chain.joints[1].effort_limit_nm = 12.5;
  s.model.chain.joints[1].continuous = true;
  s.model.chain.joints[0].position_min_rad = -2.5;
  s.model.chain.tool_link = "tip";
  s.task_rows = {1, 2};
  s.outputs[0].wrap_angle = true;
  s.outputs[1].gp.extrapolation = core::GpExtrapolation::kRevertToPrior;
  s.outputs[1].gp.prior_mean = 0.1;
  s.outputs[0].min = -7.0;
  s.outputs[0].max = 7.5;
  s.position_weight = 1.25;
  s.velocity_weight = 0.75;
  s.joint_velocity_damping = 0.01;
  s.acceleration_regularisation = 1e-7;
  s.joint_min_rad = {-3.0, -3.1};
  s.joint_max_rad = {3.0, 3.1};
  s.velocity_weight_outside_limits = 2.0;
  s.slack_linear_weight = 5e3;
  s.slack_quadratic_weight = 50.0;
  s.disturbance_observer = true;
  s.disturbance_gain = 0.3;
  s.qp.max_iterations = 4000;
  s.qp.time_budget_s = 0.5;
  s.qp.primal_tolerance = 2e-10;
  s.qp.dual_tolerance = 3e-10;
  s.qp.dependency_tolerance = 4e-10;
  s.qp.compute_kkt_residuals = false;
  s.qp.full_violation_scan = true;
  s.qp.stale_warm_start_fraction = 0.3;
  s.qp.stale_warm_start_min_drops = 5;
  s.qd0_radps = {0.01, -0.02};
  config.run.hold_damping_nms = 2.5;
  return config;
}

// A small planar skill, quick to train, for the refusals.
struct WrittenSkill {
  gpmpc::test::TempFolder folder{"gpmpc-skill-refusals"};
  setup::SystemConfig config;
  fs::path file;
  std::string bytes;
  WrittenSkill() : config(setup::load_config(kConfigDir + "/planar-joint.toml")) {
    config.skill.duration_s = 1.0;
    const std::unique_ptr<core::SkillController> controller = core::make_skill_controller(config.skill);
    file = folder.path() / "small.gpskill";
    setup::write_skill_file(file.string(), config, *controller);
    bytes = read_bytes(file);
  }
  // A copy of the file with other bytes, as `name`.
  std::string variant(const std::string& name, const std::string& content) const {
    const fs::path path = folder.path() / name;
    write_bytes(path, content);
    return path.string();
  }
};

}  // namespace

TEST_CASE("a planar-joint skill loaded from its file runs bit-identically to the one trained in process", "[skill]") {
  check_round_trip(setup::load_config(kConfigDir + "/planar-joint.toml"), "planar-joint.gpskill", 400);
}

TEST_CASE("every field of the spec comes back from the file, also of the arms it does not use", "[skill]") {
  check_round_trip(unusual_planar_config(), "every-field.gpskill", 200);
}

TEST_CASE("an arm file's skill keeps its joint chain and runs bit-identically", "[skill]") {
  const setup::SystemConfig config = setup::load_config(kThreeLinkArmConfig);
  REQUIRE(config.skill.model.kind == core::ArmKind::kChain);
  check_round_trip(config, "three-link-arm.gpskill", 300);
}

TEST_CASE("the LASA GShape skill of the WAM loaded from its file runs bit-identically", "[skill][lasa]") {
  const fs::path mat = setup::default_lasa_directory() / "GShape.mat";
  if (!fs::exists(mat)) {
    gpmpc::test::skip_test("the LASA dataset is not at " + mat.string());
    return;
  }
  const setup::SystemConfig config = setup::load_config(kConfigDir + "/lasa-gshape.toml");
  check_round_trip(config, "lasa-gshape.gpskill", 300);
  const gpmpc::test::TempFolder folder("gpmpc-skill-lasa");
  const std::unique_ptr<core::SkillController> trained = core::make_skill_controller(config.skill);
  const fs::path file = folder.path() / "gshape.gpskill";
  setup::write_skill_file(file.string(), config, *trained);
  const setup::SkillFile skill = setup::read_skill_file(file.string());
  CHECK(skill.summary.from_demonstrations);
  CHECK(skill.summary.demonstration_count == 7);
  CHECK(skill.summary.alignment == "normalised");
  REQUIRE(skill.summary.outputs.size() == 3);
  CHECK(skill.summary.outputs[0].samples == config.skill.outputs[0].training.times_s.size());
}

TEST_CASE("a skill file names the skill, the arm and its training data", "[skill]") {
  const WrittenSkill w;
  const setup::SkillFile skill = setup::read_skill_file(w.file.string());
  CHECK(skill.name == "planar-joint");
  CHECK(skill.arm == "planar2, 2 joints");
  CHECK(skill.config_source == w.config.source);
  CHECK_THAT(skill.config_toml, Contains("base = \"planar-joint\""));
  CHECK_FALSE(skill.summary.from_demonstrations);
  REQUIRE(skill.summary.outputs.size() == 2);
  CHECK(skill.summary.outputs[0].name == "q1");
  CHECK(skill.summary.outputs[0].samples == w.config.skill.outputs[0].training.times_s.size());
  CHECK(skill.summary.outputs[0].sigma_f == w.config.skill.outputs[0].gp.sigma_f);
  CHECK(skill.summary.outputs[0].noise_std_min > 0.0);
  CHECK(skill.summary.outputs[0].noise_std_min <= skill.summary.outputs[0].noise_std_max);
}

TEST_CASE("a damaged, foreign or misplaced skill file is refused with its reason", "[skill]") {
  const WrittenSkill w;
  const auto refused = [&](const std::string& path, const std::string& reason) {
    CAPTURE(path, reason);
    CHECK_THROWS_AS(setup::read_skill_file(path), setup::SkillFileError);
    CHECK_THROWS_WITH(setup::read_skill_file(path), Contains(path) && Contains(reason));
  };
  REQUIRE_NOTHROW(setup::read_skill_file(w.file.string()));

  SECTION("one flipped payload byte fails the checksum") {
    for (const std::size_t at : {setup::kSkillFileHeaderBytes, w.bytes.size() / 2, w.bytes.size() - 1}) {
      std::string damaged = w.bytes;
      damaged[at] = static_cast<char>(damaged[at] ^ 0x01);
      refused(w.variant("flipped.gpskill", damaged), "checksum mismatch");
    }
  }
  SECTION("a file cut short anywhere is truncated") {
    for (const std::size_t size : {std::size_t{4}, std::size_t{8}, std::size_t{20}, setup::kSkillFileHeaderBytes,
                                   std::size_t{100}, w.bytes.size() / 2, w.bytes.size() - 1}) {
      CAPTURE(size);
      refused(w.variant("cut.gpskill", w.bytes.substr(0, size)), "truncated");
    }
  }
  SECTION("bytes after the payload") { refused(w.variant("long.gpskill", w.bytes + "x"), "after the"); }
  SECTION("another format version, newer or older") {
    std::string newer = w.bytes;
    newer[8] = static_cast<char>(setup::kSkillFileFormatVersion + 1);
    refused(w.variant("newer.gpskill", newer), "newer than the version");
    std::string older = w.bytes;
    older[8] = 0;
    refused(w.variant("older.gpskill", older), "older than the version");
  }
  SECTION("not a skill file") {
    refused(w.variant("config.gpskill", read_bytes(kConfigDir + "/planar-joint.toml")), "is not a skill file");
    refused(w.variant("two.gpskill", "GX"), "is not a skill file");
  }
  SECTION("an empty file") { refused(w.variant("empty.gpskill", ""), "is empty"); }
  SECTION("a directory, a device and a missing file") {
    refused(w.folder.path().string(), "is a directory");
    refused("/dev/null", "not a regular file");
    refused((w.folder.path() / "absent.gpskill").string(), "cannot open");
  }
  SECTION("a file larger than the limit, read no further than its size") {
    const std::string path = w.variant("huge.gpskill", w.bytes);
    REQUIRE(::truncate(path.c_str(), static_cast<off_t>(setup::kMaxSkillFileBytes + 1)) == 0);
    refused(path, "a skill file may have");
  }
  SECTION("a payload with the right checksum that does not parse") {
    std::string damaged = w.bytes;
    damaged[setup::kSkillFileHeaderBytes] = 'X';  // the first section's tag
    reseal(damaged);
    refused(w.variant("tag.gpskill", damaged), "does not parse (NAME): expected section NAME");
  }
  SECTION("a payload that parses but fails validation: a schedule value that is not finite") {
    std::string damaged = w.bytes;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::memcpy(&damaged[damaged.size() - sizeof nan], &nan, sizeof nan);  // the last precision value
    reseal(damaged);
    refused(w.variant("nan.gpskill", damaged), "fails validation");
    CHECK_THROWS_WITH(setup::read_skill_file(w.folder.path() / "nan.gpskill"), Contains("is not finite"));
  }
}

// The peak resident memory of this process so far, bytes.
std::int64_t peak_rss_bytes() {
  struct rusage usage {};
  ::getrusage(RUSAGE_SELF, &usage);
  return static_cast<std::int64_t>(usage.ru_maxrss) * 1024;
}

TEST_CASE("a list count in a skill file does not size memory before its elements are read", "[skill]") {
  // An arm file's skill, whose spec holds a joint list; then the count of
  // that list raised to what 16 MiB of zeros after it could hold at the 8
  // bytes per element the reader checks (2 Mi joints, 672 MiB as
  // ChainJoints), the SPEC section grown by those bytes and resealed.
  gpmpc::test::TempFolder folder{"gpmpc-skill-counts"};
  setup::SystemConfig config = setup::load_config(kThreeLinkArmConfig);
  config.skill.duration_s = 0.01;
  const fs::path file = folder.path() / "three-link-arm.gpskill";
  setup::write_skill_file(file.string(), config, *core::make_skill_controller(config.skill));
  std::string bytes = read_bytes(file);
  const auto u64_at = [&](std::size_t at) {
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
    return v;
  };
  const auto put_u64 = [&](std::size_t at, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) bytes[at + static_cast<std::size_t>(i)] = static_cast<char>(v >> (8 * i));
  };
  const std::size_t spec = bytes.find("SPEC", setup::kSkillFileHeaderBytes);
  REQUIRE(spec != std::string::npos);
  // The chain's name, its source (a text each), then the joint count.
  const std::string& robot = config.skill.model.chain.name;
  const std::size_t name = bytes.find(robot, spec);
  REQUIRE(name != std::string::npos);
  const std::size_t source = name + robot.size();
  const std::size_t count = source + 8 + static_cast<std::size_t>(u64_at(source));
  REQUIRE(u64_at(count) == config.skill.model.chain.joints.size());
  const std::size_t padding = std::size_t{16} << 20;
  put_u64(count, padding / 8);
  bytes.insert(count + 8, padding, '\0');
  put_u64(spec + 4, u64_at(spec + 4) + padding);
  put_u64(16, bytes.size() - setup::kSkillFileHeaderBytes);
  reseal(bytes);
  const fs::path claimed = folder.path() / "claimed.gpskill";
  write_bytes(claimed, bytes);
  bytes.clear();
  bytes.shrink_to_fit();

  const std::int64_t before = peak_rss_bytes();
  CHECK_THROWS_WITH(setup::read_skill_file(claimed.string()), Contains("does not parse (SPEC)"));
  // The file's bytes and the joints the zeros hold (about 60 000), not
  // 2 Mi joints allocated from the count.
  CHECK(peak_rss_bytes() - before < (std::int64_t{192} << 20));
}

TEST_CASE("a skill is for its own arm only", "[skill]") {
  const WrittenSkill w;
  const setup::SkillFile skill = setup::read_skill_file(w.file.string());
  CHECK_NOTHROW(setup::check_arm(skill, w.config.skill.model));
  core::ArmModel reparametrised = w.config.skill.model;
  reparametrised.planar.link1_mass_kg = 4.0;  // the same arm, identified again
  CHECK_NOTHROW(setup::check_arm(skill, reparametrised));
  const setup::SystemConfig other = setup::load_config(kThreeLinkArmConfig);
  CHECK_THROWS_AS(setup::check_arm(skill, other.skill.model), setup::WrongArmError);
  CHECK_THROWS_WITH(setup::check_arm(skill, other.skill.model),
                    Contains("'planar2, 2 joints'") && Contains(setup::arm_identity(other.skill.model)));
  core::ArmModel renamed = other.skill.model;
  renamed.chain.joints[0].name = "shoulder";
  CHECK(setup::arm_identity(renamed) != setup::arm_identity(other.skill.model));
}

TEST_CASE("a skill file is written whole or not at all, and never over a file unasked", "[skill]") {
  const WrittenSkill w;
  const std::unique_ptr<core::SkillController> controller = core::make_skill_controller(w.config.skill);
  SECTION("an existing file stays as it was") {
    const std::string before = read_bytes(w.file);
    w.variant("other.gpskill", "keep me");
    const fs::path other = w.folder.path() / "other.gpskill";
    CHECK_THROWS_WITH(setup::write_skill_file(other.string(), w.config, *controller), Contains("exists already"));
    CHECK(read_bytes(other) == "keep me");
    CHECK(read_bytes(w.file) == before);
    setup::write_skill_file(other.string(), w.config, *controller, true);
    CHECK(read_bytes(other) == before);
  }
  SECTION("no temporary file is left behind") {
    setup::write_skill_file((w.folder.path() / "second.gpskill").string(), w.config, *controller);
    CHECK_THROWS(setup::write_skill_file((w.folder.path() / "second.gpskill").string(), w.config, *controller));
    CHECK_THROWS(
        setup::write_skill_file((w.folder.path() / "no-folder" / "x.gpskill").string(), w.config, *controller));
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(w.folder.path())) names.push_back(entry.path().filename());
    std::sort(names.begin(), names.end());
    CHECK(names == std::vector<std::string>{"second.gpskill", "small.gpskill"});
  }
  SECTION("a controller made from another skill is refused") {
    setup::SystemConfig other = w.config;
    other.skill.position_weight = 2.0;
    CHECK_THROWS_WITH(setup::write_skill_file((w.folder.path() / "mixed.gpskill").string(), other, *controller),
                      Contains("was not made from this configuration's skill"));
  }
}

TEST_CASE("restored schedules must belong to the skill", "[skill]") {
  const WrittenSkill w;
  setup::SkillFile skill = setup::read_skill_file(w.file.string());
  core::SkillSpec longer = skill.spec;
  longer.duration_s = 2.0;
  CHECK_THROWS_WITH(core::make_skill_controller(longer, 1.0, std::move(skill.schedules)),
                    Contains("the schedule of output 0 covers"));
  CHECK_THROWS_WITH(core::make_skill_controller(skill.spec, 1.0, {}), Contains("0 schedules restored for 2 outputs"));
}

TEST_CASE("the comparison sees a schedule that differs by a nanoradian", "[skill]") {
  // What makes "bit-identical" above mean something: restored schedules
  // whose position means moved by 1e-9 rad give other torques.
  setup::SystemConfig config = setup::load_config(kConfigDir + "/planar-joint.toml");
  config.skill.duration_s = 1.0;
  const std::unique_ptr<core::SkillController> trained = core::make_skill_controller(config.skill);
  std::vector<core::HorizonScheduleData> moved;
  for (int i = 0; i < trained->num_outputs(); ++i) {
    const core::HorizonScheduleData& s = trained->schedule(i);
    core::HorizonScheduleParts parts;
    parts.grid = s.grid();
    parts.horizon = s.horizon();
    parts.options = s.options();
    parts.conditioning = s.conditioning();
    for (int a = 0; a < core::kScheduleArrayCount; ++a) parts.arrays[a] = s.array(static_cast<core::ScheduleArray>(a));
    for (double& mean : parts.arrays[static_cast<int>(core::ScheduleArray::kPositionMean)]) mean += 1e-9;
    moved.push_back(core::HorizonScheduleData::restore(std::move(parts)));
  }
  const std::unique_ptr<core::SkillController> restored =
      core::make_skill_controller(config.skill, core::kDefaultHoldDampingNms, std::move(moved));
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(config.skill.q0_rad.data(), 2);
  const Eigen::VectorXd qd = Eigen::VectorXd::Zero(2);
  int differing = 0;
  for (int k = 0; k < 20; ++k) {
    const Eigen::VectorXd a = trained->step(k * 0.01, q, qd).torque_nm;
    const Eigen::VectorXd b = restored->step(k * 0.01, q, qd).torque_nm;
    if (bits(a) != bits(b)) ++differing;
  }
  CHECK(differing > 0);
}

TEST_CASE("a restored schedule's precisions must have a positive diagonal", "[skill]") {
  setup::SystemConfig config = setup::load_config(kConfigDir + "/planar-joint.toml");
  config.skill.duration_s = 0.1;
  const std::unique_ptr<core::SkillController> trained = core::make_skill_controller(config.skill);
  const core::HorizonScheduleData& s = trained->schedule(0);
  for (const core::ScheduleArray which :
       {core::ScheduleArray::kPositionPrecision, core::ScheduleArray::kVelocityPrecision}) {
    core::HorizonScheduleParts parts;
    parts.grid = s.grid();
    parts.horizon = s.horizon();
    parts.options = s.options();
    parts.conditioning = s.conditioning();
    for (int a = 0; a < core::kScheduleArrayCount; ++a) parts.arrays[a] = s.array(static_cast<core::ScheduleArray>(a));
    // Step 3's diagonal entry 2, negated: an indefinite Hessian for the QP.
    const std::size_t n = static_cast<std::size_t>(s.horizon());
    double& entry = parts.arrays[static_cast<int>(which)][3 * n * n + 2 * n + 2];
    REQUIRE(entry > 0.0);
    entry = -entry;
    CHECK_THROWS_WITH(core::HorizonScheduleData::restore(std::move(parts)),
                      Contains("diagonal entry 2 of step 3 is not positive"));
  }
}
