// gpmpc-keygen: writes a fresh bus key (32 random bytes as 64 hex digits)
// to a new file with mode 0600, for [run] key_file or --key-file of
// gpmpc-daemon and gpmpc-sim. It never overwrites a file and never prints
// the key. docs/threat-model.md says how keys are handed out and rotated.
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/message_key.hpp"

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-keygen: write a new bus key file (mode 0600) for gpmpc-daemon and gpmpc-sim"};
  std::string path;
  app.add_option("path", path, "the key file to create (it must not exist)")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    gpmpc::setup::write_new_message_key(path);
    // Read back through the programs' own reader: a file they would refuse
    // is not left behind as if it were fine.
    (void)gpmpc::setup::read_message_key(path);
  } catch (const gpmpc::setup::ConfigError& e) {
    std::cerr << "gpmpc-keygen: " << e.what() << "\n";
    return 2;
  }
  std::cerr << "gpmpc-keygen: wrote a new key to " << path << "\n";
  return 0;
}
