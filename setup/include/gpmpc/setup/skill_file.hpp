// Trained skills saved to files (".gpskill"): the skill as the controller
// runs it (the complete core::SkillSpec) with its precomputed GP horizon
// schedules, so that a process starts from the file without training (the
// schedules are what training spends its time on). docs/skill-files.md
// describes the layout, the versioning rule and the checks.
//
// A file holds, behind a fixed header (magic, format version, payload
// size, XXH3-64 checksum of the payload): the skill's name, the identity of
// the arm it is for, the effective configuration as TOML text
// (setup::to_toml), a summary of its training data, the SkillSpec (every
// double as its IEEE-754 bits, so that it round-trips exactly) and one
// schedule per output. A controller built from a file runs bit-identically
// to the one trained in process from the same configuration.
//
// The same arm. A skill is for "the same arm" when arm_identity() of its
// model and of the expected model are equal: the same kind (planar2, wam4,
// arm file), the same joint count and, for an arm file, the same robot
// name and the same joint names in the same order. The arm's parameters
// (masses, lengths, limits) are not part of the identity: the skill
// carries the model it predicts with, and a re-identified arm stays the
// same arm. A file's source path is not part of it either.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "gpmpc/core/gp/horizon_schedule.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/setup/config.hpp"

namespace gpmpc::setup {

// The 8 bytes a skill file starts with.
inline constexpr char kSkillFileMagic[8] = {'G', 'P', 'M', 'P', 'C', 'S', 'K', 'L'};
// The payload layout this build reads and writes. Any change to the layout
// takes the next number; a file of another version is refused, naming both
// (train it again).
inline constexpr std::uint32_t kSkillFileFormatVersion = 2;
// magic, version, reserved, payload size, checksum.
inline constexpr std::size_t kSkillFileHeaderBytes = 32;
// The largest file read (header and payload), 1 GiB: a LASA skill of the
// WAM takes about 37 MB (70 MB of schedules in memory), and a longer
// skill or horizon more.
inline constexpr std::uint64_t kMaxSkillFileBytes = std::uint64_t{1} << 30;
// The conventional file name ending.
inline constexpr const char* kSkillFileExtension = ".gpskill";

// Every refusal to read, write or use a skill file; the message names the
// file and the reason.
class SkillFileError : public std::runtime_error {
 public:
  explicit SkillFileError(const std::string& what) : std::runtime_error(what) {}
};

// A skill file's skill is for another arm than the one expected.
class WrongArmError : public SkillFileError {
 public:
  explicit WrongArmError(const std::string& what) : SkillFileError(what) {}
};

// The arm a skill is for, as text: "planar2, 2 joints", "wam4, 4 joints",
// or "arm file, robot 'NAME', 3 joints: j1, j2, j3". Two arms are the same
// arm when their identities are equal (see the header comment).
std::string arm_identity(const core::ArmModel& model);

struct SkillFileHeader {
  std::uint32_t format_version = 0;
  std::uint64_t payload_bytes = 0;
  std::uint64_t checksum = 0;  // XXH3-64 of the payload, seed 0
};

// What the skill was trained from.
struct TrainingSummary {
  struct Output {
    std::string name;
    std::uint64_t samples = 0;  // training samples
    double sigma_f = 0.0;       // signal std
    double length_scale_s = 0.0;
    double noise_std_min = 0.0;  // sqrt of the smallest and largest noise variance
    double noise_std_max = 0.0;
  };
  // From demonstrations ([demonstrations]); else the other fields of this
  // group are empty or zero.
  bool from_demonstrations = false;
  std::string demonstrations_file;  // the file read
  std::uint32_t demonstration_count = 0;
  double demonstration_duration_s = 0.0;  // the common duration after alignment
  std::string alignment;                  // core::to_string(TimeAlignment)
  std::vector<Output> outputs;
};

// A skill file read and checked.
struct SkillFile {
  std::string path;
  SkillFileHeader header;
  std::uint64_t file_bytes = 0;
  std::string name;           // the skill's name
  std::string arm;            // arm_identity() of the skill's model
  std::string config_toml;    // the effective configuration it was trained from (to_toml)
  std::string config_source;  // where that configuration came from (SystemConfig::source)
  TrainingSummary summary;
  core::SkillSpec spec;
  double hold_damping_nms = core::kDefaultHoldDampingNms;  // [run] hold_damping_nms
  std::vector<core::HorizonScheduleData> schedules;        // one per output
};

// What write_skill_file() wrote.
struct SkillFileWritten {
  std::uint64_t file_bytes = 0;
  std::uint64_t checksum = 0;
};

// Writes the skill of `config`, as trained into `controller` (which must
// have been made from config.skill: its spec is compared), to `path`:
// into a temporary file in the same folder, flushed to disk, then moved to
// `path` in one step, so that `path` is either absent, the old file or the
// complete new one. Without `overwrite` an existing `path` is refused (and
// stays as it was). Throws SkillFileError naming the file.
SkillFileWritten write_skill_file(const std::string& path, const SystemConfig& config,
                                  const core::SkillController& controller, bool overwrite = false);

// Reads and checks a skill file: a regular file of at most
// kMaxSkillFileBytes, the magic, the format version, the size the header
// gives, the checksum, the payload's structure, then the skill
// (core::validate) and the schedules (HorizonScheduleData::restore).
// Throws SkillFileError naming the file and the first problem.
SkillFile read_skill_file(const std::string& path);

// Throws WrongArmError, naming the file's arm and the expected one, unless
// the skill is for the same arm as `expected`.
void check_arm(const SkillFile& skill, const core::ArmModel& expected);

// The skill's controller, its schedules taken from the file (moved out of
// `skill`, not recomputed), holding with the file's hold damping.
// Throws SkillFileError naming the file when the controller cannot be
// built from it.
std::unique_ptr<core::SkillController> make_skill_controller(SkillFile&& skill);

}  // namespace gpmpc::setup
