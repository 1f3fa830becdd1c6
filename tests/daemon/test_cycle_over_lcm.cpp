// The daemon's whole cycle on real LCM UDP multicast, inside tools/lcm-netns
// (CMake runs this program there): a sender thread publishes states, the
// state-triggered runner receives, validates, steps, encodes and publishes
// the command and the status. Allocations, operator new and the C heap
// (support/c_heap_counter.cpp; only operator new under AddressSanitizer),
// are counted on the loop's thread only: LCM's own receive thread is not
// the control loop's.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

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

}  // namespace

TEST_CASE("the whole cycle over LCM allocates nothing: receive, validate, step, encode, publish, status",
          "[daemon][alloc]") {
  if (!in_private_network_namespace()) {
    gpmpc::test::skip_test("needs a private network namespace (tools/lcm-netns)");
    return;
  }
  const gpmpc::setup::SystemConfig config = gpmpc::setup::builtin_config("planar-joint");
  LcmPort port(kUrl);
  MonotonicClock clock;
  ControlLoop loop(config, gpmpc::core::make_skill_controller(config.skill), port, clock, LoopOptions{});
  port.subscribe_states(config.run.state_channel, loop);
  loop.warm_up();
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
}
