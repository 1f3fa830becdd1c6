// gpmpc-fuzz-make-seeds OUT_DIR: writes the committed seed corpora of the
// fuzz targets into OUT_DIR/<target>/ (fuzz/corpus/ in the source tree):
// encoded sample messages and short plausible message sequences, the
// built-in configurations as TOML, a small synthetic demonstration CSV and
// small synthetic MAT files written with libmatio, short skills written as
// skill files (.gpskill) and skill requests. Nothing here comes from a
// dataset. The project's config/*.toml files are seeds too; fuzz.sh passes
// that folder to the config target as it is.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <matio.h>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/skill_command_t.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/daemon/skill_requests.hpp"
#include "gpmpc/lcm/protocol.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/skill_file.hpp"
#include "lcm/sample_messages.hpp"
#include "payload_frames.hpp"
#include "synthetic_demonstrations.hpp"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

void write_file(const fs::path& path, const void* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

template <typename Message>
Bytes encode(const Message& m) {
  Bytes bytes(static_cast<std::size_t>(m.getEncodedSize()));
  if (m.encode(bytes.data(), 0, static_cast<int>(bytes.size())) != static_cast<int>(bytes.size()))
    throw std::runtime_error("encode failed");
  return bytes;
}

template <typename Message>
void add(Bytes& frames, const Message& m) {
  const Bytes payload = encode(m);
  gpmpc::fuzz::append_frame(frames, payload.data(), payload.size());
}

void add_raw(Bytes& frames, const Bytes& payload) { gpmpc::fuzz::append_frame(frames, payload.data(), payload.size()); }

gpmpc::arm_state_t state_after(gpmpc::arm_state_t m, std::int64_t steps) {
  m.seq += steps;
  m.utime += steps * 10'000;  // the 100 Hz period
  return m;
}

void arm_state_seeds(const fs::path& dir) {
  const gpmpc::arm_state_t first = gpmpc::test::sample_arm_state();
  {
    Bytes f;
    add(f, first);
    write_file(dir / "single-state", f.data(), f.size());
  }
  {
    // In order, a byte-identical re-publish, then one state of each order
    // rejection, a watchdog rearm and a restarted sender.
    Bytes f;
    add(f, first);
    add(f, state_after(first, 1));
    add(f, state_after(first, 1));
    gpmpc::arm_state_t changed = state_after(first, 1);
    changed.q[0] += 0.01;
    add(f, changed);                   // duplicate seq
    add(f, first);                     // stale
    add(f, state_after(first, -500));  // replayed
    gpmpc::arm_state_t jumped = state_after(first, 2);
    jumped.utime += 5'000'000;
    add(f, jumped);  // time jump
    add_raw(f, {});  // rearm
    gpmpc::arm_state_t restarted = first;
    restarted.seq = 0;
    restarted.utime = 0;
    add(f, restarted);
    add(f, state_after(restarted, 1));
    write_file(dir / "session", f.data(), f.size());
  }
  {
    Bytes f;
    gpmpc::arm_state_t bad = first;
    bad.num_joints = 2;
    add(f, bad);
    bad = first;
    bad.qd[1] = std::numeric_limits<double>::quiet_NaN();
    add(f, bad);
    bad = first;
    bad.q[3] = 1e6;
    add(f, bad);
    Bytes truncated = encode(first);
    truncated.resize(truncated.size() / 2);
    add_raw(f, truncated);
    Bytes trailing = encode(first);
    trailing.push_back(0);
    add_raw(f, trailing);
    add(f, gpmpc::test::sample_arm_command());  // another type's fingerprint
    add(f, gpmpc::test::sample_skill_command());
    write_file(dir / "rejections", f.data(), f.size());
  }
}

// Commands for the planar arm (2 joints) answering the simulator's states
// 0, 1, 2, ... as a controller in lock-step would.
gpmpc::arm_command_t planar_command(std::int64_t state_seq) {
  gpmpc::arm_command_t m = gpmpc::test::sample_arm_command();
  m.num_joints = 2;
  m.seq = state_seq;
  m.state_seq = state_seq;
  m.state_utime = state_seq * 10'000;
  m.utime = m.state_utime + 800;
  m.session_id = gpmpc::fuzz::kControllerSession;
  m.state_session_id = gpmpc::fuzz::kArmSession;
  for (int j = 2; j < 8; ++j) m.tau[j] = 0.0;
  return m;
}

void arm_command_seeds(const fs::path& dir) {
  // Bit 0 of the mode byte: realtime; bit 1: the simulator has a bus key.
  for (const std::uint8_t mode : {std::uint8_t{0}, std::uint8_t{1}, std::uint8_t{2}, std::uint8_t{3}}) {
    Bytes f{mode};
    for (std::int64_t k = 0; k < 6; ++k) add(f, planar_command(k));
    add(f, planar_command(5));   // duplicate
    add(f, planar_command(1));   // stale
    add(f, planar_command(99));  // never published
    const std::string name = (mode & 1) == 0 ? "lockstep-run" : "realtime-run";
    write_file(dir / ((mode & 2) == 0 ? name : name + "-keyed"), f.data(), f.size());
  }
  Bytes f{0};
  add(f, gpmpc::test::sample_arm_command());  // 4 joints: wrong count
  gpmpc::arm_command_t bad = planar_command(0);
  bad.tau[1] = std::numeric_limits<double>::infinity();
  add(f, bad);
  Bytes truncated = encode(planar_command(0));
  truncated.resize(truncated.size() - 3);
  add_raw(f, truncated);
  add(f, gpmpc::test::sample_arm_state());  // another type's fingerprint
  add(f, gpmpc::test::sample_skill_command());
  gpmpc::arm_command_t old_run = planar_command(0);
  old_run.state_session_id = gpmpc::fuzz::kArmSession + 1;
  add(f, old_run);  // answers another arm session
  gpmpc::arm_command_t anonymous = planar_command(0);
  anonymous.session_id = 0;
  add(f, anonymous);  // no controller session: no lease
  add(f, planar_command(0));
  gpmpc::arm_command_t other = planar_command(1);
  other.session_id = gpmpc::fuzz::kControllerSession + 1;
  add(f, other);  // the lease is held
  gpmpc::arm_command_t release = planar_command(1);
  release.flags = gpmpc::arm_command_t::FLAG_RELEASE_LEASE;
  add(f, release);
  write_file(dir / "rejections", f.data(), f.size());
}

void config_seeds(const fs::path& dir) {
  for (const std::string& name : gpmpc::setup::builtin_config_names()) {
    const std::string text = gpmpc::setup::to_toml(gpmpc::setup::builtin_config(name));
    write_file(dir / ("builtin-" + name + ".toml"), text.data(), text.size());
  }
  // A skill learned from demonstrations: the fuzz target puts demo.csv (the
  // synthetic CSV) beside the text it parses.
  const std::string demonstrations =
      "config_version = 1\n[skill]\nbase = \"lasa-wam4\"\n[demonstrations]\nfile = \"demo.csv\"\n"
      "alignment = \"dtw\"\nlasa_run = \"constrained-vel100\"\n";
  write_file(dir / "demonstrations-file.toml", demonstrations.data(), demonstrations.size());
}

void csv_seeds(const fs::path& dir) {
  const std::string text = gpmpc::fuzz::synthetic_demonstrations_csv();
  write_file(dir / "two-demos.csv", text.data(), text.size());
}

// One MAT file shaped like a LASA shape file: `demos`, a 1×n cell of
// structs with `pos` (2×T) and `t` (1×T), values made up here.
void write_mat(const fs::path& path, mat_ft version, matio_compression compression, int demos, int samples) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, version);
  if (mat == nullptr) throw std::runtime_error("cannot create " + path.string());
  std::size_t cell_dims[2] = {1, static_cast<std::size_t>(demos)};
  matvar_t* cell = Mat_VarCreate("demos", MAT_C_CELL, MAT_T_CELL, 2, cell_dims, nullptr, 0);
  const char* fields[] = {"pos", "t"};
  for (int d = 0; d < demos; ++d) {
    std::size_t struct_dims[2] = {1, 1};
    matvar_t* demo = Mat_VarCreateStruct(nullptr, 2, struct_dims, fields, 2);
    std::vector<double> pos(2 * static_cast<std::size_t>(samples)), t(static_cast<std::size_t>(samples));
    for (int k = 0; k < samples; ++k) {
      t[k] = 0.05 * k;
      pos[2 * k] = -30.0 + 6.0 * k + d;
      pos[2 * k + 1] = 5.0 * std::cos(t[k]) + d;
    }
    std::size_t pos_dims[2] = {2, static_cast<std::size_t>(samples)};
    std::size_t t_dims[2] = {1, static_cast<std::size_t>(samples)};
    // MAT_F_DONT_COPY_DATA is not used: the variables own copies, freed with the struct.
    Mat_VarSetStructFieldByName(demo, "pos", 0,
                                Mat_VarCreate("pos", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, pos_dims, pos.data(), 0));
    Mat_VarSetStructFieldByName(demo, "t", 0, Mat_VarCreate("t", MAT_C_DOUBLE, MAT_T_DOUBLE, 2, t_dims, t.data(), 0));
    Mat_VarSetCell(cell, d, demo);
  }
  const int status = Mat_VarWrite(mat, cell, compression);
  Mat_VarFree(cell);
  Mat_Close(mat);
  if (status != 0) throw std::runtime_error("cannot write " + path.string());
}

