// gpmpc-fuzz-make-seeds OUT_DIR: writes the committed seed corpora of the
// fuzz targets into OUT_DIR/<target>/ (fuzz/corpus/ in the source tree):
// encoded sample messages and short plausible message sequences, the
// built-in configurations as TOML, a small synthetic demonstration CSV and
// small synthetic MAT files written with libmatio. Nothing here comes from
// a dataset. The project's config/*.toml files are seeds too; fuzz.sh passes
// that folder to the config target as it is.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <matio.h>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>

#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-fuzz-make-seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
