// The LCM message types: pinned fingerprints, fixed encoded sizes, encode/
// decode round trips, rejection of foreign or truncated payloads, decoding
// without allocation, and delivery through LCM itself (memq://, in process).
#include <array>
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <lcm/lcm-cpp.hpp>

#include "gpmpc/lcm/checked_decode.hpp"
#include "gpmpc/lcm/protocol.hpp"
#include "sample_messages.hpp"
#include "support/allocation_counter.hpp"

namespace {

using gpmpc::arm_command_t;
using gpmpc::arm_state_t;
using gpmpc::controller_status_t;
using gpmpc::skill_command_t;
using gpmpc::test::encode_to_bytes;

// "gpmpc.<type>" -> fingerprint, from pinned_fingerprints.txt (the same file
// pins the Java classes in check_types_jar.sh).
std::map<std::string, std::int64_t> read_pinned_fingerprints() {
  std::map<std::string, std::int64_t> pins;
  std::ifstream in(GPMPC_LCM_PINNED_FINGERPRINTS);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      continue;
    }
    std::istringstream fields(line);
    std::string name;
    std::string hex;
    fields >> name >> hex;
    pins[name] = static_cast<std::int64_t>(std::stoull(hex, nullptr, 16));
  }
  return pins;
}

std::string hex(std::int64_t value) {
  std::ostringstream out;
  out << "0x" << std::hex << std::setw(16) << std::setfill('0') << static_cast<std::uint64_t>(value);
  return out.str();
}

}  // namespace

TEST_CASE("Every message type's fingerprint equals its pinned value", "[lcm]") {
  const auto pins = read_pinned_fingerprints();
  // A type added without a pin, or a pin left for a removed type, fails here.
  REQUIRE(pins.size() == 4);

  const std::map<std::string, std::int64_t> actual = {
      {"gpmpc.arm_state_t", arm_state_t::getHash()},
      {"gpmpc.arm_command_t", arm_command_t::getHash()},
      {"gpmpc.controller_status_t", controller_status_t::getHash()},
      {"gpmpc.skill_command_t", skill_command_t::getHash()},
  };
  for (const auto& [name, hash] : actual) {
    CAPTURE(name, hex(hash));
    REQUIRE(pins.count(name) == 1);
    // A mismatch means a .lcm file changed: a protocol break. If intended,
    // update pinned_fingerprints.txt and rebuild daemon, sim and jar together.
    CHECK(hex(pins.at(name)) == hex(hash));
  }
}

TEST_CASE("The samples' channels are the protocol's default channel names", "[lcm]") {
  CHECK(std::string(gpmpc::test::kArmStateChannel) == gpmpc::protocol::kStateChannel);
  CHECK(std::string(gpmpc::test::kArmCommandChannel) == gpmpc::protocol::kCommandChannel);
  CHECK(std::string(gpmpc::test::kControllerStatusChannel) == gpmpc::protocol::kStatusChannel);
  CHECK(std::string(gpmpc::test::kSkillCommandChannel) == gpmpc::protocol::kSkillCommandChannel);
}

// The protocol header's capacities are the generated arrays' sizes.
static_assert(sizeof(gpmpc::arm_state_t::q) / sizeof(double) == gpmpc::protocol::kMaxJoints);
static_assert(sizeof(gpmpc::arm_state_t::qd) / sizeof(double) == gpmpc::protocol::kMaxJoints);
static_assert(sizeof(gpmpc::arm_state_t::tau_measured) / sizeof(double) == gpmpc::protocol::kMaxJoints);
static_assert(sizeof(gpmpc::arm_command_t::tau) / sizeof(double) == gpmpc::protocol::kMaxJoints);
static_assert(sizeof(gpmpc::controller_status_t::tracking_error) / sizeof(double) ==
              gpmpc::protocol::kMaxTrackedOutputs);
static_assert(sizeof(gpmpc::controller_status_t::gp_mean) / sizeof(double) == gpmpc::protocol::kMaxTrackedOutputs);
static_assert(sizeof(gpmpc::controller_status_t::gp_std) / sizeof(double) == gpmpc::protocol::kMaxTrackedOutputs);