void mat_seeds(const fs::path& dir) {
  write_mat(dir / "two-demos-v5.mat", MAT_FT_MAT5, MAT_COMPRESSION_NONE, 2, 5);
  write_mat(dir / "two-demos-v5-zlib.mat", MAT_FT_MAT5, MAT_COMPRESSION_ZLIB, 2, 5);
  write_mat(dir / "one-demo-v5.mat", MAT_FT_MAT5, MAT_COMPRESSION_NONE, 1, 3);
}

// Skill files: short skills, so that a seed stays small (a skill file holds
// its schedules, about 4 kB per output and control step with a horizon of
// 20). The skill-file target reads them as they are; the skill-payload
// target, which fixes the header for the payload, gets them too (fuzz.sh)
// and, in its own folder, the files cut after a section, whose parse then
// ends early at a small size.
// One control period of 0.01 s: a schedule grid of two steps.
constexpr double kSeedSkillDurationS = 0.01;

void write_skill(const fs::path& path, gpmpc::setup::SystemConfig config) {
  config.skill.duration_s = kSeedSkillDurationS;
  const std::unique_ptr<gpmpc::core::SkillController> controller = gpmpc::core::make_skill_controller(config.skill);
  gpmpc::setup::write_skill_file(path.string(), config, *controller, true);
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) throw std::runtime_error("cannot read " + path.string());
  return bytes;
}

