#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>
#include <gpmpc/skill_command_t.hpp>

#include "gpmpc/lcm/message_auth.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/message_key.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "sample_messages.hpp"
#include "support/allocation_counter.hpp"

using gpmpc::protocol::kMacBytes;
using gpmpc::protocol::MessageAuthenticator;
using gpmpc::protocol::MessageKey;

namespace {

MessageKey key_of(std::uint8_t fill) {
  MessageKey key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<std::uint8_t>(fill + 7 * i);
  return key;
}

template <class Message>
std::vector<std::uint8_t> encoded(const Message& m) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  REQUIRE(m.encode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
  return bytes;
}

// The mac field is the last kMacBytes of the encoding: what sign() and
// verify() rely on.
template <class Message>
void check_mac_is_last(Message m) {
  for (int i = 0; i < kMacBytes; ++i) m.mac[i] = static_cast<std::uint8_t>(0xa0 + i);
  const std::vector<std::uint8_t> bytes = encoded(m);
  for (int i = 0; i < kMacBytes; ++i) CHECK(bytes[bytes.size() - kMacBytes + static_cast<std::size_t>(i)] == 0xa0 + i);
}

// A file in a fresh folder of its own.
struct TempFolder {
  TempFolder() {
    std::string pattern = (std::filesystem::temp_directory_path() / "gpmpc-key-XXXXXX").string();
    REQUIRE(mkdtemp(pattern.data()) != nullptr);
    path = pattern;
  }
  ~TempFolder() { std::filesystem::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
  std::filesystem::path path;
};

void write_file(const std::string& path, const std::string& text, mode_t mode) {
  std::ofstream(path) << text;
  REQUIRE(chmod(path.c_str(), mode) == 0);
}

const std::string kHexKey(64, 'a');

}  // namespace

TEST_CASE("every message type ends in its MAC", "[daemon][security]") {
  check_mac_is_last(gpmpc::test::sample_arm_state());
  check_mac_is_last(gpmpc::test::sample_arm_command());
  check_mac_is_last(gpmpc::test::sample_controller_status());
  check_mac_is_last(gpmpc::test::sample_skill_command());
}

TEST_CASE("a signed message verifies under its key only, and any changed byte breaks it", "[daemon][security]") {
  const MessageAuthenticator key(key_of(1)), other(key_of(2));
  std::vector<std::uint8_t> message = encoded(gpmpc::test::sample_arm_state());
  const std::vector<std::uint8_t> unsigned_copy = message;
  key.sign(message.data(), static_cast<int>(message.size()));
  const int size = static_cast<int>(message.size());
  CHECK(std::equal(message.begin(), message.end() - kMacBytes, unsigned_copy.begin()));  // only the MAC changes
  CHECK(key.verify(message.data(), size));
  CHECK_FALSE(other.verify(message.data(), size));
  CHECK_FALSE(key.verify(unsigned_copy.data(), size));
  for (std::size_t i = 0; i < message.size(); ++i) {
    std::vector<std::uint8_t> changed = message;
    changed[i] ^= 0x80;
    CAPTURE(i);
    CHECK_FALSE(key.verify(changed.data(), size));
  }
  CHECK_FALSE(key.verify(message.data(), size - 1));
  CHECK_FALSE(key.verify(message.data(), kMacBytes - 1));
  CHECK_FALSE(key.verify(nullptr, size));
}

TEST_CASE("without a key the MAC is zero and nothing is checked", "[daemon][security]") {
  const MessageAuthenticator none;
  CHECK_FALSE(none.has_key());
  std::vector<std::uint8_t> message = encoded(gpmpc::test::sample_arm_command());
  std::fill(message.end() - kMacBytes, message.end(), 0xff);
  none.sign(message.data(), static_cast<int>(message.size()));
  for (auto it = message.end() - kMacBytes; it != message.end(); ++it) CHECK(*it == 0);
  CHECK(none.verify(message.data(), static_cast<int>(message.size())));
}

TEST_CASE("signing and verifying allocate nothing", "[daemon][security][alloc]") {
  const MessageAuthenticator key(key_of(3));
  std::vector<std::uint8_t> message = encoded(gpmpc::test::sample_controller_status());
  const int size = static_cast<int>(message.size());
  key.sign(message.data(), size);  // first use outside the guard
  gpmpc::test::NoAllocationGuard guard;
  bool all_verified = true;
  for (int k = 0; k < 100; ++k) {
    message[20] = static_cast<std::uint8_t>(k);
    key.sign(message.data(), size);
    all_verified = all_verified && key.verify(message.data(), size);
  }
  CHECK(guard.stop() == 0);
  CHECK(all_verified);
}

TEST_CASE("session ids are positive and fresh", "[daemon][security]") {
  std::set<std::int64_t> seen;
  for (int k = 0; k < 1000; ++k) {
    const std::int64_t id = gpmpc::protocol::new_session_id();
    CHECK(id > 0);
    seen.insert(id);
  }
  CHECK(seen.size() == 1000);
}

TEST_CASE("key files: written 0600, read back, and refused with a clear reason", "[daemon][security]") {
  using Catch::Matchers::Contains;
  using gpmpc::setup::ConfigError;
  using gpmpc::setup::read_message_key;
  const TempFolder folder;

  SECTION("gpmpc-keygen's writer: owner-only, never overwrites, read back as a working key") {
    const std::string path = folder.file("bus.key");
    gpmpc::setup::write_new_message_key(path);
    struct stat st {};
    REQUIRE(stat(path.c_str(), &st) == 0);
    CHECK((st.st_mode & 0777) == 0600);
    const MessageKey key = read_message_key(path);
    CHECK(key != MessageKey{});
    CHECK_THROWS_WITH(gpmpc::setup::write_new_message_key(path), Contains("File exists"));
    CHECK(read_message_key(path) == key);  // unchanged
    gpmpc::setup::write_new_message_key(folder.file("second.key"));
    CHECK(read_message_key(folder.file("second.key")) != key);
  }
  SECTION("a hand-written file with a line end is read") {
    write_file(folder.file("k"), kHexKey + "\n", 0600);
    const MessageKey key = read_message_key(folder.file("k"));
    for (const std::uint8_t b : key) CHECK(b == 0xaa);
  }
  SECTION("refused") {
    std::string path = folder.file("k"), expected;
    SECTION("readable by others") {
      write_file(path, kHexKey, 0644);
      expected = "group or others may use it (mode 0644): chmod 600";
    }
    SECTION("writable by the group") {
      write_file(path, kHexKey, 0620);
      expected = "(mode 0620)";
    }
    SECTION("too short") {
      write_file(path, kHexKey.substr(2), 0600);
      expected = "expected 64 hexadecimal digits";
    }
    SECTION("not hex") {
      write_file(path, std::string(63, 'a') + "g", 0600);
      expected = "expected 64 hexadecimal digits";
    }
    SECTION("too long to be a key file") {
      write_file(path, std::string(300, 'a'), 0600);
      expected = "longer than a key file";
    }
    SECTION("missing") { expected = "No such file"; }
    SECTION("a folder") {
      path = folder.path.string();
      expected = "not a regular file";
    }
    SECTION("a symbolic link") {
      write_file(folder.file("target"), kHexKey, 0600);
      std::filesystem::create_symlink(folder.file("target"), path);
      expected = "Too many levels of symbolic links";
    }
    CHECK_THROWS_AS(read_message_key(path), ConfigError);
    CHECK_THROWS_WITH(read_message_key(path), Contains(path) && Contains(expected));
    // The content never shows in the message.
    CHECK_THROWS_WITH(read_message_key(path), !Contains("aaaaaaaa"));
  }
}

TEST_CASE("[run] key_file: relative to the configuration's folder, and printed as a path only", "[daemon][security]") {
  const std::string text = "config_version = 1\n[skill]\nbase = \"planar-joint\"\n[run]\nkey_file = \"keys/bus.key\"\n";
  const gpmpc::setup::SystemConfig config = gpmpc::setup::parse_config(text, "/etc/gpmpc/arm.toml");
  CHECK(config.run.key_file == "keys/bus.key");
  CHECK(config.run.resolved_key_file == "/etc/gpmpc/keys/bus.key");
  const std::string printed = gpmpc::setup::to_toml(config);
  CHECK_THAT(printed, Catch::Matchers::Contains("key_file = \"/etc/gpmpc/keys/bus.key\""));
  const gpmpc::setup::SystemConfig again = gpmpc::setup::parse_config(printed, "/elsewhere/arm.toml");
  CHECK(again.run.resolved_key_file == config.run.resolved_key_file);
  CHECK(gpmpc::setup::to_toml(gpmpc::setup::builtin_config("planar-joint")).find("key_file") == std::string::npos);
}
