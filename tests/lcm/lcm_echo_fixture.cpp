// Writes the lcm-logger logs that check_lcm_echo.py runs gpmpc-lcm-echo on,
// with lcm's own LogFile writer, and the bus key of one signed message.
//
//   lcm_echo_fixture log FILE KEY_FILE   one message of each type (the
//       command signed under the key, the status with a MAC that does not
//       verify), an unknown payload, a short one, a truncated status, a
//       skill command whose string length is 0, and a second state with
//       non-finite values; events and timestamps as listed in main()
//   lcm_echo_fixture mixed FILE          ARM_STATE: two states, then a command
//   lcm_echo_fixture growing FILE        ARM_STATE: 2 joints, then 4
#include <sys/stat.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "gpmpc/lcm/message_auth.hpp"
#include "sample_messages.hpp"

namespace {

using gpmpc::test::encode_to_bytes;

class LogWriter {
 public:
  explicit LogWriter(const char* path) : log_(path, "w") {}
  bool good() const { return log_.good() && ok_; }

  void write(const std::string& channel, const std::vector<std::uint8_t>& bytes) {
    lcm::LogEvent event{};
    event.timestamp = 1'000'000 + 1'000 * written_;  // 1 ms apart
    event.channel = channel;
    event.datalen = static_cast<std::int32_t>(bytes.size());
    event.data = const_cast<std::uint8_t*>(bytes.data());
    ok_ = ok_ && log_.writeEvent(&event) == 0;
    ++written_;
  }

 private:
  lcm::LogFile log_;
  bool ok_ = true;
  int written_ = 0;
};

gpmpc::protocol::MessageKey fixture_key() {
  gpmpc::protocol::MessageKey key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<std::uint8_t>(0x30 + 5 * i);
  return key;
}

bool write_key_file(const char* path) {
  static const char kDigits[] = "0123456789abcdef";
  std::string hex;
  for (const std::uint8_t b : fixture_key()) {
    hex += kDigits[b >> 4];
    hex += kDigits[b & 15];
  }
  std::ofstream(path) << hex << "\n";
  return chmod(path, 0600) == 0;
}

int write_main_log(const char* path, const char* key_path) {
  if (!write_key_file(key_path)) return 1;
  const gpmpc::protocol::MessageAuthenticator auth(fixture_key());
  LogWriter log(path);

  log.write(gpmpc::test::kArmStateChannel, encode_to_bytes(gpmpc::test::sample_arm_state()));  // 0: MAC zero
  auto command = encode_to_bytes(gpmpc::test::sample_arm_command());
  auth.sign(command.data(), static_cast<int>(command.size()));
  log.write(gpmpc::test::kArmCommandChannel, command);  // 1: signed under the key
  gpmpc::controller_status_t status = gpmpc::test::sample_controller_status();
  for (int i = 0; i < 32; ++i) status.mac[i] = static_cast<std::uint8_t>(i + 1);
  const auto status_bytes = encode_to_bytes(status);
  log.write(gpmpc::test::kControllerStatusChannel, status_bytes);  // 2: a MAC that does not verify
  const auto skill_bytes = encode_to_bytes(gpmpc::test::sample_skill_command());
  log.write(gpmpc::test::kSkillCommandChannel, skill_bytes);  // 3
  std::vector<std::uint8_t> unknown(12);
  for (std::size_t i = 0; i < unknown.size(); ++i) unknown[i] = static_cast<std::uint8_t>(i + 1);
  log.write("OTHER_TOOL", unknown);  // 4: fingerprint 0x0102030405060708
  log.write(gpmpc::test::kControllerStatusChannel,
            std::vector<std::uint8_t>(status_bytes.begin(), status_bytes.end() - 5));  // 5: truncated
  std::vector<std::uint8_t> empty_length = skill_bytes;
  std::memset(empty_length.data() + 8 + 3 * 8 + 4, 0, 4);      // skill's length field: 0
  log.write(gpmpc::test::kSkillCommandChannel, empty_length);  // 6
  gpmpc::arm_state_t second = gpmpc::test::sample_arm_state();
  second.seq += 1;
  second.qd[1] = std::numeric_limits<double>::quiet_NaN();
  second.tau_measured[0] = -std::numeric_limits<double>::infinity();
  log.write(gpmpc::test::kArmStateChannel, encode_to_bytes(second));  // 7
  log.write("SHORT", std::vector<std::uint8_t>{1, 2, 3});             // 8
  return log.good() ? 0 : 1;
}

int write_mixed_log(const char* path) {
  LogWriter log(path);
  gpmpc::arm_state_t state = gpmpc::test::sample_arm_state();
  log.write(gpmpc::test::kArmStateChannel, encode_to_bytes(state));
  state.seq += 1;
  log.write(gpmpc::test::kArmStateChannel, encode_to_bytes(state));
  log.write(gpmpc::test::kArmStateChannel, encode_to_bytes(gpmpc::test::sample_arm_command()));  // event 2
  return log.good() ? 0 : 1;
}

int write_growing_log(const char* path) {
  LogWriter log(path);
  gpmpc::arm_state_t state = gpmpc::test::sample_arm_state();
  state.num_joints = 2;
  log.write(gpmpc::test::kArmStateChannel, encode_to_bytes(state));
  state.num_joints = 4;
  state.seq += 1;
  log.write(gpmpc::test::kArmStateChannel, encode_to_bytes(state));  // event 1
  return log.good() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "log") == 0) return write_main_log(argv[2], argv[3]);
  if (argc == 3 && std::strcmp(argv[1], "mixed") == 0) return write_mixed_log(argv[2]);
  if (argc == 3 && std::strcmp(argv[1], "growing") == 0) return write_growing_log(argv[2]);
  std::fprintf(stderr,
               "usage: lcm_echo_fixture log FILE KEY_FILE\n"
               "       lcm_echo_fixture mixed FILE\n"
               "       lcm_echo_fixture growing FILE\n");
  return 2;
}
