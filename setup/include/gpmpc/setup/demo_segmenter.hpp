// Cuts a stream of arm states into demonstrations, for gpmpc-record
// (tools/record/README.md). A pure class: it is fed the decoded states
// with their receive times, told of the start/stop signal and of time
// passing, and hands back each demonstration once it has ended; it does
// no I/O, so every rule can be tested on made-up sequences.
//
// Two ways to start and stop a demonstration:
//   - kRest (default): the arm at rest separates demonstrations. One
//     starts when any |q̇| exceeds rest_velocity_radps, with the last
//     sample at rest before it (so it starts at rest), and ends once every
//     |q̇| has stayed at or below it for rest_time_s of the states' own
//     utime; the demonstration then ends at the first sample of that rest.
//   - kSignal: start() and stop() by hand (gpmpc-record's SIGUSR1); a
//     demonstration holds the states that arrive between the two.
// In either mode a demonstration also ends, keeping what it has, at a new
// arm session (session_id changes), a gap in the states (the sender's
// utime or the receive time jumps by more than gap_s, or poll() finds no
// state for that long), and a seq or utime that does not advance (a seq
// repeated is a re-send and ignored; one going back, or a utime not
// increasing, is a restarted stream). In kSignal mode the recorder then
// waits for the next start(). In kRest mode a demonstration ended this way
// also ends at the first sample of a rest it was in.
//
// A demonstration is kept if it has at least two samples and lasts at
// least min_duration_s; either way it is handed back, marked.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "gpmpc/arm_state_t.hpp"
#include "gpmpc/lcm/protocol.hpp"

namespace gpmpc::setup {

enum class SegmentMode { kRest, kSignal };

struct SegmenterSettings {
  SegmentMode mode = SegmentMode::kRest;
  double rest_velocity_radps = 0.05;  // at rest: every |q̇| at or below this
  double rest_time_s = 0.5;           // of utime at rest that ends a demonstration
  double gap_s = 1.0;                 // longer without a state (utime or receive time) ends one
  double min_duration_s = 0.2;        // shorter demonstrations are dropped
};

// Why a demonstration ended.
enum class DemoEnd { kRest, kSignal, kSessionChange, kGap, kTimeBackwards, kRecordingEnd };
const char* to_string(DemoEnd end);

struct DemoSample {
  std::int64_t utime = 0;  // the state's, µs
  std::int64_t seq = 0;
  std::array<double, protocol::kMaxJoints> q{};  // rad; the first num_joints are used
};

struct Demonstration {
  std::int64_t session_id = 0;  // the arm session it was recorded in
  int num_joints = 0;
  std::vector<DemoSample> samples;
  DemoEnd end = DemoEnd::kRecordingEnd;
  bool kept = false;  // ≥ 2 samples and ≥ min_duration_s

  // Seconds from the first sample's utime to the last's (0 when empty).
  double duration_s() const;
};

// States fed but not part of any demonstration's timing, by cause.
struct SegmenterCounts {
  std::int64_t states = 0;     // every state fed
  std::int64_t resends = 0;    // the same seq again (a lock-step re-send), ignored
  std::int64_t malformed = 0;  // num_joints outside 1..8 or changing within a session, non-finite q or q̇
  std::int64_t session_changes = 0;
  std::int64_t gaps = 0;
  std::int64_t time_backwards = 0;
};

class DemoSegmenter {
 public:
  // Throws std::invalid_argument for a non-finite or negative setting, or
  // a rest velocity or gap that is not positive.
  explicit DemoSegmenter(const SegmenterSettings& settings);

  // One decoded state, received at receive_s (any monotonic clock, s).
  void feed(const arm_state_t& state, double receive_s);

  // Time passing without states: a demonstration in progress ends once no
  // state came for longer than gap_s.
  void poll(double now_s);

  // kSignal mode: start a demonstration with the next state, stop the one
  // in progress. toggle() does whichever applies (SIGUSR1). No effect in
  // kRest mode.
  void start();
  void stop();
  void toggle();

  // The end of the recording: the demonstration in progress ends.
  void finish();

  bool recording() const { return recording_; }
  // kSignal: started (recording, or to record from the next state).
  bool started() const { return recording_ || start_requested_; }
  const SegmenterCounts& counts() const { return counts_; }

  // The demonstrations that ended since the last call, in order.
  std::vector<Demonstration> take_ended();

 private:
  bool moving(const arm_state_t& state) const;
  void end_demo(DemoEnd why);
  void reset_stream();
  static DemoSample sample_of(const arm_state_t& state);

  SegmenterSettings settings_;
  SegmenterCounts counts_;

  // The stream: the last state accepted from it.
  bool has_last_ = false;
  std::int64_t last_session_ = 0;
  std::int64_t last_seq_ = 0;
  std::int64_t last_utime_ = 0;
  int last_num_joints_ = 0;
  double last_receive_s_ = 0.0;

  // kRest: the last sample at rest while not recording.
  bool has_pre_roll_ = false;
  DemoSample pre_roll_;

  bool recording_ = false;
  bool start_requested_ = false;  // kSignal: start with the next state
  Demonstration current_;
  // kRest: the index in current_.samples of the first sample of the rest
  // the arm is in, or -1 while it moves.
  long rest_start_ = -1;

  std::vector<Demonstration> ended_;
};

}  // namespace gpmpc::setup