// The file up to the end of its first `sections` sections (each a 4-byte
// tag, a u64 length and the body).
std::string through_section(const std::string& file, int sections) {
  std::size_t at = gpmpc::setup::kSkillFileHeaderBytes;
  for (int i = 0; i < sections; ++i) {
    if (file.size() < at + 12) throw std::runtime_error("a skill file ends inside its section headers");
    std::uint64_t length = 0;
    for (int b = 7; b >= 0; --b) length = (length << 8) | static_cast<unsigned char>(file[at + 4 + b]);
    at += 12 + static_cast<std::size_t>(length);
  }
  return file.substr(0, at);
}

void skill_file_seeds(const fs::path& dir, const fs::path& payload_dir) {
  const fs::path planar = dir / "planar-joint-short.gpskill";
  write_skill(planar, gpmpc::setup::builtin_config("planar-joint"));
  // An arm file's skill: the JointChain in the spec.
  write_skill(dir / "three-link-arm-short.gpskill",
              gpmpc::setup::load_config(std::string(GPMPC_OWN_ARM_DIR) + "/three-link-arm.toml"));
  const std::string bytes = read_file(planar);
  for (const auto& [sections, name] : {std::pair{2, "through-conf"}, std::pair{4, "through-spec"}}) {
    const std::string cut = through_section(bytes, sections);
    write_file(payload_dir / (std::string("planar-joint-") + name + ".gpskill"), cut.data(), cut.size());
  }
}

// Skill requests: a mode byte (bit 0: the service has the bus key; the
// target signs each payload itself), then payloads (payload_frames.hpp).
// The target's loader answers a path by its last character
// (fuzz_skill_request.cpp): '1'..'7' a failure, else a skill.
gpmpc::skill_command_t skill_request(std::int64_t id, std::int32_t action, const std::string& skill,
                                     const std::string& path) {
  gpmpc::skill_command_t m = gpmpc::test::sample_skill_command();
  m.seq = id;
  m.request_id = 1'700'000'000'000'000 + id;
  m.utime = m.request_id - 1000;
  m.action = action;
  m.skill = skill;
  m.path = path;
  return m;
}

