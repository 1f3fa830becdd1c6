// The control loop's LCM side: one lcm::LCM instance, which publishes
// pre-encoded payloads with the raw publish, and the state subscription.
// States take one of two paths to ControlLoop::on_state_message, undecoded
// (so that a bad message is counted rather than dropped, and no
// std::string is built per message):
//   - own socket (the default on a udpm URL): UdpmReceiver, read by the
//     loop's thread itself, one wake-up per state and the kernel's stamp;
//     LCM then never starts its receive thread;
//   - LCM (memq://, file://, or when asked): a raw C handler on LCM's own
//     receive path, its thread handing each message over through a pipe.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/daemon/udpm_receiver.hpp"

namespace gpmpc::daemon {

enum class StateReceivePath : std::int8_t { kOwnSocket, kLcm };

const char* to_string(StateReceivePath path) noexcept;

class LcmPort final : public MessageSink {
 public:
  // Throws std::runtime_error if LCM cannot be set up for the URL. A URL
  // the own socket cannot serve (not udpm) takes LCM's path whatever is
  // asked.
  explicit LcmPort(const std::string& url, StateReceivePath wanted = StateReceivePath::kOwnSocket);
  ~LcmPort() override;
  LcmPort(const LcmPort&) = delete;
  LcmPort& operator=(const LcmPort&) = delete;

  // Throws std::runtime_error if the subscription or the socket fails.
  void subscribe_states(const std::string& channel, ControlLoop& loop);

  void publish(const std::string& channel, const void* data, int size) noexcept override;

  // LCM's path: messages its receive thread may queue for the loop on the
  // state channel (a second of a 10 kHz flood).
  static constexpr int kStateQueueCapacity = 10000;

  // Handles the messages already waiting, without blocking, at most
  // max_messages of them; returns how many were handled (on the own
  // socket: datagrams read, whatever their channel).
  int drain(int max_messages = 1000) noexcept;

  // The descriptor to poll for waiting states (after subscribe_states).
  int file_descriptor() noexcept;
  lcm::LCM& lcm() noexcept { return lcm_; }

  StateReceivePath receive_path() const noexcept { return path_; }
  // The own socket (its counters, its buffer); null on LCM's path.
  const UdpmReceiver* socket() const noexcept { return receiver_.get(); }

 private:
  lcm::LCM lcm_;
  std::optional<UdpmAddress> address_;
  StateReceivePath path_;
  lcm_subscription_t* subscription_ = nullptr;
  std::unique_ptr<UdpmReceiver> receiver_;
};

}  // namespace gpmpc::daemon
