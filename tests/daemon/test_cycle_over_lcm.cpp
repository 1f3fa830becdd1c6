// The daemon's whole cycle on real LCM UDP multicast, inside tools/lcm-netns
// (CMake runs this program there): a sender thread publishes states, the
// state-triggered runner receives, validates, steps, encodes and publishes
// the command and the status, on both state receive paths (the loop's own
// socket, and LCM's). Allocations, operator new and the C heap
// (support/c_heap_counter.cpp; only operator new under AddressSanitizer),
// are counted on the loop's thread only: LCM's own receive thread, on its
// path, is not the control loop's.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/daemon/clock.hpp"
#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/daemon/lcm_port.hpp"
#include "gpmpc/daemon/run_loop.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "support/allocation_counter.hpp"
#include "support/sanitizers.hpp"
#include "support/skip.hpp"

using namespace gpmpc::daemon;

namespace {

constexpr char kUrl[] = "udpm://239.255.76.67:7667?ttl=0";

bool in_private_network_namespace() {
  const char* flag = std::getenv("GPMPC_IN_LCM_NETNS");
  return flag != nullptr && std::strcmp(flag, "1") == 0;
}

// Publishes `count` planar states from `first_seq`, one every `interval`,
// then stops.
void send_states(std::int64_t first_seq, int count, std::chrono::microseconds interval) {
  lcm::LCM lcm(kUrl);
  gpmpc::arm_state_t s{};
  s.num_joints = 2;
  auto next = std::chrono::steady_clock::now();
  for (int k = 0; k < count; ++k) {
    s.seq = first_seq + k;
    s.utime = s.seq * 10'000;
    s.q[0] = 1.05 + 1e-4 * k;
    s.q[1] = 1.2;
    lcm.publish("ARM_STATE", &s);
    next += interval;
    std::this_thread::sleep_until(next);
  }
}

// The threads of this process (/proc/self/task).
int thread_count() {
  int n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}

struct Received {
  std::vector<std::uint8_t> payload;
  std::int64_t kernel_receive_ns = 0;
  int calls = 0;
};

void on_received(void* user, const std::uint8_t* payload, int size, std::int64_t kernel_receive_ns) {
  auto* r = static_cast<Received*>(user);
  r->payload.assign(payload, payload + size);
  r->kernel_receive_ns = kernel_receive_ns;
  ++r->calls;
}

}  // namespace

