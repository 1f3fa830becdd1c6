#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "gpmpc/daemon/compute_statistics.hpp"
#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/daemon/log_ring.hpp"
#include "gpmpc/daemon/release_schedule.hpp"
#include "support/allocation_counter.hpp"

using namespace gpmpc::daemon;
using gpmpc::core::LatencyHistogram;

TEST_CASE("release points: drift-free, missed ones counted, re-anchored without a burst", "[daemon]") {
  ReleaseSchedule s(10, 100);
  CHECK(s.advance(103) == 0);  // step released at 100 ended at 103
  CHECK(s.next_release_ns() == 110);
  CHECK(s.advance(110) == 0);
  CHECK(s.next_release_ns() == 120);
  // The step released at 120 ended at 145: 130 and 140 were missed.
  CHECK(s.advance(145) == 2);
  CHECK(s.next_release_ns() == 145);  // the late step runs now ...
  CHECK(s.advance(146) == 0);
  CHECK(s.next_release_ns() == 155);  // ... and the next a full period later
  CHECK(s.advance(166) == 1);
  CHECK(s.missed_total() == 3);
}

TEST_CASE("latency histogram: whole-run percentiles in 1 us bins, overflow kept, no allocation", "[daemon]") {
  LatencyHistogram h(1000);
  CHECK(h.count() == 0);
  CHECK(std::isnan(h.percentile_us(50)));
  CHECK(std::isnan(h.max_us()));
  std::int64_t allocations = 0;
  {
    gpmpc::test::NoAllocationGuard guard;
    // 1 … 100 µs, each once, then one far past the range and one negative.
    for (int i = 1; i <= 100; ++i) h.record(i - 0.5);
    h.record(5000.25);
    h.record(-3.0);
    allocations = guard.stop();
  }
  CHECK(allocations == 0);
  CHECK(h.count() == 102);
  // Rank ceil(0.5 · 102) = 51: the sample 49.5 (after the -3 clamped to 0), in bin [49, 50).
  CHECK(h.percentile_us(50) == 50.0);
  CHECK(h.percentile_us(99) == 100.0);     // rank 101: the sample 99.5
  CHECK(h.percentile_us(100) == 5000.25);  // the overflow sample: its exact value
  CHECK(h.max_us() == 5000.25);
  CHECK(h.percentile_us(0) == 1.0);  // rank 1: the clamped 0
  CHECK(h.mean_us() == Approx((50.0 * 100 + 5000.25) / 102));
}

TEST_CASE("compute statistics: window percentiles and whole-run moments", "[daemon]") {
  ComputeStatistics s;
  CHECK(s.window().steps == 0);
  for (int i = 1; i <= 100; ++i) s.add(static_cast<double>(101 - i));  // 100 .. 1
  auto w = s.window();
  CHECK(w.steps == 100);
  CHECK(w.p50_us == 50.0);
  CHECK(w.p99_us == 99.0);
  CHECK(w.max_us == 100.0);
  CHECK(s.min_us() == 1.0);
  CHECK(s.mean_us() == Approx(50.5));
  CHECK(s.stdev_us() == Approx(29.011491975882016));
  // The window forgets: after kWindowSteps samples of 7, only 7 is left.
  std::int64_t allocations = 0;
  for (int i = 0; i < ComputeStatistics::kWindowSteps; ++i) {
    gpmpc::test::NoAllocationGuard guard;
    s.add(7.0);
    w = s.window();
    allocations += guard.stop();
  }
  CHECK(allocations == 0);
  CHECK(w.steps == ComputeStatistics::kWindowSteps);
  CHECK(w.p50_us == 7.0);
  CHECK(w.max_us == 7.0);
  CHECK(s.max_us() == 100.0);
}

TEST_CASE("log ring: FIFO, drops and counts when full, one producer and one consumer thread", "[daemon]") {
  LogRing ring;
  LogRecord r;
  for (std::size_t i = 0; i < LogRing::kCapacity; ++i) {
    r.a = static_cast<std::int64_t>(i);
    REQUIRE(ring.push(r));
  }
  CHECK_FALSE(ring.push(r));
  CHECK(ring.dropped() == 1);
  LogRecord out;
  REQUIRE(ring.pop(out));
  CHECK(out.a == 0);
  while (ring.pop(out)) {
  }
  CHECK(out.a == static_cast<std::int64_t>(LogRing::kCapacity) - 1);

  // Threads: each record is pushed once, whatever push() answers. Before
  // the consumer starts, the ring fills and the rest of the first batch is
  // dropped, so drops are sure to happen.
  LogRing shared;
  constexpr std::int64_t kBeforeConsumer = static_cast<std::int64_t>(LogRing::kCapacity) + 500;
  constexpr std::int64_t kAttempts = 100000;
  std::vector<std::int64_t> accepted, received;
  accepted.reserve(kAttempts);
  received.reserve(kAttempts);
  std::int64_t a = 0;
  for (; a < kBeforeConsumer; ++a) {
    r.a = a;
    if (shared.push(r)) accepted.push_back(a);
  }
  CHECK(accepted.size() == LogRing::kCapacity);
  CHECK(shared.dropped() == 500);
  std::atomic<bool> done{false};
  std::thread consumer([&] {
    LogRecord c;
    for (;;) {
      // Read the flag before draining: once it is set every push is visible.
      const bool last_round = done.load(std::memory_order_acquire);
      while (shared.pop(c)) received.push_back(c.a);
      if (last_round) break;
    }
  });
  for (; a < kAttempts; ++a) {
    r.a = a;
    if (shared.push(r)) accepted.push_back(a);
  }
  done.store(true, std::memory_order_release);
  consumer.join();
  CHECK(received == accepted);  // every accepted record, once, in order
  CHECK(static_cast<std::int64_t>(accepted.size()) + shared.dropped() == kAttempts);
}
