#include "gpmpc/daemon/udpm_receiver.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>

namespace gpmpc::daemon {
namespace {

// LCM's wire format (lcm/udpm_util.h in LCM 1.3.1): big-endian words.
constexpr std::uint32_t kMagicShort = 0x4c433032;  // "LC02": a whole message
constexpr std::uint32_t kMagicLong = 0x4c433033;   // "LC03": one fragment
constexpr std::size_t kShortHeaderBytes = 8;       // magic, sequence number
constexpr std::size_t kMaxChannelBytes = 63;       // LCM_MAX_CHANNEL_NAME_LENGTH
constexpr char kDefaultNetwork[] = "239.255.76.67:7667";

std::uint32_t big_endian_word(const std::uint8_t* p) noexcept {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
}

std::optional<int> whole_number(std::string_view text) {
  int value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

std::int64_t ns_of(const timespec& t) noexcept {
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

std::runtime_error socket_error(const std::string& step) {
  return std::runtime_error("the state socket: " + step + ": " + std::strerror(errno));
}

}  // namespace

std::optional<UdpmAddress> parse_udpm_url(std::string_view url) {
  constexpr std::string_view kScheme = "udpm://";
  if (url.substr(0, kScheme.size()) != kScheme) return std::nullopt;
  url.remove_prefix(kScheme.size());
  const std::size_t query = url.find('?');
  std::string_view network = url.substr(0, query);
  if (network.empty()) network = kDefaultNetwork;
  // LCM takes "group:port"; without a port it would listen on port 0, which
  // no sender uses, so that form stays with LCM.
  const std::size_t colon = network.find(':');
  if (colon == std::string_view::npos) return std::nullopt;
  UdpmAddress address;
  const std::string group(network.substr(0, colon));
  if (inet_pton(AF_INET, group.c_str(), &address.group) != 1) return std::nullopt;
  const auto port = whole_number(network.substr(colon + 1));
  if (!port || *port <= 0 || *port > 65535) return std::nullopt;
  address.port = static_cast<std::uint16_t>(*port);
  if (query != std::string_view::npos) {
    std::string_view rest = url.substr(query + 1);
    while (!rest.empty()) {
      const std::size_t amp = rest.find('&');
      const std::string_view pair = rest.substr(0, amp);
      rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
      const std::size_t eq = pair.find('=');
      if (pair.substr(0, eq) != "recv_buf_size" || eq == std::string_view::npos) continue;
      const auto size = whole_number(pair.substr(eq + 1));
      if (!size || *size < 0) return std::nullopt;
      address.recv_buf_size = *size;
    }
  }
  return address;
}

LcmDatagram parse_lcm_datagram(const std::uint8_t* data, std::size_t size) noexcept {
  LcmDatagram d;
  if (size < kShortHeaderBytes) return d;
  const std::uint32_t magic = big_endian_word(data);
  if (magic == kMagicLong) {
    d.kind = LcmDatagram::Kind::kFragment;
    return d;
  }
  if (magic != kMagicShort) return d;
  const std::uint8_t* name = data + kShortHeaderBytes;
  const std::size_t room = size - kShortHeaderBytes;
  const void* end = std::memchr(name, '\0', std::min(room, kMaxChannelBytes + 1));
  if (end == nullptr) return d;
  const auto name_size = static_cast<std::size_t>(static_cast<const std::uint8_t*>(end) - name);
  d.kind = LcmDatagram::Kind::kMessage;
  d.sequence = big_endian_word(data + 4);
  d.channel = std::string_view(reinterpret_cast<const char*>(name), name_size);
  d.payload = name + name_size + 1;
  d.payload_size = static_cast<int>(room - name_size - 1);
  return d;
}

UdpmReceiver::UdpmReceiver(const UdpmAddress& address, std::string channel, StateHandler handler, void* user)
    : channel_(std::move(channel)), handler_(handler), user_(user) {
  socket_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (socket_ < 0) throw socket_error("socket");
  try {
    const int on = 1;
    // Other LCM processes on this machine bind the same group and port.
    if (setsockopt(socket_, SOL_SOCKET, SO_REUSEADDR, &on, sizeof on) != 0) throw socket_error("SO_REUSEADDR");
    if (setsockopt(socket_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) != 0) throw socket_error("SO_TIMESTAMPNS");
    // As LCM: 2 MiB (or what the kernel allows), unless the URL asks.
    const int wanted = address.recv_buf_size > 0 ? address.recv_buf_size : 2048 * 1024;
    if (setsockopt(socket_, SOL_SOCKET, SO_RCVBUF, &wanted, sizeof wanted) != 0) throw socket_error("SO_RCVBUF");
    socklen_t length = sizeof receive_buffer_bytes_;
    getsockopt(socket_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes_, &length);
    sockaddr_in bound{};
    bound.sin_family = AF_INET;
    bound.sin_addr.s_addr = htonl(INADDR_ANY);
    bound.sin_port = htons(address.port);
    if (bind(socket_, reinterpret_cast<const sockaddr*>(&bound), sizeof bound) != 0)
      throw socket_error("bind to port " + std::to_string(address.port));
    ip_mreq membership{};
    membership.imr_multiaddr = address.group;
    membership.imr_interface.s_addr = htonl(INADDR_ANY);
    if (setsockopt(socket_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &membership, sizeof membership) != 0)
      throw socket_error("joining the multicast group");
  } catch (...) {
    ::close(socket_);
    throw;
  }
}

UdpmReceiver::~UdpmReceiver() { ::close(socket_); }

int UdpmReceiver::drain(int max_datagrams) noexcept {
  int read = 0;
  while (read < max_datagrams) {
    iovec data{buffer_.data(), buffer_.size()};
    alignas(cmsghdr) std::uint8_t control[CMSG_SPACE(sizeof(timespec))];
    msghdr message{};
    message.msg_iov = &data;
    message.msg_iovlen = 1;
    message.msg_control = control;
    message.msg_controllen = sizeof control;
    const ssize_t size = recvmsg(socket_, &message, MSG_DONTWAIT);
    if (size < 0) {
      if (errno == EINTR) continue;
      break;  // EAGAIN: nothing more waiting
    }
    ++read;
    ++counters_.datagrams;
    const LcmDatagram d = parse_lcm_datagram(buffer_.data(), static_cast<std::size_t>(size));
    if (d.kind == LcmDatagram::Kind::kFragment) {
      ++counters_.fragments;
      continue;
    }
    if (d.kind == LcmDatagram::Kind::kNotLcm) {
      ++counters_.not_lcm;
      continue;
    }
    if (d.channel != channel_) {
      ++counters_.other_channels;
      continue;
    }
    ++counters_.states;
    // The kernel stamps on CLOCK_REALTIME; the loop runs on CLOCK_MONOTONIC.
    std::int64_t kernel_receive_ns = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&message); c != nullptr; c = CMSG_NXTHDR(&message, c)) {
      if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_TIMESTAMPNS) continue;
      timespec stamp{};
      std::memcpy(&stamp, CMSG_DATA(c), sizeof stamp);
      timespec real{}, monotonic{};
      clock_gettime(CLOCK_REALTIME, &real);
      clock_gettime(CLOCK_MONOTONIC, &monotonic);
      kernel_receive_ns = ns_of(monotonic) - (ns_of(real) - ns_of(stamp));
    }
    handler_(user_, d.payload, d.payload_size, kernel_receive_ns);
  }
  return read;
}

}  // namespace gpmpc::daemon