TEST_CASE("Encoded sizes are fixed, whatever the live joint or variable count", "[lcm]") {
  // The wire layout, byte for byte: 8 bytes of fingerprint, then the fields.
  // Each ends in a session id (the state also names the lease holder) and
  // the 32-byte MAC. A string costs a 4-byte length, its bytes and a NUL:
  // controller_status_t's size grows with its active_skill only.
  constexpr int kArmStateBytes = 8 + 8 + 8 + 1 + 3 * 8 * 8 + 4 + 8 + 8 + 32;
  constexpr int kArmCommandBytes = 8 + 4 * 8 + 1 + 8 * 8 + 4 + 4 + 8 + 8 + 32;
  constexpr int kSkillNameBytes = 10;  // "reach-left"
  constexpr int kControllerStatusBytes = 8 + 4 * 8 + 5 * 4 + 8 + 8 + 4 + 3 * 8 + 8 + 12 * 8 + 1 + 3 * 8 * 8 + 8 + 8 +
                                         (4 + kSkillNameBytes + 1) + 8 + 4 + 8 + 4 + 8 + 8 + 8 * 8 + 32;

  arm_state_t state = gpmpc::test::sample_arm_state();
  arm_command_t command = gpmpc::test::sample_arm_command();
  controller_status_t status = gpmpc::test::sample_controller_status();
  const int count = GENERATE(0, 1, 8);
  CAPTURE(count);
  state.num_joints = static_cast<std::int8_t>(count);
  command.num_joints = static_cast<std::int8_t>(count);
  status.num_tracked = static_cast<std::int8_t>(count);

  CHECK(state.getEncodedSize() == kArmStateBytes);
  CHECK(command.getEncodedSize() == kArmCommandBytes);
  CHECK(status.getEncodedSize() == kControllerStatusBytes);
}

TEST_CASE("skill_command_t's size is its fixed part plus its two strings", "[lcm]") {
  constexpr int kFixedBytes = 8 + 3 * 8 + 4 + 32;
  skill_command_t command = gpmpc::test::sample_skill_command();
  const std::size_t name_bytes = GENERATE(std::size_t{0}, std::size_t{11}, std::size_t{63});
  const std::size_t path_bytes = GENERATE(std::size_t{0}, std::size_t{4095});
  CAPTURE(name_bytes, path_bytes);
  command.skill = std::string(name_bytes, 's');
  command.path = std::string(path_bytes, 'p');
  CHECK(command.getEncodedSize() ==
        kFixedBytes + (4 + static_cast<int>(name_bytes) + 1) + (4 + static_cast<int>(path_bytes) + 1));
}