// The encoded request with the length of its `skill` text (the int32 after
// the fingerprint, utime, seq, request_id and action) replaced.
Bytes with_skill_length(const gpmpc::skill_command_t& m, std::int32_t length) {
  Bytes bytes = encode(m);
  constexpr std::size_t at = 8 + 8 + 8 + 8 + 4;
  for (int i = 0; i < 4; ++i)
    bytes[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(length >> (8 * (3 - i)));
  return bytes;
}

void skill_request_seeds(const fs::path& dir) {
  using gpmpc::skill_command_t;
  for (const std::uint8_t mode : {std::uint8_t{0}, std::uint8_t{1}}) {
    const std::string suffix = mode == 0 ? "" : "-keyed";
    {
      // Loads, starts, selects, a stop, a reload of a loaded skill and of the
      // running one, and a replay.
      Bytes f{mode};
      add(f, gpmpc::test::sample_skill_command());
      add(f, skill_request(1, skill_command_t::ACTION_LOAD, "reach-left", "/skills/reach-left.gpskill"));
      add(f, skill_request(2, skill_command_t::ACTION_LOAD, "", "/skills/own-name.toml"));
      add(f, skill_request(3, skill_command_t::ACTION_START, "reach-left", ""));
      add(f, skill_request(4, skill_command_t::ACTION_SELECT, "fuzz-skill", ""));
      add(f, skill_request(5, skill_command_t::ACTION_LOAD, "reach-left", "/skills/reach-left-again.gpskill"));
      add(f, skill_request(6, skill_command_t::ACTION_LOAD, "fuzz-skill", "/skills/running.gpskill"));
      add(f, skill_request(7, skill_command_t::ACTION_SELECT, "unknown", ""));
      add(f, skill_request(8, skill_command_t::ACTION_STOP, "", ""));
      add(f, skill_request(9, skill_command_t::ACTION_START, "", ""));
      add(f, skill_request(9, skill_command_t::ACTION_STOP, "", ""));  // replayed
      add(f, skill_request(3, skill_command_t::ACTION_STOP, "", ""));  // replayed
      write_file(dir / ("session" + suffix), f.data(), f.size());
    }
    {
      // Each refusal of the service, each failure of a load, and a full table.
      Bytes f{mode};
      std::int64_t id = 1;
      for (char outcome = '1'; outcome <= '7'; ++outcome)
        add(f, skill_request(id++, skill_command_t::ACTION_LOAD, "", std::string("/skills/fails-") + outcome));
      add(f, skill_request(id++, 0, "", ""));
      add(f, skill_request(id++, 99, "", ""));
      add(f, skill_request(id++, skill_command_t::ACTION_LOAD, "", ""));
      add(f, skill_request(id++, skill_command_t::ACTION_SELECT, "", ""));
      add(f, skill_request(id++, skill_command_t::ACTION_START,
                           std::string(gpmpc::protocol::kMaxSkillNameBytes + 1, 's'), ""));
      add(f, skill_request(id++, skill_command_t::ACTION_LOAD, "long-path",
                           "/" + std::string(gpmpc::protocol::kMaxSkillPathBytes, 'p')));
      const Bytes whole = encode(skill_request(id++, skill_command_t::ACTION_STOP, "", ""));
      add_raw(f, Bytes(whole.begin(), whole.end() - 5));  // truncated
      Bytes trailing = whole;
      trailing.push_back(0);
      add_raw(f, trailing);
      // lcm-gen's decode throws on a string length of 0 or less (checked_decode refuses them first).
      add_raw(f, with_skill_length(skill_request(id++, skill_command_t::ACTION_STOP, "", ""), 0));
      add_raw(f, with_skill_length(skill_request(id++, skill_command_t::ACTION_STOP, "", ""), -1));
      add_raw(f, with_skill_length(skill_request(id++, skill_command_t::ACTION_STOP, "", ""),
                                   std::numeric_limits<std::int32_t>::min()));  // overflows lcm-gen's length - 1
      add(f, gpmpc::test::sample_arm_state());                                  // another type's fingerprint
      for (int k = 0; k < gpmpc::daemon::kMaxLoadedSkills + 1; ++k)
        add(f, skill_request(id++, skill_command_t::ACTION_LOAD, "skill-" + std::to_string(k), "/skills/s.gpskill"));
      write_file(dir / ("refusals" + suffix), f.data(), f.size());
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: gpmpc-fuzz-make-seeds OUT_DIR\n");
    return 2;
  }
  const fs::path out = argv[1];
  try {
    const auto folder = [&](const char* name) {
      fs::create_directories(out / name);
      return out / name;
    };
    arm_state_seeds(folder("arm-state"));
    arm_command_seeds(folder("arm-command"));
    config_seeds(folder("config"));
    csv_seeds(folder("demonstrations-csv"));
    mat_seeds(folder("demonstrations-mat"));
    skill_file_seeds(folder("skill-file"), folder("skill-payload"));
    skill_request_seeds(folder("skill-request"));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-fuzz-make-seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
