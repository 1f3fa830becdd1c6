// gpmpc-record's segmentation (setup::DemoSegmenter) on made-up state
// sequences: rest / moving / rest again with the pre-roll sample, a new
// arm session, a gap (in utime and in receive time), seq and utime going
// back, lock-step re-sends, the start/stop signal, the minimum duration;
// and the CSV it writes, read back by setup's demonstration reader.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <catch2/catch.hpp>

#include "gpmpc/setup/demo_csv_file.hpp"
#include "gpmpc/setup/demo_segmenter.hpp"
#include "gpmpc/setup/demonstration_readers.hpp"

namespace {

using gpmpc::arm_state_t;
using gpmpc::setup::DemoEnd;
using gpmpc::setup::Demonstration;
using gpmpc::setup::DemoSegmenter;
using gpmpc::setup::SegmenterSettings;
using gpmpc::setup::SegmentMode;

constexpr std::int64_t kPeriodUs = 10000;  // 100 Hz
constexpr std::int64_t kSession = 4711;

// A two-joint stream at 100 Hz; the receive clock follows utime.
struct Stream {
  std::int64_t session = kSession;
  std::int64_t seq = 0;
  double receive_offset_s = 0.0;

  arm_state_t state(double qd1, double q1 = 0.0) const {
    arm_state_t s{};
    s.utime = seq * kPeriodUs;
    s.seq = seq;
    s.num_joints = 2;
    s.q[0] = q1;
    s.q[1] = -q1;
    s.qd[0] = qd1;
    s.qd[1] = 0.0;
    s.session_id = session;
    return s;
  }
  double receive_s() const { return receive_offset_s + static_cast<double>(seq * kPeriodUs) * 1e-6; }

  // Feeds n states of velocity qd1 (q1 = seq / 1000, so each sample says
  // where it came from), advancing seq.
  void feed(DemoSegmenter& segmenter, int n, double qd1) {
    for (int i = 0; i < n; ++i, ++seq) segmenter.feed(state(qd1, static_cast<double>(seq) / 1000.0), receive_s());
  }
};

std::vector<std::int64_t> seqs(const Demonstration& demo) {
  std::vector<std::int64_t> out;
  for (const auto& s : demo.samples) out.push_back(s.seq);
  return out;
}

}  // namespace

TEST_CASE("rest, motion, rest: one demonstration from the last rest sample to the first rest sample", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 10, 0.0);  // seq 0..9 at rest
  CHECK_FALSE(segmenter.recording());
  stream.feed(segmenter, 30, 1.0);  // seq 10..39 moving
  CHECK(segmenter.recording());
  stream.feed(segmenter, 49, 0.01);  // seq 40..88: at rest for 0.48 s of utime
  CHECK(segmenter.recording());
  CHECK(segmenter.take_ended().empty());
  stream.feed(segmenter, 2, 0.01);  // seq 89: 0.49 s; seq 90: 0.50 s at rest, the demo ends
  CHECK_FALSE(segmenter.recording());
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  const Demonstration& demo = ended[0];
  CHECK(demo.end == DemoEnd::kRest);
  CHECK(demo.kept);
  CHECK(demo.session_id == kSession);
  CHECK(demo.num_joints == 2);
  // The pre-roll sample (seq 9, the last at rest), the motion (10..39) and
  // the first sample of the rest (40).
  REQUIRE(demo.samples.size() == 32);
  CHECK(demo.samples.front().seq == 9);
  CHECK(demo.samples.back().seq == 40);
  CHECK(demo.samples.front().q[0] == 0.009);
  CHECK(demo.samples.front().q[1] == -0.009);
  CHECK(demo.duration_s() == Approx(0.31).margin(1e-12));
}

TEST_CASE("the next demonstration's pre-roll is the last rest sample before it moves", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 1, 0.0);    // seq 0
  stream.feed(segmenter, 30, -0.5);  // 1..30
  stream.feed(segmenter, 80, 0.0);   // 31..110: ends the first at seq 81, rests on
  stream.feed(segmenter, 40, 0.2);   // 111..150
  stream.feed(segmenter, 60, 0.0);   // 151..210
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 2);
  CHECK(seqs(ended[0]).front() == 0);
  CHECK(seqs(ended[0]).back() == 31);
  CHECK(seqs(ended[1]).front() == 110);
  CHECK(seqs(ended[1]).back() == 151);
  CHECK(segmenter.counts().states == 211);
}