TEST_CASE("arm_state_t survives an encode/decode round trip", "[lcm]") {
  const arm_state_t sent = gpmpc::test::sample_arm_state();
  const auto bytes = encode_to_bytes(sent);
  REQUIRE(!bytes.empty());

  arm_state_t received{};
  REQUIRE(received.decode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  CHECK(received.utime == sent.utime);
  CHECK(received.seq == sent.seq);
  CHECK(received.num_joints == sent.num_joints);
  for (int j = 0; j < 8; ++j) {
    CAPTURE(j);
    CHECK(received.q[j] == sent.q[j]);
    CHECK(received.qd[j] == sent.qd[j]);
    CHECK(received.tau_measured[j] == sent.tau_measured[j]);
  }
  CHECK(received.flags == sent.flags);
  // Re-encoding what was decoded gives the same bytes: no field was lost.
  CHECK(encode_to_bytes(received) == bytes);
}

TEST_CASE("arm_command_t survives an encode/decode round trip", "[lcm]") {
  const arm_command_t sent = gpmpc::test::sample_arm_command();
  const auto bytes = encode_to_bytes(sent);
  REQUIRE(!bytes.empty());

  arm_command_t received{};
  REQUIRE(received.decode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  CHECK(received.utime == sent.utime);
  CHECK(received.seq == sent.seq);
  CHECK(received.state_seq == sent.state_seq);
  CHECK(received.state_utime == sent.state_utime);
  CHECK(received.num_joints == sent.num_joints);
  for (int j = 0; j < 8; ++j) {
    CAPTURE(j);
    CHECK(received.tau[j] == sent.tau[j]);
  }
  CHECK(received.mode == sent.mode);
  CHECK(received.flags == sent.flags);
  CHECK(encode_to_bytes(received) == bytes);
}

TEST_CASE("controller_status_t survives an encode/decode round trip", "[lcm]") {
  const controller_status_t sent = gpmpc::test::sample_controller_status();
  const auto bytes = encode_to_bytes(sent);
  REQUIRE(!bytes.empty());

  controller_status_t received{};
  REQUIRE(received.decode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  CHECK(received.utime == sent.utime);
  CHECK(received.seq == sent.seq);
  CHECK(received.state_seq == sent.state_seq);
  CHECK(received.state_utime == sent.state_utime);
  CHECK(received.mode == sent.mode);
  CHECK(received.qp_status == sent.qp_status);
  CHECK(received.qp_iterations == sent.qp_iterations);
  CHECK(received.active_set_size == sent.active_set_size);
  CHECK(received.flags == sent.flags);
  CHECK(received.step_count == sent.step_count);
  CHECK(received.step_time_us == sent.step_time_us);
  CHECK(received.compute_window_steps == sent.compute_window_steps);
  CHECK(received.step_time_p50_us == sent.step_time_p50_us);
  CHECK(received.step_time_p99_us == sent.step_time_p99_us);
  CHECK(received.step_time_max_us == sent.step_time_max_us);
  CHECK(received.deadline_misses == sent.deadline_misses);
  CHECK(received.num_tracked == sent.num_tracked);
  for (int i = 0; i < 12; ++i) {
    CAPTURE(i);
    CHECK(received.rejected[i] == sent.rejected[i]);
  }
  for (int i = 0; i < 8; ++i) {
    CAPTURE(i);
    CHECK(received.tracking_error[i] == sent.tracking_error[i]);
    CHECK(received.gp_mean[i] == sent.gp_mean[i]);
    CHECK(received.gp_std[i] == sent.gp_std[i]);
  }
  CHECK(received.skill_time_s == sent.skill_time_s);
  CHECK(received.session_id == sent.session_id);
  CHECK(received.active_skill == sent.active_skill);
  CHECK(received.skill_progress == sent.skill_progress);
  CHECK(received.loaded_skills == sent.loaded_skills);
  CHECK(received.request_id == sent.request_id);
  CHECK(received.request_result == sent.request_result);
  CHECK(received.requests_refused == sent.requests_refused);
  CHECK(received.skill_switches == sent.skill_switches);
  for (int i = 0; i < 8; ++i) CHECK(received.adaptive[i] == sent.adaptive[i]);
  CHECK(encode_to_bytes(received) == bytes);
}

TEST_CASE("skill_command_t survives an encode/decode round trip", "[lcm]") {
  skill_command_t sent = gpmpc::test::sample_skill_command();
  for (int i = 0; i < 32; ++i) sent.mac[i] = static_cast<std::uint8_t>(0xc0 + i);
  const auto bytes = encode_to_bytes(sent);
  REQUIRE(!bytes.empty());

  skill_command_t received{};
  REQUIRE(received.decode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  CHECK(received.utime == sent.utime);
  CHECK(received.seq == sent.seq);
  CHECK(received.request_id == sent.request_id);
  CHECK(received.action == sent.action);
  CHECK(received.skill == sent.skill);
  CHECK(received.path == sent.path);
  for (int i = 0; i < 32; ++i) {
    CAPTURE(i);
    CHECK(received.mac[i] == sent.mac[i]);
  }
  CHECK(encode_to_bytes(received) == bytes);
}

TEST_CASE("Decoding rejects another type's payload and a truncated one", "[lcm]") {
  const auto state_bytes = encode_to_bytes(gpmpc::test::sample_arm_state());
  const auto command_bytes = encode_to_bytes(gpmpc::test::sample_arm_command());
  const auto status_bytes = encode_to_bytes(gpmpc::test::sample_controller_status());
  const auto skill_bytes = encode_to_bytes(gpmpc::test::sample_skill_command());
  REQUIRE(!state_bytes.empty());

  // What the daemon counts under REJECT_DECODE_FAILURE.
  arm_state_t state{};
  CHECK(state.decode(command_bytes.data(), 0, static_cast<int>(command_bytes.size())) < 0);
  CHECK(state.decode(status_bytes.data(), 0, static_cast<int>(status_bytes.size())) < 0);
  CHECK(state.decode(state_bytes.data(), 0, static_cast<int>(state_bytes.size()) - 1) < 0);
  CHECK(state.decode(state_bytes.data(), 0, 4) < 0);

  arm_command_t command{};
  CHECK(command.decode(state_bytes.data(), 0, static_cast<int>(state_bytes.size())) < 0);
  CHECK(command.decode(command_bytes.data(), 0, static_cast<int>(command_bytes.size()) - 1) < 0);

  controller_status_t status{};
  CHECK(status.decode(command_bytes.data(), 0, static_cast<int>(command_bytes.size())) < 0);
  CHECK(status.decode(status_bytes.data(), 0, static_cast<int>(status_bytes.size()) - 1) < 0);
  CHECK(status.decode(skill_bytes.data(), 0, static_cast<int>(skill_bytes.size())) < 0);

  skill_command_t skill{};
  CHECK(skill.decode(status_bytes.data(), 0, static_cast<int>(status_bytes.size())) < 0);
  CHECK(skill.decode(skill_bytes.data(), 0, static_cast<int>(skill_bytes.size()) - 1) < 0);
  CHECK(skill.decode(skill_bytes.data(), 0, 8) < 0);
  // A string length running past the payload.
  std::vector<std::uint8_t> long_name = skill_bytes;
  long_name[8 + 3 * 8 + 4] = 0x7f;
  CHECK(skill.decode(long_name.data(), 0, static_cast<int>(long_name.size())) < 0);
  // lcm-gen 1.3 passes a length of 0 (or below) on to std::string::assign
  // as a huge size: decode throws instead of returning -1. Receivers
  // decode these types with checked_decode (below, lcmtypes/README.md).
  std::vector<std::uint8_t> empty_name = skill_bytes;
  for (int i = 0; i < 4; ++i) empty_name[8 + 3 * 8 + 4 + i] = 0;
  CHECK_THROWS_AS(skill.decode(empty_name.data(), 0, static_cast<int>(empty_name.size())), std::length_error);
}

namespace {

void write_big_endian(std::vector<std::uint8_t>& bytes, int at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i)
    bytes[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>(value >> (8 * (3 - i)));
}

std::uint32_t read_big_endian(const std::vector<std::uint8_t>& bytes, int at) {
  std::uint32_t value = 0;
  for (int i = 0; i < 4; ++i) value = (value << 8) | bytes[static_cast<std::size_t>(at + i)];
  return value;
}

}  // namespace

TEST_CASE("checked_decode: the string offsets are where lcm-gen writes the strings", "[lcm]") {
  using gpmpc::protocol::kControllerStatusFirstStringOffset;
  using gpmpc::protocol::kSkillCommandFirstStringOffset;
  skill_command_t skill = gpmpc::test::sample_skill_command();
  skill.skill = "abc";
  skill.path = "/a/skill/file.gpskill";
  const auto skill_bytes = encode_to_bytes(skill);
  // Each length counts the terminating zero.
  CHECK(read_big_endian(skill_bytes, kSkillCommandFirstStringOffset) == 4);
  CHECK(read_big_endian(skill_bytes, kSkillCommandFirstStringOffset + 4 + 4) == skill.path.size() + 1);
  controller_status_t status = gpmpc::test::sample_controller_status();
  status.active_skill = "lasa-wam4";
  const auto status_bytes = encode_to_bytes(status);
  CHECK(read_big_endian(status_bytes, kControllerStatusFirstStringOffset) == status.active_skill.size() + 1);
  CHECK(std::string(reinterpret_cast<const char*>(status_bytes.data()) + kControllerStatusFirstStringOffset + 4) ==
        status.active_skill);
}

TEST_CASE("checked_decode: a malformed string length is refused without an exception", "[lcm]") {
  using gpmpc::protocol::checked_decode;
  using gpmpc::protocol::kControllerStatusFirstStringOffset;
  using gpmpc::protocol::kSkillCommandFirstStringOffset;
  const auto skill_bytes = encode_to_bytes(gpmpc::test::sample_skill_command());
  const auto status_bytes = encode_to_bytes(gpmpc::test::sample_controller_status());
  skill_command_t skill{};
  controller_status_t status{};
  REQUIRE(checked_decode(skill, skill_bytes.data(), static_cast<int>(skill_bytes.size())) ==
          static_cast<int>(skill_bytes.size()));
  REQUIRE(checked_decode(status, status_bytes.data(), static_cast<int>(status_bytes.size())) ==
          static_cast<int>(status_bytes.size()));
  // Another type's bytes, and short payloads.
  CHECK(checked_decode(skill, status_bytes.data(), static_cast<int>(status_bytes.size())) < 0);
  CHECK(checked_decode(skill, skill_bytes.data(), kSkillCommandFirstStringOffset + 2) < 0);
  CHECK(checked_decode(skill, skill_bytes.data(), 4) < 0);
  CHECK(checked_decode(skill, nullptr, 64) < 0);
  const int skill_path_length_at = kSkillCommandFirstStringOffset + 4 +
                                   static_cast<int>(read_big_endian(skill_bytes, kSkillCommandFirstStringOffset));
  // 0 and below throw in lcm-gen's decode; 0x80000000 overflows its int.
  for (const std::uint32_t length : {0x00000000U, 0xffffffffU, 0x80000000U, 0x80000001U, 0x7fffffffU, 0x00010000U}) {
    INFO("length 0x" << std::hex << length);
    for (const int at : {kSkillCommandFirstStringOffset, skill_path_length_at}) {
      std::vector<std::uint8_t> bad = skill_bytes;
      write_big_endian(bad, at, length);
      CHECK(checked_decode(skill, bad.data(), static_cast<int>(bad.size())) < 0);
      CHECK_FALSE(gpmpc::protocol::strings_well_formed(skill, bad.data(), static_cast<int>(bad.size())));
    }
    std::vector<std::uint8_t> bad = status_bytes;
    write_big_endian(bad, kControllerStatusFirstStringOffset, length);
    CHECK(checked_decode(status, bad.data(), static_cast<int>(bad.size())) < 0);
  }
  // A length that fits but leaves the rest short: the generated decode
  // itself returns -1 on it.
  std::vector<std::uint8_t> shifted = skill_bytes;
  write_big_endian(shifted, skill_path_length_at, read_big_endian(skill_bytes, skill_path_length_at) + 8);
  CHECK(checked_decode(skill, shifted.data(), static_cast<int>(shifted.size())) < 0);
}

TEST_CASE("DecodeAndEncodeAllocateNothing: fixed arrays need no heap", "[lcm][alloc]") {
  // Setup allocates (the byte vectors); the guarded calls must not.
  const auto state_bytes = encode_to_bytes(gpmpc::test::sample_arm_state());
  const auto command_bytes = encode_to_bytes(gpmpc::test::sample_arm_command());
  const auto status_bytes = encode_to_bytes(gpmpc::test::sample_controller_status());
  REQUIRE(!state_bytes.empty());
  REQUIRE(!command_bytes.empty());
  REQUIRE(!status_bytes.empty());

  arm_state_t state{};
  arm_command_t command{};
  controller_status_t status{};
  std::array<std::uint8_t, 1024> out{};
  const int out_size = static_cast<int>(out.size());

  SECTION("arm_state_t") {
    const int len = static_cast<int>(state_bytes.size());
    gpmpc::test::NoAllocationGuard guard;
    const int decoded = state.decode(state_bytes.data(), 0, len);
    const int encoded = state.encode(out.data(), 0, out_size);
    const auto allocations = guard.stop();
    REQUIRE(decoded == len);
    REQUIRE(encoded == len);
    REQUIRE(allocations == 0);
  }
  SECTION("arm_command_t") {
    const int len = static_cast<int>(command_bytes.size());
    gpmpc::test::NoAllocationGuard guard;
    const int decoded = command.decode(command_bytes.data(), 0, len);
    const int encoded = command.encode(out.data(), 0, out_size);
    const auto allocations = guard.stop();
    REQUIRE(decoded == len);
    REQUIRE(encoded == len);
    REQUIRE(allocations == 0);
  }
  SECTION("controller_status_t") {
    const int len = static_cast<int>(status_bytes.size());
    gpmpc::test::NoAllocationGuard guard;
    const int decoded = status.decode(status_bytes.data(), 0, len);
    const int encoded = status.encode(out.data(), 0, out_size);
    const auto allocations = guard.stop();
    REQUIRE(decoded == len);
    REQUIRE(encoded == len);
    REQUIRE(allocations == 0);
  }
  SECTION("controller_status_t with the longest skill name, into a message that reserved it") {
    controller_status_t longest = gpmpc::test::sample_controller_status();
    longest.active_skill = std::string(gpmpc::protocol::kMaxSkillNameBytes, 'n');
    const auto bytes = encode_to_bytes(longest);
    status.active_skill.reserve(gpmpc::protocol::kMaxSkillNameBytes);
    const int len = static_cast<int>(bytes.size());
    gpmpc::test::NoAllocationGuard guard;
    const int decoded = status.decode(bytes.data(), 0, len);
    const auto allocations = guard.stop();
    REQUIRE(decoded == len);
    REQUIRE(status.active_skill == longest.active_skill);
    REQUIRE(allocations == 0);
  }
}

TEST_CASE("The allocation guard sees heap use, so the check above can fail", "[lcm][alloc]") {
  // Shows the test above can fail: the counting allocator does see heap use
  // inside a guard (here a std::vector, as a variable-length array would).
  // The vector is static so that the compiler cannot elide its allocation.
  static std::vector<double> variable_length_array;
  gpmpc::test::NoAllocationGuard guard;
  variable_length_array.resize(8);
  const auto allocations = guard.stop();
  variable_length_array = std::vector<double>();
  REQUIRE(allocations > 0);
}

namespace {

// Collects what arrives on the four channels.
struct Receiver {
  std::vector<arm_state_t> states;
  std::vector<arm_command_t> commands;
  std::vector<controller_status_t> statuses;
  std::vector<skill_command_t> skill_commands;

  void on_state(const lcm::ReceiveBuffer*, const std::string&, const arm_state_t* m) { states.push_back(*m); }
  void on_command(const lcm::ReceiveBuffer*, const std::string&, const arm_command_t* m) { commands.push_back(*m); }
  void on_status(const lcm::ReceiveBuffer*, const std::string&, const controller_status_t* m) {
    statuses.push_back(*m);
  }
  void on_skill_command(const lcm::ReceiveBuffer*, const std::string&, const skill_command_t* m) {
    skill_commands.push_back(*m);
  }
};

}  // namespace

TEST_CASE("Each type travels on its own channel through LCM (memq)", "[lcm]") {
  lcm::LCM lcm("memq://");
  REQUIRE(lcm.good());

  Receiver receiver;
  lcm.subscribe(gpmpc::test::kArmStateChannel, &Receiver::on_state, &receiver);
  lcm.subscribe(gpmpc::test::kArmCommandChannel, &Receiver::on_command, &receiver);
  lcm.subscribe(gpmpc::test::kControllerStatusChannel, &Receiver::on_status, &receiver);
  lcm.subscribe(gpmpc::test::kSkillCommandChannel, &Receiver::on_skill_command, &receiver);

  const arm_state_t state = gpmpc::test::sample_arm_state();
  const arm_command_t command = gpmpc::test::sample_arm_command();
  const controller_status_t status = gpmpc::test::sample_controller_status();
  const skill_command_t skill_command = gpmpc::test::sample_skill_command();
  REQUIRE(lcm.publish(gpmpc::test::kArmStateChannel, &state) == 0);
  REQUIRE(lcm.publish(gpmpc::test::kArmCommandChannel, &command) == 0);
  REQUIRE(lcm.publish(gpmpc::test::kControllerStatusChannel, &status) == 0);
  REQUIRE(lcm.publish(gpmpc::test::kSkillCommandChannel, &skill_command) == 0);

  // The daemon's way to publish without allocating: encode into its own
  // buffer, then the raw publish.
  std::array<std::uint8_t, 512> buffer{};
  arm_state_t next_state = state;
  next_state.seq = state.seq + 1;
  const int len = next_state.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
  REQUIRE(len == next_state.getEncodedSize());
  REQUIRE(lcm.publish(gpmpc::test::kArmStateChannel, buffer.data(), static_cast<unsigned>(len)) == 0);

  // memq queues every publish; each handleTimeout dispatches one message.
  for (int i = 0; i < 5; ++i) {
    REQUIRE(lcm.handleTimeout(100) > 0);
  }
  CHECK(lcm.handleTimeout(0) == 0);

  REQUIRE(receiver.states.size() == 2);
  REQUIRE(receiver.commands.size() == 1);
  REQUIRE(receiver.statuses.size() == 1);
  REQUIRE(receiver.skill_commands.size() == 1);
  CHECK(encode_to_bytes(receiver.states[0]) == encode_to_bytes(state));
  CHECK(encode_to_bytes(receiver.states[1]) == encode_to_bytes(next_state));
  CHECK(encode_to_bytes(receiver.commands[0]) == encode_to_bytes(command));
  CHECK(encode_to_bytes(receiver.statuses[0]) == encode_to_bytes(status));
  CHECK(encode_to_bytes(receiver.skill_commands[0]) == encode_to_bytes(skill_command));
}
