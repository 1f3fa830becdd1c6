#include "gpmpc/daemon/lcm_port.hpp"

#include <stdexcept>

namespace gpmpc::daemon {
namespace {

void on_lcm_state(const lcm_recv_buf_t* buffer, const char*, void* user) {
  static_cast<ControlLoop*>(user)->on_state_message(buffer->data, static_cast<int>(buffer->data_size));
}

void on_socket_state(void* user, const std::uint8_t* payload, int size, std::int64_t kernel_receive_ns) {
  static_cast<ControlLoop*>(user)->on_state_message(payload, size, kernel_receive_ns);
}

}  // namespace

const char* to_string(StateReceivePath path) noexcept {
  return path == StateReceivePath::kOwnSocket ? "own socket" : "LCM";
}

LcmPort::LcmPort(const std::string& url, StateReceivePath wanted)
    : lcm_(url), address_(parse_udpm_url(url)), path_(address_ ? wanted : StateReceivePath::kLcm) {
  if (!lcm_.good()) throw std::runtime_error("LCM cannot be set up for \"" + url + "\"");
}

LcmPort::~LcmPort() {
  if (subscription_ != nullptr) lcm_unsubscribe(lcm_.getUnderlyingLCM(), subscription_);
}

void LcmPort::subscribe_states(const std::string& channel, ControlLoop& loop) {
  if (subscription_ != nullptr || receiver_) throw std::logic_error("LcmPort: states already subscribed");
  if (path_ == StateReceivePath::kOwnSocket) {
    receiver_ = std::make_unique<UdpmReceiver>(*address_, channel, &on_socket_state, &loop);
    return;
  }
  subscription_ = lcm_subscribe(lcm_.getUnderlyingLCM(), channel.c_str(), &on_lcm_state, &loop);
  if (subscription_ == nullptr) throw std::runtime_error("LCM cannot subscribe to \"" + channel + "\"");
  // LCM's default of 30 queued messages per subscription lets a burst on
  // the state channel (a flood of garbage, or a loop paused for a moment)
  // push the real states out before the loop reads them.
  if (lcm_subscription_set_queue_capacity(subscription_, kStateQueueCapacity) != 0)
    throw std::runtime_error("LCM cannot size the queue of \"" + channel + "\"");
}

void LcmPort::publish(const std::string& channel, const void* data, int size) noexcept {
  lcm_.publish(channel, data, static_cast<unsigned int>(size));
}

int LcmPort::drain(int max_messages) noexcept {
  if (receiver_) return receiver_->drain(max_messages);
  int handled = 0;
  while (handled < max_messages && lcm_.handleTimeout(0) > 0) ++handled;
  return handled;
}

int LcmPort::file_descriptor() noexcept { return receiver_ ? receiver_->file_descriptor() : lcm_.getFileno(); }

}  // namespace gpmpc::daemon
