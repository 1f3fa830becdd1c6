// The files of config/ (GPMPC_CONFIG_DIR, defined by the test target), and
// which of them learn their skill from the LASA dataset: those need the
// dataset on the machine and are checked in cases of their own.
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace gpmpc::test {

inline bool learned_from_lasa(const std::filesystem::path& config_file) {
  std::ifstream in(config_file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return text.find("lasa_shape") != std::string::npos;
}

// Every .toml file of config/, sorted.
inline std::vector<std::filesystem::path> config_files() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(GPMPC_CONFIG_DIR))
    if (entry.path().extension() == ".toml") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  return files;
}

// Those whose skill is (true) or is not (false) learned from the LASA dataset.
inline std::vector<std::filesystem::path> config_files(bool from_lasa) {
  std::vector<std::filesystem::path> files;
  for (const auto& path : config_files())
    if (learned_from_lasa(path) == from_lasa) files.push_back(path);
  return files;
}

}  // namespace gpmpc::test