TEST_CASE("a stream that starts moving has no pre-roll sample", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 20, 1.0);
  stream.feed(segmenter, 51, 0.0);
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].samples.front().seq == 0);
  CHECK(ended[0].samples.back().seq == 20);
}

TEST_CASE("a velocity at the threshold is rest, just above it motion", "[record]") {
  SegmenterSettings settings;
  settings.rest_velocity_radps = 0.05;
  DemoSegmenter segmenter{settings};
  Stream stream;
  stream.feed(segmenter, 30, 0.05);
  CHECK_FALSE(segmenter.recording());
  stream.feed(segmenter, 1, 0.0500001);
  CHECK(segmenter.recording());
  // Joint 2 alone moving also counts.
  DemoSegmenter second{settings};
  arm_state_t s = stream.state(0.0);
  s.qd[1] = -0.06;
  second.feed(s, 0.0);
  CHECK(second.recording());
}

TEST_CASE("a pause shorter than the rest time does not split a demonstration", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 5, 0.0);
  stream.feed(segmenter, 20, 1.0);
  stream.feed(segmenter, 49, 0.0);  // 0.48 s still
  stream.feed(segmenter, 20, 1.0);  // moves again
  stream.feed(segmenter, 51, 0.0);
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(seqs(ended[0]).front() == 4);
  CHECK(seqs(ended[0]).back() == 5 + 20 + 49 + 20);
}

TEST_CASE("a new arm session ends the demonstration in progress", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 3, 0.0);
  stream.feed(segmenter, 40, 1.0);  // seq 3..42
  Stream next;
  next.session = kSession + 1;
  next.receive_offset_s = stream.receive_s();
  next.feed(segmenter, 1, 0.0);  // the new session at rest: its pre-roll
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].end == DemoEnd::kSessionChange);
  CHECK(ended[0].kept);
  CHECK(ended[0].session_id == kSession);
  CHECK(seqs(ended[0]).front() == 2);
  CHECK(seqs(ended[0]).back() == 42);
  CHECK(segmenter.counts().session_changes == 1);
  // The new session records from its own rest sample.
  next.feed(segmenter, 30, 1.0);
  next.feed(segmenter, 51, 0.0);
  ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].session_id == kSession + 1);
  CHECK(ended[0].samples.front().seq == 0);
  CHECK(ended[0].samples.front().utime == 0);
}

TEST_CASE("a gap in utime ends a demonstration, keeping the samples before it", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 2, 0.0);
  stream.feed(segmenter, 40, 1.0);  // 2..41
  stream.seq += 101;                // 1.01 s of utime missing; receive follows
  stream.feed(segmenter, 1, 1.0);
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].end == DemoEnd::kGap);
  CHECK(seqs(ended[0]).back() == 41);
  CHECK(segmenter.counts().gaps == 1);
  // The state after the gap is moving: a demonstration starts with it,
  // without a pre-roll from before the gap.
  CHECK(segmenter.recording());
  stream.feed(segmenter, 51, 0.0);
  ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].samples.front().seq == 143);
}

TEST_CASE("a gap of exactly the limit does not end a demonstration", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 40, 1.0);
  stream.seq += 99;  // the next state 1.00 s after the last
  stream.feed(segmenter, 1, 1.0);
  CHECK(segmenter.take_ended().empty());
  CHECK(segmenter.counts().gaps == 0);
}

TEST_CASE("a silent sender: poll ends the demonstration once no state came for longer than the gap", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 1, 0.0);
  stream.feed(segmenter, 40, 1.0);  // last receive at 0.40 s
  segmenter.poll(1.40);
  CHECK(segmenter.recording());
  segmenter.poll(1.41);
  CHECK_FALSE(segmenter.recording());
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].end == DemoEnd::kGap);
  CHECK(ended[0].samples.size() == 41);
}

TEST_CASE("the receive clock alone can show a gap (a lock-step sender that stalled)", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 40, 1.0);
  stream.receive_offset_s = 2.0;  // utime goes on by one period, the state comes 2 s late
  stream.feed(segmenter, 1, 1.0);
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].end == DemoEnd::kGap);
}

