// The loop's own receiver for LCM UDP multicast states. LCM 1.3.1's udpm
// provider reads its socket in a thread of its own and hands each message
// to the handling thread through a pipe: every state costs two wake-ups in
// series before the loop sees it. UdpmReceiver is a socket of its own,
// bound and joined like LCM's (SO_REUSEADDR, so that LCM, lcm-spy and
// lcm-logger on the same group still hear everything), that the loop's
// thread polls and reads itself: one wake-up, and the kernel's receive
// stamp with each datagram. LCM still publishes.
//
// It understands LCM's wire format for small messages (LC02: magic,
// sequence number, channel name, payload); fragments of messages too big
// for one datagram (LC03) are counted and dropped, as no arm state comes
// near that size.
#pragma once

#include <netinet/in.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace gpmpc::daemon {

// An LCM udpm URL's multicast group and port, and the receive buffer it
// asks for (0: LCM's own choice, 2 MiB or the kernel's limit).
struct UdpmAddress {
  in_addr group{};
  std::uint16_t port = 0;  // host order
  int recv_buf_size = 0;
};

// The address of a udpm URL ("udpm://239.255.76.67:7667?ttl=0"; an empty
// network part is LCM's default group and port), or nothing for another
// provider (memq://, file://) or a form this reader does not follow, which
// then stays with LCM's own receive path.
std::optional<UdpmAddress> parse_udpm_url(std::string_view url);

// One datagram in LCM's wire format.
struct LcmDatagram {
  enum class Kind : std::int8_t { kMessage, kFragment, kNotLcm };
  Kind kind = Kind::kNotLcm;
  std::uint32_t sequence = 0;  // the sender's message counter
  std::string_view channel;    // kMessage only
  const std::uint8_t* payload = nullptr;
  int payload_size = 0;
};

// Reads a datagram without copying it; the views point into `data`.
LcmDatagram parse_lcm_datagram(const std::uint8_t* data, std::size_t size) noexcept;

struct UdpmReceiverCounters {
  std::int64_t datagrams = 0;       // read from the socket
  std::int64_t states = 0;          // messages on the state channel, handed to the loop
  std::int64_t other_channels = 0;  // messages on other channels (the loop's own command and status among them)
  std::int64_t fragments = 0;       // LC03 fragments, dropped
  std::int64_t not_lcm = 0;         // too short, a wrong magic, or a channel name without its end
};

class UdpmReceiver {
 public:
  // Called for each message on the channel: its payload, and when the
  // kernel received the datagram, on CLOCK_MONOTONIC (0 when the kernel
  // gave no stamp).
  using StateHandler = void (*)(void* user, const std::uint8_t* payload, int size, std::int64_t kernel_receive_ns);

  // Opens, binds and joins; throws std::runtime_error naming the step that
  // failed.
  UdpmReceiver(const UdpmAddress& address, std::string channel, StateHandler handler, void* user);
  ~UdpmReceiver();
  UdpmReceiver(const UdpmReceiver&) = delete;
  UdpmReceiver& operator=(const UdpmReceiver&) = delete;

  int file_descriptor() const noexcept { return socket_; }

  // Reads the datagrams already waiting, without blocking, at most
  // max_datagrams of them; returns how many were read. Allocation-free.
  int drain(int max_datagrams) noexcept;

  const UdpmReceiverCounters& counters() const noexcept { return counters_; }
  // The kernel's receive buffer as granted, bytes.
  int receive_buffer_bytes() const noexcept { return receive_buffer_bytes_; }

 private:
  int socket_ = -1;
  std::string channel_;
  StateHandler handler_;
  void* user_;
  UdpmReceiverCounters counters_;
  int receive_buffer_bytes_ = 0;
  // The largest UDP payload fits; zeroed at construction (value-initialised),
  // so that its pages are resident before the loop runs.
  std::array<std::uint8_t, 65536> buffer_{};
};

}  // namespace gpmpc::daemon
