// The own state socket's parsers: LCM udpm URLs and LCM's datagram format.
// The socket itself is tested over real multicast in test_cycle_over_lcm.
#include <catch2/catch.hpp>

#include <arpa/inet.h>

#include <cstdint>
#include <string>
#include <vector>

#include "gpmpc/daemon/lcm_port.hpp"
#include "gpmpc/daemon/udpm_receiver.hpp"

using gpmpc::daemon::LcmDatagram;
using gpmpc::daemon::parse_lcm_datagram;
using gpmpc::daemon::parse_udpm_url;

namespace {

std::string group_of(const gpmpc::daemon::UdpmAddress& a) {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &a.group, text, sizeof text);
  return text;
}

// A datagram as LCM 1.3.1 sends a small message: "LC02", the sequence
// number (big-endian), the channel and its NUL, the payload.
std::vector<std::uint8_t> short_datagram(std::uint32_t sequence, const std::string& channel,
                                         const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> d = {'L', 'C', '0', '2'};
  for (int shift = 24; shift >= 0; shift -= 8) d.push_back(static_cast<std::uint8_t>(sequence >> shift));
  d.insert(d.end(), channel.begin(), channel.end());
  d.push_back(0);
  d.insert(d.end(), payload.begin(), payload.end());
  return d;
}

}  // namespace

TEST_CASE("udpm URLs: group, port and receive buffer, as LCM reads them", "[daemon]") {
  const auto plain = parse_udpm_url("udpm://239.255.76.67:7667?ttl=0");
  REQUIRE(plain);
  CHECK(group_of(*plain) == "239.255.76.67");
  CHECK(plain->port == 7667);
  CHECK(plain->recv_buf_size == 0);

  const auto sized = parse_udpm_url("udpm://239.1.2.3:9000?ttl=1&recv_buf_size=65536");
  REQUIRE(sized);
  CHECK(group_of(*sized) == "239.1.2.3");
  CHECK(sized->port == 9000);
  CHECK(sized->recv_buf_size == 65536);

  // An empty network part is LCM's default group and port.
  const auto defaults = parse_udpm_url("udpm://");
  REQUIRE(defaults);
  CHECK(group_of(*defaults) == "239.255.76.67");
  CHECK(defaults->port == 7667);

  // Other providers and forms this reader does not follow stay with LCM.
  CHECK_FALSE(parse_udpm_url("memq://"));
  CHECK_FALSE(parse_udpm_url("file:///tmp/log?mode=r"));
  CHECK_FALSE(parse_udpm_url("udpm://239.255.76.67"));  // no port
  CHECK_FALSE(parse_udpm_url("udpm://239.255.76.67:0"));
  CHECK_FALSE(parse_udpm_url("udpm://239.255.76.67:70000"));
  CHECK_FALSE(parse_udpm_url("udpm://not-an-address:7667"));
  CHECK_FALSE(parse_udpm_url("udpm://239.255.76.67:7667?recv_buf_size=big"));
}

TEST_CASE("LCM datagrams: a whole message is split into channel and payload without copying", "[daemon]") {
  const std::vector<std::uint8_t> payload = {1, 2, 3, 0, 5};
  const auto bytes = short_datagram(0x01020304, "ARM_STATE", payload);
  const LcmDatagram d = parse_lcm_datagram(bytes.data(), bytes.size());
  REQUIRE(d.kind == LcmDatagram::Kind::kMessage);
  CHECK(d.sequence == 0x01020304);
  CHECK(d.channel == "ARM_STATE");
  CHECK(d.payload == bytes.data() + 8 + 10);
  REQUIRE(d.payload_size == 5);
  CHECK(std::vector<std::uint8_t>(d.payload, d.payload + d.payload_size) == payload);

  // An empty payload is a message (the state validator refuses it).
  const auto empty = short_datagram(7, "S", {});
  const LcmDatagram e = parse_lcm_datagram(empty.data(), empty.size());
  REQUIRE(e.kind == LcmDatagram::Kind::kMessage);
  CHECK(e.payload_size == 0);

  // The longest channel LCM allows, 63 bytes.
  const auto longest = short_datagram(1, std::string(63, 'c'), payload);
  CHECK(parse_lcm_datagram(longest.data(), longest.size()).channel.size() == 63);
}

TEST_CASE("LCM datagrams: fragments, other magics, short and unterminated ones are not messages", "[daemon]") {
  auto fragment = short_datagram(1, "ARM_STATE", {1, 2});
  fragment[3] = '3';  // "LC03"
  CHECK(parse_lcm_datagram(fragment.data(), fragment.size()).kind == LcmDatagram::Kind::kFragment);

  auto wrong = short_datagram(1, "ARM_STATE", {1, 2});
  wrong[0] = 'X';
  CHECK(parse_lcm_datagram(wrong.data(), wrong.size()).kind == LcmDatagram::Kind::kNotLcm);

  const auto whole = short_datagram(1, "ARM_STATE", {});
  for (std::size_t size = 0; size < whole.size(); ++size) {
    CAPTURE(size);  // every truncation, down to nothing, is refused
    CHECK(parse_lcm_datagram(whole.data(), size).kind == LcmDatagram::Kind::kNotLcm);
  }

  // A channel longer than LCM's 63 bytes, though terminated.
  const auto too_long = short_datagram(1, std::string(64, 'c'), {1});
  CHECK(parse_lcm_datagram(too_long.data(), too_long.size()).kind == LcmDatagram::Kind::kNotLcm);
}

TEST_CASE("LcmPort takes states through LCM on a URL that is not udpm, whatever is asked", "[daemon]") {
  gpmpc::daemon::LcmPort memq("memq://", gpmpc::daemon::StateReceivePath::kOwnSocket);
  CHECK(memq.receive_path() == gpmpc::daemon::StateReceivePath::kLcm);
  CHECK(memq.socket() == nullptr);
}