TEST_CASE("re-sends of a state are ignored, and keep the stream alive", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 1, 0.0);
  stream.feed(segmenter, 10, 1.0);  // seq 0..10
  // seq 10 again, every 20 ms for 3 s (a lock-step simulator waiting).
  Stream resend = stream;
  resend.seq = 10;
  for (int i = 1; i <= 150; ++i) segmenter.feed(resend.state(1.0, 0.010), resend.receive_s() + 0.02 * i);
  segmenter.poll(resend.receive_s() + 3.0 + 0.5);
  CHECK(segmenter.recording());
  CHECK(segmenter.counts().resends == 150);
  segmenter.finish();
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].samples.size() == 11);
  CHECK(ended[0].end == DemoEnd::kRecordingEnd);
}

TEST_CASE("seq or utime going back ends a demonstration", "[record]") {
  for (const bool seq_back : {true, false}) {
    CAPTURE(seq_back);
    DemoSegmenter segmenter{SegmenterSettings{}};
    Stream stream;
    stream.feed(segmenter, 1, 0.0);
    stream.feed(segmenter, 40, 1.0);  // 0..40
    arm_state_t s = stream.state(1.0);
    if (seq_back) {
      s.seq = 5;  // utime goes on
    } else {
      s.utime = 40 * kPeriodUs;  // seq goes on, utime stands still
    }
    segmenter.feed(s, stream.receive_s());
    auto ended = segmenter.take_ended();
    REQUIRE(ended.size() == 1);
    CHECK(ended[0].end == DemoEnd::kTimeBackwards);
    CHECK(seqs(ended[0]).back() == 40);
    CHECK(segmenter.counts().time_backwards == 1);
  }
}

TEST_CASE("demonstrations shorter than the minimum duration are dropped, marked", "[record]") {
  SegmenterSettings settings;
  settings.min_duration_s = 0.2;
  DemoSegmenter segmenter{settings};
  Stream stream;
  stream.feed(segmenter, 1, 0.0);   // seq 0
  stream.feed(segmenter, 18, 1.0);  // 1..18; the rest starts at 19: 0.19 s
  stream.feed(segmenter, 60, 0.0);
  stream.feed(segmenter, 19, 1.0);  // from the pre-roll to the first rest sample: 0.20 s
  stream.feed(segmenter, 60, 0.0);
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 2);
  CHECK(ended[0].duration_s() == Approx(0.19).margin(1e-12));
  CHECK_FALSE(ended[0].kept);
  CHECK(ended[1].duration_s() == Approx(0.20).margin(1e-12));
  CHECK(ended[1].kept);
}

TEST_CASE("signal mode: start and stop by hand, rest does not split", "[record]") {
  SegmenterSettings settings;
  settings.mode = SegmentMode::kSignal;
  DemoSegmenter segmenter{settings};
  Stream stream;
  stream.feed(segmenter, 20, 1.0);  // moving but not started: nothing
  CHECK_FALSE(segmenter.recording());
  segmenter.toggle();  // start with the next state
  CHECK(segmenter.started());
  CHECK_FALSE(segmenter.recording());
  stream.feed(segmenter, 10, 0.0);  // seq 20..29 at rest
  CHECK(segmenter.recording());
  stream.feed(segmenter, 30, 1.0);   // 30..59
  stream.feed(segmenter, 100, 0.0);  // 60..159: a second of rest
  CHECK(segmenter.recording());
  segmenter.toggle();  // stop
  CHECK_FALSE(segmenter.recording());
  CHECK_FALSE(segmenter.started());
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].end == DemoEnd::kSignal);
  CHECK(ended[0].kept);
  CHECK(seqs(ended[0]).front() == 20);
  CHECK(seqs(ended[0]).back() == 159);
  stream.feed(segmenter, 10, 1.0);
  CHECK(segmenter.take_ended().empty());
}

TEST_CASE("signal mode: a new session ends the demonstration and waits for the next start", "[record]") {
  SegmenterSettings settings;
  settings.mode = SegmentMode::kSignal;
  DemoSegmenter segmenter{settings};
  Stream stream;
  segmenter.start();
  stream.feed(segmenter, 30, 0.5);
  Stream next;
  next.session = kSession + 7;
  next.feed(segmenter, 30, 0.5);
  CHECK_FALSE(segmenter.recording());
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].end == DemoEnd::kSessionChange);
  CHECK(ended[0].samples.size() == 30);
  segmenter.finish();
  CHECK(segmenter.take_ended().empty());
}