TEST_CASE("the own socket hears what LCM publishes, byte for byte, with the kernel's stamp on the loop's clock",
          "[daemon]") {
  if (!in_private_network_namespace()) {
    gpmpc::test::skip_test("needs a private network namespace (tools/lcm-netns)");
    return;
  }
  const auto address = parse_udpm_url(kUrl);
  REQUIRE(address);
  Received received;
  UdpmReceiver receiver(*address, "ARM_STATE", &on_received, &received);
  // A listener of LCM's own on the same group and port still hears
  // everything (SO_REUSEADDR on both).
  lcm::LCM listener(kUrl);
  int heard_by_lcm = 0;
  listener.subscribeFunction(
      "ARM_STATE", +[](const lcm::ReceiveBuffer*, const std::string&, int* n) { ++*n; }, &heard_by_lcm);

  lcm::LCM sender(kUrl);
  gpmpc::arm_state_t s{};
  s.seq = 42;
  s.num_joints = 2;
  s.q[0] = 0.5;
  std::vector<std::uint8_t> encoded(static_cast<std::size_t>(s.getEncodedSize()));
  s.encode(encoded.data(), 0, static_cast<int>(encoded.size()));
  const std::int64_t before_ns = MonotonicClock().now_ns();
  sender.publish("OTHER", &s);
  sender.publish("ARM_STATE", &s);
  // Besides the two, the socket hears LCM's self-test message, which a
  // new receiving LCM instance (the listener's) publishes.
  const auto& counters = receiver.counters();
  for (int attempt = 0; attempt < 200 && (received.calls < 1 || counters.other_channels < 1); ++attempt)
    if (receiver.drain(10) == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const std::int64_t after_ns = MonotonicClock().now_ns();
  CHECK(counters.states == 1);
  CHECK(counters.other_channels >= 1);
  CHECK(counters.datagrams == counters.states + counters.other_channels);
  CHECK(counters.not_lcm == 0);
  REQUIRE(received.calls == 1);
  CHECK(received.payload == encoded);
  // CLOCK_REALTIME's stamp, moved to CLOCK_MONOTONIC, falls between the
  // publish and the read (a little slack for the two clocks' reads).
  CHECK(received.kernel_receive_ns >= before_ns - 1'000'000);
  CHECK(received.kernel_receive_ns <= after_ns + 1'000'000);
  CHECK(receiver.receive_buffer_bytes() > 0);
  for (int attempt = 0; attempt < 100 && heard_by_lcm == 0; ++attempt) listener.handleTimeout(10);
  CHECK(heard_by_lcm == 1);
}

TEST_CASE("the whole cycle over LCM allocates nothing: receive, validate, step, encode, publish, status",
          "[daemon][alloc]") {
  if (!in_private_network_namespace()) {
    gpmpc::test::skip_test("needs a private network namespace (tools/lcm-netns)");
    return;
  }
  const StateReceivePath path = GENERATE(StateReceivePath::kOwnSocket, StateReceivePath::kLcm);
  CAPTURE(to_string(path));
  const gpmpc::setup::SystemConfig config = gpmpc::setup::builtin_config("planar-joint");
  LcmPort port(kUrl, path);
  REQUIRE(port.receive_path() == path);
  MonotonicClock clock;
  ControlLoop loop(config, gpmpc::core::make_skill_controller(config.skill), port, clock, LoopOptions{});
  const int threads_before = thread_count();
  port.subscribe_states(config.run.state_channel, loop);
  loop.warm_up();
  (void)port.file_descriptor();
  // The own socket is read by the loop's thread: LCM starts no receive
  // thread (its states would otherwise cost two wake-ups); LCM's path does.
  CHECK(thread_count() - threads_before == (path == StateReceivePath::kOwnSocket ? 0 : 1));
  gpmpc::core::LatencyHistogram wake_lateness;

  // First messages outside the count: LCM builds its per-channel handler
  // lists when a channel is first seen (the loop's own command and status
  // come back to it too). The loop runs past the sender's end into the
  // hold, so that the counted run also resumes from a hold.
  std::thread warm_sender(send_states, 0, 20, std::chrono::microseconds(2000));
  RunLimits warm_limits;
  warm_limits.max_wall_ns = 300'000'000;
  run_state_triggered(loop, port, clock, warm_limits, wake_lateness);
  warm_sender.join();
  const LoopCounters before = loop.counters();
  REQUIRE(before.controller_steps >= 5);
  REQUIRE(loop.mode() == DaemonMode::kSafeHold);

  // 200 states at 2 ms; the runner answers each (or, when two came while it
  // was busy, the newer) and then, after the sender stops, holds (the
  // watchdog's timed wake-ups).
  std::thread sender(send_states, 1000, 200, std::chrono::microseconds(2000));
  RunLimits limits;
  limits.max_wall_ns = 1'500'000'000;
  std::int64_t allocations = 0;
  {
    gpmpc::test::NoAllocationGuard guard;
    run_state_triggered(loop, port, clock, limits, wake_lateness);
    allocations = guard.stop();
  }
  sender.join();
  const LoopCounters& c = loop.counters();
  const std::int64_t answered = c.controller_steps - before.controller_steps;
  const std::int64_t superseded = c.superseded_states - before.superseded_states;
  CAPTURE(answered, superseded, c.hold_steps, c.watchdog_trips, c.sessions);
  CHECK(allocations == 0);
  // The counter sees LCM's C heap: opening LCM outside the loop, counted.
  if (!gpmpc::test::kUnderAddressSanitizer) {
    gpmpc::test::NoAllocationGuard guard;
    lcm::LCM other(kUrl);
    CHECK(guard.stop() > 0);
  }
  // Every state was stepped on or replaced by a newer one; most were
  // answered by their own step.
  CHECK(answered + superseded == 200);
  CHECK(answered >= 100);
  CHECK(loop.last_command().state_seq == 1199);
  CHECK(loop.mode() == DaemonMode::kSafeHold);
  CHECK(c.hold_steps > 0);
  if (path == StateReceivePath::kOwnSocket) {
    // The loop's own command and status come back to its socket too.
    REQUIRE(port.socket() != nullptr);
    const UdpmReceiverCounters& r = port.socket()->counters();
    CHECK(r.states >= 220);
    CHECK(r.other_channels > 0);
    CHECK(r.not_lcm == 0);
  }
}
