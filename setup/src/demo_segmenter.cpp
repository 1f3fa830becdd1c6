// The segmentation rules of demo_segmenter.hpp.
#include "gpmpc/setup/demo_segmenter.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace gpmpc::setup {

namespace {

constexpr double kMicrosPerSecond = 1e6;  // dividing gives 0.2 for 200000 µs, multiplying by 1e-6 does not

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("gpmpc-record: " + what);
}

}  // namespace

const char* to_string(DemoEnd end) {
  switch (end) {
    case DemoEnd::kRest: return "rest";
    case DemoEnd::kSignal: return "signal";
    case DemoEnd::kSessionChange: return "new arm session";
    case DemoEnd::kGap: return "gap in the states";
    case DemoEnd::kTimeBackwards: return "seq or utime went back";
    case DemoEnd::kRecordingEnd: return "end of recording";
  }
  return "unknown";
}

double Demonstration::duration_s() const {
  if (samples.empty()) return 0.0;
  return static_cast<double>(samples.back().utime - samples.front().utime) / kMicrosPerSecond;
}

DemoSegmenter::DemoSegmenter(const SegmenterSettings& settings) : settings_(settings) {
  require(std::isfinite(settings.rest_velocity_radps) && settings.rest_velocity_radps > 0.0,
          "--rest-velocity must be a positive number of rad/s");
  require(std::isfinite(settings.rest_time_s) && settings.rest_time_s >= 0.0,
          "--rest-time must be a number of seconds >= 0");
  require(std::isfinite(settings.gap_s) && settings.gap_s > 0.0, "--gap must be a positive number of seconds");
  require(std::isfinite(settings.min_duration_s) && settings.min_duration_s >= 0.0,
          "--min-duration must be a number of seconds >= 0");
}

bool DemoSegmenter::moving(const arm_state_t& state) const {
  for (int j = 0; j < state.num_joints; ++j)
    if (std::abs(state.qd[j]) > settings_.rest_velocity_radps) return true;
  return false;
}

DemoSample DemoSegmenter::sample_of(const arm_state_t& state) {
  DemoSample sample;
  sample.utime = state.utime;
  sample.seq = state.seq;
  for (int j = 0; j < state.num_joints; ++j) sample.q[static_cast<std::size_t>(j)] = state.q[j];
  return sample;
}

void DemoSegmenter::feed(const arm_state_t& state, double receive_s) {
  ++counts_.states;
  bool well_formed = state.num_joints >= 1 && state.num_joints <= protocol::kMaxJoints;
  for (int j = 0; well_formed && j < state.num_joints; ++j)
    well_formed = std::isfinite(state.q[j]) && std::isfinite(state.qd[j]);
  if (well_formed && has_last_ && state.session_id == last_session_ && state.num_joints != last_num_joints_)
    well_formed = false;
  if (!well_formed) {
    ++counts_.malformed;
    return;
  }

  if (has_last_) {
    if (state.session_id != last_session_) {
      ++counts_.session_changes;
      end_demo(DemoEnd::kSessionChange);
      reset_stream();
    } else if (state.seq == last_seq_) {
      ++counts_.resends;
      last_receive_s_ = receive_s;
      return;
    } else if (state.seq < last_seq_ || state.utime <= last_utime_) {
      ++counts_.time_backwards;
      end_demo(DemoEnd::kTimeBackwards);
      reset_stream();
    } else if (static_cast<double>(state.utime - last_utime_) / kMicrosPerSecond > settings_.gap_s ||
               receive_s - last_receive_s_ > settings_.gap_s) {
      ++counts_.gaps;
      end_demo(DemoEnd::kGap);
      reset_stream();
    }
  }
  has_last_ = true;
  last_session_ = state.session_id;
  last_seq_ = state.seq;
  last_utime_ = state.utime;
  last_num_joints_ = state.num_joints;
  last_receive_s_ = receive_s;

  const DemoSample sample = sample_of(state);
  if (settings_.mode == SegmentMode::kSignal) {
    if (!recording_ && start_requested_) {
      start_requested_ = false;
      recording_ = true;
      current_ = Demonstration{};
      current_.session_id = state.session_id;
      current_.num_joints = state.num_joints;
    }
    if (recording_) current_.samples.push_back(sample);
    return;
  }

  const bool is_moving = moving(state);
  if (!recording_) {
    if (!is_moving) {
      pre_roll_ = sample;
      has_pre_roll_ = true;
      return;
    }
    recording_ = true;
    current_ = Demonstration{};
    current_.session_id = state.session_id;
    current_.num_joints = state.num_joints;
    if (has_pre_roll_) current_.samples.push_back(pre_roll_);
    has_pre_roll_ = false;
    current_.samples.push_back(sample);
    rest_start_ = -1;
    return;
  }
  current_.samples.push_back(sample);
  if (is_moving) {
    rest_start_ = -1;
    return;
  }
  if (rest_start_ < 0) rest_start_ = static_cast<long>(current_.samples.size()) - 1;
  const auto& first_at_rest = current_.samples[static_cast<std::size_t>(rest_start_)];
  if (static_cast<double>(sample.utime - first_at_rest.utime) / kMicrosPerSecond >= settings_.rest_time_s) {
    end_demo(DemoEnd::kRest);
    pre_roll_ = sample;
    has_pre_roll_ = true;
  }
}

void DemoSegmenter::poll(double now_s) {
  if (has_last_ && now_s - last_receive_s_ > settings_.gap_s) {
    if (recording_) ++counts_.gaps;
    end_demo(DemoEnd::kGap);
    reset_stream();
  }
}

void DemoSegmenter::start() {
  if (settings_.mode == SegmentMode::kSignal && !recording_) start_requested_ = true;
}

void DemoSegmenter::stop() {
  if (settings_.mode != SegmentMode::kSignal) return;
  start_requested_ = false;
  end_demo(DemoEnd::kSignal);
}

void DemoSegmenter::toggle() {
  if (started())
    stop();
  else
    start();
}

void DemoSegmenter::finish() { end_demo(DemoEnd::kRecordingEnd); }

void DemoSegmenter::end_demo(DemoEnd why) {
  if (!recording_) return;
  recording_ = false;
  start_requested_ = false;
  if (settings_.mode == SegmentMode::kRest && rest_start_ >= 0)
    current_.samples.resize(static_cast<std::size_t>(rest_start_) + 1);
  rest_start_ = -1;
  current_.end = why;
  current_.kept = current_.samples.size() >= 2 && current_.duration_s() >= settings_.min_duration_s;
  ended_.push_back(std::move(current_));
  current_ = Demonstration{};
}

void DemoSegmenter::reset_stream() {
  has_last_ = false;
  has_pre_roll_ = false;
}

std::vector<Demonstration> DemoSegmenter::take_ended() {
  std::vector<Demonstration> out;
  out.swap(ended_);
  return out;
}

}  // namespace gpmpc::setup