TEST_CASE("the end of the recording keeps a demonstration with two samples, not one", "[record]") {
  SegmenterSettings settings;
  settings.min_duration_s = 0.0;
  for (const int moving : {1, 2}) {
    CAPTURE(moving);
    DemoSegmenter segmenter{settings};
    Stream stream;
    stream.feed(segmenter, moving, 1.0);
    segmenter.finish();
    auto ended = segmenter.take_ended();
    REQUIRE(ended.size() == 1);
    CHECK(ended[0].end == DemoEnd::kRecordingEnd);
    CHECK(ended[0].kept == (moving == 2));
  }
}

TEST_CASE("malformed states are counted and change nothing", "[record]") {
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 1, 0.0);
  arm_state_t s = stream.state(std::nan(""));
  segmenter.feed(s, stream.receive_s());
  s = stream.state(1.0);
  s.num_joints = 9;
  segmenter.feed(s, stream.receive_s());
  s = stream.state(1.0);
  s.num_joints = 3;  // a different joint count within the session
  segmenter.feed(s, stream.receive_s());
  CHECK_FALSE(segmenter.recording());
  CHECK(segmenter.counts().malformed == 3);
}

TEST_CASE("settings that cannot work are refused", "[record]") {
  SegmenterSettings settings;
  settings.rest_velocity_radps = 0.0;
  CHECK_THROWS_AS(DemoSegmenter{settings}, std::invalid_argument);
  settings = SegmenterSettings{};
  settings.gap_s = -1.0;
  CHECK_THROWS_AS(DemoSegmenter{settings}, std::invalid_argument);
  settings = SegmenterSettings{};
  settings.rest_time_s = std::nan("");
  CHECK_THROWS_AS(DemoSegmenter{settings}, std::invalid_argument);
}

TEST_CASE("the CSV written reads back as the demonstrations, times exact", "[record]") {
  const auto folder = std::filesystem::temp_directory_path() / ("gpmpc_record_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(folder);
  const auto path = (folder / "demos.csv").string();
  DemoSegmenter segmenter{SegmenterSettings{}};
  Stream stream;
  stream.feed(segmenter, 3, 0.0);
  stream.feed(segmenter, 50, 1.0);
  stream.feed(segmenter, 60, 0.0);
  stream.feed(segmenter, 25, -1.0);
  stream.feed(segmenter, 60, 0.0);
  auto ended = segmenter.take_ended();
  REQUIRE(ended.size() == 2);
  {
    gpmpc::setup::DemoCsvFile file(path, "ARM_STATE", "2026-01-01T00:00:00Z", false);
    CHECK(file.append(ended[0]) == 0);
    CHECK(file.append(ended[1]) == 1);
    CHECK(file.rows_written() == static_cast<long>(ended[0].samples.size() + ended[1].samples.size()));
    Demonstration three = ended[0];
    three.num_joints = 3;
    CHECK_THROWS_AS(file.append(three), std::runtime_error);
  }
  // Not overwritten without --force; with it, started anew.
  CHECK_THROWS_WITH(gpmpc::setup::DemoCsvFile(path, "ARM_STATE", "now", false),
                    Catch::Contains("exists; give --force"));
  {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    CHECK_THAT(text.str(), Catch::Contains("from channel ARM_STATE, started 2026-01-01T00:00:00Z"));
    CHECK_THAT(text.str(), Catch::Contains("# demo 1: arm session 4711, seq 112..138, ended by rest"));
    CHECK_THAT(text.str(), Catch::Contains("\ndemo,time_s,q1,q2\n# demo 0: arm session 4711, seq 2..53, ended by rest\n"
                                           "0,0.000000,0.002,-0.002\n0,0.010000,0.0030000000000000001,"));
  }
  const gpmpc::core::DemonstrationSet set = gpmpc::setup::read_demonstrations_csv(path, "rad");
  REQUIRE(set.demos.size() == 2);
  for (std::size_t d = 0; d < 2; ++d) {
    const auto& demo = set.demos[d];
    const auto& samples = ended[d].samples;
    REQUIRE(demo.times_s.size() == samples.size());
    REQUIRE(demo.positions.size() == 2);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      CHECK(demo.times_s[i] == static_cast<double>(samples[i].utime - samples[0].utime) / 1e6);
      CHECK(demo.positions[0][i] == samples[i].q[0]);
      CHECK(demo.positions[1][i] == samples[i].q[1]);
    }
  }
  { gpmpc::setup::DemoCsvFile again(path, "ARM_STATE", "now", true); }
  CHECK(std::filesystem::file_size(path) < 200);
  std::filesystem::remove_all(folder);
}
