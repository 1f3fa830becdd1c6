// gpmpc-fuzz-config: TOML text through gpmpc::setup's parser and
// validation (parse_config), as the daemon and the simulator read their
// configuration file. A ConfigError is the expected answer to bad input;
// anything else escaping, a crash or undefined behaviour is a finding. An
// accepted configuration must survive to_toml and parse back.
//
// The text is parsed as a file in a scratch folder that holds one
// demonstration file, demo.csv, and is also the LASA folder: a
// [demonstrations] table then builds a skill from demo.csv (or fails to
// read a name it spells), and never reaches the rest of the filesystem.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "gpmpc/setup/config.hpp"
#include "scratch_file.hpp"
#include "synthetic_demonstrations.hpp"

namespace {

// The scratch folder, with demo.csv written once per process.
const std::filesystem::path& demonstrations_folder() {
  static const gpmpc::fuzz::ScratchFile demo("demo.csv");
  static const std::filesystem::path folder = [] {
    const std::string csv = gpmpc::fuzz::synthetic_demonstrations_csv();
    return demo.write(reinterpret_cast<const std::uint8_t*>(csv.data()), csv.size()).parent_path();
  }();
  return folder;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  setenv("GPMPC_LASA_DIR", demonstrations_folder().c_str(), 1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // A path with a separator (or an escape that could spell one) could name
  // any file, /dev/zero included; names without one stay in the folder.
  // Demonstration files and arm files are the paths a configuration reads.
  if ((text.find("demonstrations") != std::string::npos || text.find("arm") != std::string::npos) &&
      text.find_first_of("/\\") != std::string::npos)
    return 0;
  const std::string source = (demonstrations_folder() / "fuzz.toml").string();
  gpmpc::setup::SystemConfig config;
  try {
    config = gpmpc::setup::parse_config(text, source);
  } catch (const gpmpc::setup::ConfigError&) {
    return 0;
  }
  // to_toml promises text that reads back as the same configuration. The
  // written text and the reader's complaint go to stderr beside the input
  // libFuzzer saves, which is all a finding's reader needs.
  const std::string written = gpmpc::setup::to_toml(config);
  try {
    gpmpc::setup::parse_config(written, source);
  } catch (const gpmpc::setup::ConfigError& e) {
    std::fprintf(stderr, "to_toml wrote text that does not read back: %s\n--- written text ---\n%s--- end ---\n",
                 e.what(), written.c_str());
    __builtin_trap();
  }
  return 0;
}
