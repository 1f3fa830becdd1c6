// gpmpc-sim: the simulated arm as a process. Publishes ARM_STATE, answers
// ARM_COMMAND, in realtime (wall-clock paced, with the damped hold) or
// lockstep (one control period per accepted command). sim/README.md
// describes the options and the protocol.
//
// Everything that can fail or allocate happens before the loop: options,
// configuration, the Simulator, LCM, the CSV file.
#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/message_key.hpp"
#include "gpmpc/setup/realtime.hpp"
#include "gpmpc/setup/stop_signals.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/sim/simulator.hpp"

namespace {

namespace sim = gpmpc::sim;

constexpr double kRepublishInterval_s = 0.02;  // lockstep: re-send the waiting state
constexpr int kMaxMessagesPerDrain = 1000;     // bounds one drain of the socket
constexpr int kExitSetupError = 1;
constexpr int kExitConfigError = 2;  // as gpmpc-daemon's
constexpr int kExitGaveUpWaiting = 3;
constexpr int kWakeLatenessRange_us = 100000;  // longer wake-ups share the histogram's overflow bin
constexpr double kMaxReceiveAge_s = 1.0;       // an older kernel timestamp means the wall clock was stepped

std::int64_t monotonic_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

double monotonic_s() noexcept { return 1e-9 * static_cast<double>(monotonic_ns()); }

timespec add_ns(timespec t, std::int64_t ns) noexcept {
  constexpr std::int64_t kBillion = 1000000000;
  const std::int64_t total = static_cast<std::int64_t>(t.tv_nsec) + ns;
  t.tv_sec += static_cast<time_t>(total / kBillion);
  t.tv_nsec = static_cast<long>(total % kBillion);
  return t;
}

double to_s(const timespec& t) noexcept {
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

class LcmStatePublisher final : public sim::StatePublisher {
 public:
  LcmStatePublisher(lcm::LCM& lcm, std::string channel) : lcm_(lcm), channel_(std::move(channel)) {}

  void publish_state(const std::uint8_t* data, int size) noexcept override {
    last_publish_ns_ = monotonic_ns();  // what the per-state timing joins on: right before the send
    if (lcm_.publish(channel_, data, static_cast<unsigned int>(size)) != 0) ++failures_;
  }
  std::int64_t failures() const noexcept { return failures_; }
  std::int64_t last_publish_ns() const noexcept { return last_publish_ns_; }

 private:
  lcm::LCM& lcm_;
  const std::string channel_;  // built once: publish takes a const std::string&
  std::int64_t failures_ = 0;
  std::int64_t last_publish_ns_ = -1;
};

// Per published state, for --timing-csv: when it went out, when its first
// accepted answer arrived and in which substep after it that answer first
// acted. Rows are indexed by seq and reserved at start-up; states past the
// capacity are not kept, only counted.
class StateTimingLog {
 public:
  struct Row {
    std::int64_t publish_ns = -1;
    std::int64_t first_answer_ns = -1;
    std::int64_t applied_substep = -1;
  };

  StateTimingLog(const std::string& path, std::int64_t capacity) : path_(path) {
    if (path.empty()) return;
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) throw gpmpc::core::SetupError("cannot write " + path);
    rows_.resize(static_cast<std::size_t>(capacity));
  }
  ~StateTimingLog() {
    if (file_ != nullptr) std::fclose(file_);
  }
  StateTimingLog(const StateTimingLog&) = delete;
  StateTimingLog& operator=(const StateTimingLog&) = delete;

  bool enabled() const noexcept { return file_ != nullptr; }

  void on_publish(std::int64_t seq, std::int64_t publish_ns) noexcept {
    if (Row* r = row(seq)) {
      r->publish_ns = publish_ns;
      published_ = std::max(published_, seq + 1);
    } else if (enabled()) {
      ++dropped_;
    }
  }
  void on_answer(std::int64_t seq, std::int64_t arrival_ns) noexcept {
    Row* r = row(seq);
    if (r != nullptr && r->first_answer_ns < 0) r->first_answer_ns = arrival_ns;
  }
  void on_applied(const sim::AppliedCommand& applied) noexcept {
    Row* r = row(applied.state_seq);
    if (r != nullptr && r->applied_substep < 0) r->applied_substep = applied.delay_substeps;
  }
  std::int64_t dropped() const noexcept { return dropped_; }

  // At exit: one row per state kept.
  void write() {
    if (file_ == nullptr) return;
    std::fprintf(file_, "seq,publish_ns,first_answer_ns,applied_substep\n");
    for (std::int64_t seq = 0; seq < published_; ++seq) {
      const Row& r = rows_[static_cast<std::size_t>(seq)];
      std::fprintf(file_, "%lld,%lld,%lld,%lld\n", static_cast<long long>(seq), static_cast<long long>(r.publish_ns),
                   static_cast<long long>(r.first_answer_ns), static_cast<long long>(r.applied_substep));
    }
    if (std::fflush(file_) != 0) throw gpmpc::core::SetupError("cannot write " + path_);
  }

 private:
  Row* row(std::int64_t seq) noexcept {
    return seq >= 0 && seq < static_cast<std::int64_t>(rows_.size()) ? &rows_[static_cast<std::size_t>(seq)] : nullptr;
  }

  std::string path_;
  std::FILE* file_ = nullptr;
  std::vector<Row> rows_;
  std::int64_t published_ = 0;  // rows 0 .. published_ - 1 hold states
  std::int64_t dropped_ = 0;
};

struct CommandReceiver {
  sim::Simulator* simulator = nullptr;
  StateTimingLog* timing = nullptr;
};

// The arrival time on CLOCK_MONOTONIC. LCM's UDP provider stamps each
// datagram with the kernel's receive time (SO_TIMESTAMP, wall clock, µs),
// so the age of a message that waited for the next substep's drain is
// known; it is moved onto the monotonic clock by the current offset of the
// two. Without a usable stamp (in the future, or older than a clock step
// would explain), the handling time.
double arrival_s(const lcm::ReceiveBuffer* buffer) noexcept {
  timespec wall{};
  clock_gettime(CLOCK_REALTIME, &wall);
  const double now = monotonic_s();
  const double age_s = to_s(wall) - 1e-6 * static_cast<double>(buffer->recv_utime);
  return age_s >= 0.0 && age_s < kMaxReceiveAge_s ? now - age_s : now;
}

void on_command_message(const lcm::ReceiveBuffer* buffer, const std::string& /*channel*/, CommandReceiver* receiver) {
  const double arrived_s = arrival_s(buffer);
  const sim::CommandVerdict verdict =
      receiver->simulator->on_command(buffer->data, static_cast<int>(buffer->data_size), arrived_s);
  if (verdict == sim::CommandVerdict::kAccepted)
    receiver->timing->on_answer(receiver->simulator->last_accepted_state_seq(), std::llround(arrived_s * 1e9));
}

// Handles what is waiting on the socket, without blocking; bounded.
void drain(lcm::LCM& lcm) {
  for (int n = 0; n < kMaxMessagesPerDrain; ++n) {
    pollfd fd{lcm.getFileno(), POLLIN, 0};
    if (poll(&fd, 1, 0) <= 0 || (fd.revents & POLLIN) == 0) return;
    if (lcm.handle() != 0) return;
  }
}

// One CSV row per published state: t, seq, flags, q, qd, tau (%.17g, so
// two runs compare exactly).
class CsvLog {
 public:
  CsvLog(const std::string& path, int num_joints) : num_joints_(num_joints) {
    if (path.empty()) return;
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) throw gpmpc::core::SetupError("cannot write " + path);
    std::setvbuf(file_, nullptr, _IOFBF, 1 << 20);
    std::fprintf(file_, "t_s,seq,flags");
    for (const char* name : {"q", "qd", "tau"})
      for (int i = 1; i <= num_joints; ++i) std::fprintf(file_, ",%s%d", name, i);
    std::fprintf(file_, "\n");
  }
  ~CsvLog() {
    if (file_ != nullptr) std::fclose(file_);
  }
  CsvLog(const CsvLog&) = delete;
  CsvLog& operator=(const CsvLog&) = delete;

  void write(const gpmpc::arm_state_t& s) noexcept {
    if (file_ == nullptr) return;
    std::fprintf(file_, "%.17g,%lld,%d", static_cast<double>(s.utime) * 1e-6, static_cast<long long>(s.seq),
                 static_cast<int>(s.flags));
    for (const double* values : {s.q, s.qd, s.tau_measured})
      for (int i = 0; i < num_joints_; ++i) std::fprintf(file_, ",%.17g", values[i]);
    std::fprintf(file_, "\n");
  }

 private:
  std::FILE* file_ = nullptr;
  int num_joints_;
};

struct Options {
  std::string config_file;
  std::string builtin = gpmpc::setup::kDefaultBuiltinConfig;
  sim::SimMode mode = sim::SimMode::kRealtime;
  std::string lcm_url, state_channel, command_channel;
  double rate_hz = 0.0;            // 0: 1 / period_s of the skill
  double duration_s = 0.0;         // simulated; 0: until a signal
  double max_wait_s = 10.0;        // lockstep: wall seconds without a command
  double max_rate_hz = 0.0;        // lockstep: at most this many states per wall second; 0: no limit
  double command_timeout_s = 0.0;  // 0: the configuration's
  double hold_damping_nms = -1.0;  // < 0: the configuration's
  int recent_states = 3;
  double lease_timeout_s = 0.5;
  std::string key_file;  // empty: the configuration's
  std::string engine;    // rk4 or ode; empty: the configuration's (rk4)
  std::string log_csv;
  std::string timing_csv;
  std::int64_t timing_capacity = 360000;  // 1 h of states at 100 Hz
  bool verbose = false;
  bool realtime = false;
  int priority = 80;
  int cpu = -1;
};

struct LoopResult {
  bool gave_up = false;
  // Realtime: substep release points passed while the sim was late (each a
  // substep of wall time the simulation did not follow).
  std::int64_t missed_release_points = 0;
  // Realtime: how late after each substep release point the sim woke, µs.
  gpmpc::core::LatencyHistogram wake_lateness{kWakeLatenessRange_us};
};

// Feeds the timing log what the last call changed.
void note_progress(const sim::Simulator& simulator, const LcmStatePublisher& publisher, StateTimingLog& timing,
                   bool published, std::int64_t& last_applied_seq) noexcept {
  if (published) timing.on_publish(simulator.seq(), publisher.last_publish_ns());
  const sim::AppliedCommand& applied = simulator.last_applied_command();
  if (applied.state_seq != last_applied_seq) {
    timing.on_applied(applied);
    last_applied_seq = applied.state_seq;
  }
}

bool duration_reached(const sim::Simulator& simulator, std::int64_t duration_us) {
  return duration_us > 0 && simulator.state().utime >= duration_us;
}

// Wakes at every integration substep, so that a command acts from the
// first substep after it arrives rather than from the next period.
void run_realtime(sim::Simulator& simulator, lcm::LCM& lcm, const LcmStatePublisher& publisher, CsvLog& csv,
                  StateTimingLog& timing, std::int64_t duration_us, bool verbose, LoopResult& result) {
  const double substep_s = simulator.substep_s();
  const auto substep_ns = static_cast<std::int64_t>(std::llround(substep_s * 1e9));
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  simulator.start(to_s(next));
  csv.write(simulator.state());
  std::int64_t last_applied_seq = -1;
  note_progress(simulator, publisher, timing, true, last_applied_seq);
  bool was_holding = false;
  while (gpmpc::setup::stop_signal() == 0 && !duration_reached(simulator, duration_us)) {
    next = add_ns(next, substep_ns);
    int rc = 0;
    do {
      rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    } while (rc == EINTR && gpmpc::setup::stop_signal() == 0);
    if (gpmpc::setup::stop_signal() != 0) break;
    const double late_s = monotonic_s() - to_s(next);
    result.wake_lateness.record(late_s * 1e6);
    // Overrun: count the release points missed and re-anchor; never burst.
    if (late_s > substep_s) {
      result.missed_release_points += static_cast<std::int64_t>(late_s / substep_s);
      clock_gettime(CLOCK_MONOTONIC, &next);
    }
    drain(lcm);
    const bool published = simulator.realtime_substep(monotonic_s());
    note_progress(simulator, publisher, timing, published, last_applied_seq);
    if (!published) continue;
    csv.write(simulator.state());
    if (verbose && simulator.holding() != was_holding)
      spdlog::info("{} at seq {}", simulator.holding() ? "damped hold engaged" : "hold released", simulator.seq());
    was_holding = simulator.holding();
  }
}

// With max_rate_hz > 0 an accepted command waits until 1/max_rate_hz after
// the previous state before the next is integrated and published: the same
// states, only spread out in wall time (so that a recorder such as
// lcm-logger on a loaded machine does not lose a burst).
void run_lockstep(sim::Simulator& simulator, lcm::LCM& lcm, const LcmStatePublisher& publisher, CsvLog& csv,
                  StateTimingLog& timing, std::int64_t duration_us, double max_wait_s, double max_rate_hz,
                  LoopResult& result) {
  const double min_interval_s = max_rate_hz > 0.0 ? 1.0 / max_rate_hz : 0.0;
  double now = monotonic_s();
  simulator.start(now);
  csv.write(simulator.state());
  std::int64_t last_applied_seq = -1;
  note_progress(simulator, publisher, timing, true, last_applied_seq);
  double last_progress = now;
  double last_send = now;
  while (gpmpc::setup::stop_signal() == 0 && !duration_reached(simulator, duration_us)) {
    double wait_s = last_send + kRepublishInterval_s - now;
    if (simulator.command_pending()) wait_s = std::min(wait_s, last_progress + min_interval_s - now);
    const int wait_ms = wait_s > 0.0 ? static_cast<int>(std::ceil(wait_s * 1e3)) : 0;
    pollfd fd{lcm.getFileno(), POLLIN, 0};
    if (poll(&fd, 1, wait_ms) > 0 && (fd.revents & POLLIN) != 0) {
      lcm.handle();
      drain(lcm);
    }
    now = monotonic_s();
    if (now - last_progress >= min_interval_s && simulator.lockstep_step(now)) {
      note_progress(simulator, publisher, timing, true, last_applied_seq);
      csv.write(simulator.state());
      last_progress = last_send = now;
      continue;
    }
    if (now - last_send >= kRepublishInterval_s) {
      simulator.republish();
      last_send = now;
    }
    if (now - last_progress > max_wait_s) {
      result.gave_up = true;
      break;
    }
  }
}

void print_summary(const sim::Simulator& simulator, const LoopResult& loop, const LcmStatePublisher& publisher,
                   const StateTimingLog& timing, const char* stop_reason, gpmpc::core::PlantEngine plant) {
  const auto& c = simulator.counters();
  std::printf("gpmpc-sim summary\n");
  std::printf("  mode: %s\n", sim::to_string(simulator.settings().mode));
  std::printf("  plant: %s\n", gpmpc::core::to_string(plant));
  std::printf("  stopped_by: %s\n", stop_reason);
  std::printf("  simulated_time_s: %.6f\n", simulator.time_s());
  std::printf("  states_published: %lld\n", static_cast<long long>(c.states_published));
  std::printf("  states_republished: %lld\n", static_cast<long long>(c.states_republished));
  std::printf("  publish_failures: %lld\n", static_cast<long long>(publisher.failures()));
  std::printf("  commands_accepted: %lld\n", static_cast<long long>(c.commands_accepted));
  std::printf("  last_accepted_state_seq: %lld\n", static_cast<long long>(simulator.last_accepted_state_seq()));
  std::printf("  lease_grants: %lld\n", static_cast<long long>(c.lease_grants));
  std::printf("  lease_expiries: %lld\n", static_cast<long long>(c.lease_expiries));
  std::printf("  lease_releases: %lld\n", static_cast<long long>(c.lease_releases));
  std::printf("  commands_ignored: %lld\n", static_cast<long long>(c.ignored_total()));
  for (int i = 1; i <= sim::kIgnoreCauseCount; ++i) {
    const auto cause = static_cast<sim::CommandVerdict>(i);
    std::printf("  ignored_%s: %lld\n", sim::to_string(cause), static_cast<long long>(c.ignored(cause)));
  }
  std::printf("  saturated_periods: %lld\n", static_cast<long long>(c.saturated_periods));
  std::printf("  late_commands: %lld\n", static_cast<long long>(c.late_commands));
  std::printf("  hold_engagements: %lld\n", static_cast<long long>(c.hold_engagements));
  std::printf("  hold_time_s: %.6f\n", simulator.hold_time_s());
  std::printf("  max_hold_delay_s: %.6f\n", c.max_hold_delay_s);
  const double mean_latency_ms = c.commands_accepted > 0 ? 1e3 * c.command_latency_sum_s / c.commands_accepted : 0.0;
  std::printf("  command_latency_mean_ms: %.3f\n", mean_latency_ms);
  std::printf("  command_latency_max_ms: %.3f\n", 1e3 * c.command_latency_max_s);
  const auto& latency = simulator.command_latency();
  std::printf("  command_latency_p50_us: %.0f\n", latency.percentile_us(50.0));
  std::printf("  command_latency_p99_us: %.0f\n", latency.percentile_us(99.0));
  std::printf("  command_latency_max_us: %.1f\n", latency.max_us());
  const auto& delay = simulator.command_delay_substeps();
  std::printf("  commands_applied: %lld\n", static_cast<long long>(delay.total));
  std::printf("  command_delay_substeps_p50: %lld\n", static_cast<long long>(delay.percentile(50.0)));
  std::printf("  command_delay_substeps_p99: %lld\n", static_cast<long long>(delay.percentile(99.0)));
  std::printf("  command_delay_substeps_max: %lld\n", static_cast<long long>(delay.max));
  std::printf("  sim_step_s: %.9g\n", simulator.substep_s());
  std::printf("  wake_lateness_p50_us: %.0f\n", loop.wake_lateness.percentile_us(50.0));
  std::printf("  wake_lateness_p99_us: %.0f\n", loop.wake_lateness.percentile_us(99.0));
  std::printf("  wake_lateness_max_us: %.1f\n", loop.wake_lateness.max_us());
  std::printf("  missed_release_points: %lld\n", static_cast<long long>(loop.missed_release_points));
  if (timing.enabled()) std::printf("  timing_rows_dropped: %lld\n", static_cast<long long>(timing.dropped()));
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_st("gpmpc-sim"));

  Options o;
  CLI::App app{"gpmpc-sim: the simulated arm. Publishes ARM_STATE, applies ARM_COMMAND."};
  auto* config_option =
      app.add_option("--config", o.config_file, "configuration file (TOML)")->check(CLI::ExistingFile);
  std::string builtin_help = "built-in configuration:";
  for (const auto& name : gpmpc::setup::builtin_config_names()) builtin_help += " " + name;
  app.add_option("--builtin", o.builtin, builtin_help)->excludes(config_option)->capture_default_str();
  std::string mode_name = "realtime";
  app.add_option("--mode", mode_name, "realtime (wall-clock paced) or lockstep (one period per command)")
      ->check(CLI::IsMember({"realtime", "lockstep"}))
      ->capture_default_str();
  app.add_option("--lcm-url", o.lcm_url, "LCM URL (default: the configuration's)");
  app.add_option("--state-channel", o.state_channel, "ARM_STATE channel (default: the configuration's)");
  app.add_option("--command-channel", o.command_channel, "ARM_COMMAND channel (default: the configuration's)");
  app.add_option("--rate", o.rate_hz, "state rate, Hz (default: 1 / the skill's period_s)")->check(CLI::PositiveNumber);
  // Counted in µs: bounded so that the count fits (about 116 days).
  app.add_option("--duration", o.duration_s, "stop after this many simulated seconds (default: run until a signal)")
      ->check(CLI::Range(0.0, 1e7));
  app.add_option("--max-wait", o.max_wait_s, "lockstep: give up after this many wall seconds without a command")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-rate", o.max_rate_hz,
                 "lockstep: at most this many states per wall second (default 0: as fast as commands come)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--command-timeout", o.command_timeout_s,
                 "realtime: damped hold after this long without a command, s (default: the configuration's)")
      ->check(CLI::Range(1e-6, gpmpc::setup::kMaxTimeoutS));
  app.add_option("--hold-damping", o.hold_damping_nms,
                 "K_d of the damped hold, N·m·s/rad (default: the configuration's)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--recent-states", o.recent_states, "K: a command must answer one of the last K published states")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--lease-timeout", o.lease_timeout_s,
                 "a controller's lease on the arm lapses after this long without an accepted command, s")
      ->check(CLI::Range(1e-3, gpmpc::setup::kMaxTimeoutS))
      ->capture_default_str();
  app.add_option(
      "--key-file", o.key_file,
      "the bus key (gpmpc-keygen): authenticate every message (default: the configuration's [run] key_file)");
  app.add_option("--engine", o.engine, "the plant: rk4 (the project's model, RK4) or ode (the Open Dynamics Engine)")
      ->check(CLI::IsMember({"rk4", "ode"}));
  app.add_option("--log-csv", o.log_csv, "write one row per published state to this file");
  app.add_option("--timing-csv", o.timing_csv,
                 "at exit, write seq,publish_ns,first_answer_ns,applied_substep per published state to this file");
  app.add_option("--timing-capacity", o.timing_capacity, "states kept for --timing-csv (reserved at start-up)")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{100000000}))
      ->capture_default_str();
  app.add_flag("--verbose", o.verbose, "log the configuration and hold changes");
  app.add_flag("--realtime", o.realtime,
               "mlockall and SCHED_FIFO, as an arm driver runs (warns and goes on when not permitted)");
  app.add_option("--priority", o.priority, "SCHED_FIFO priority under --realtime, clamped to [1, 90]")
      ->capture_default_str();
  app.add_option("--cpu", o.cpu, "pin the simulator and LCM's receive thread to this CPU; -1: not pinned")
      ->check(CLI::Range(-1, 1023))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  o.mode = mode_name == "lockstep" ? sim::SimMode::kLockstep : sim::SimMode::kRealtime;

  try {
    const gpmpc::setup::SystemConfig config =
        o.config_file.empty() ? gpmpc::setup::builtin_config(o.builtin) : gpmpc::setup::load_config(o.config_file);
    gpmpc::core::World world = config.world;
    if (!o.engine.empty())
      world.plant = o.engine == "ode" ? gpmpc::core::PlantEngine::kOde : gpmpc::core::PlantEngine::kRk4;
    const std::string lcm_url = o.lcm_url.empty() ? config.run.lcm_url : o.lcm_url;
    if (const std::string problem = gpmpc::setup::control_lcm_url_problem(lcm_url); !problem.empty())
      throw gpmpc::setup::ConfigError("--lcm-url: " + problem);
    const std::string state_channel = o.state_channel.empty() ? config.run.state_channel : o.state_channel;
    const std::string command_channel = o.command_channel.empty() ? config.run.command_channel : o.command_channel;

    sim::SimulatorSettings settings;
    settings.mode = o.mode;
    settings.control_period_s = o.rate_hz > 0.0 ? 1.0 / o.rate_hz : config.skill.period_s;
    settings.command_timeout_s = o.command_timeout_s > 0.0 ? o.command_timeout_s : config.run.command_timeout_s;
    settings.hold_damping_nms = o.hold_damping_nms >= 0.0 ? o.hold_damping_nms : config.run.hold_damping_nms;
    settings.recent_states = o.recent_states;
    settings.lease_timeout_s = o.lease_timeout_s;
    const std::string key_file = o.key_file.empty() ? config.run.resolved_key_file : o.key_file;
    settings.authenticator = gpmpc::setup::bus_authenticator(key_file);

    // Before LCM: its receive thread inherits the CPU and SCHED_FIFO, so
    // that a command is read as soon as it arrives.
    const gpmpc::setup::RealtimeResult entered = gpmpc::setup::enter_realtime({o.realtime, o.priority, o.cpu});
    for (const std::string& w : entered.warnings) spdlog::warn("--realtime/--cpu: {}", w);
    for (const std::string& n : entered.notes) spdlog::info("--realtime/--cpu: {}", n);
    lcm::LCM lcm(lcm_url);
    if (!lcm.good()) throw gpmpc::core::SetupError("LCM could not start on " + lcm_url);
    LcmStatePublisher publisher(lcm, state_channel);
    sim::Simulator simulator(world, config.skill, settings, publisher);
    StateTimingLog timing(o.timing_csv, o.timing_capacity);
    CommandReceiver receiver{&simulator, &timing};
    lcm.subscribeFunction(command_channel, &on_command_message, &receiver);
    CsvLog csv(o.log_csv, simulator.num_joints());

    const std::string arm = world.arm == gpmpc::core::ArmKind::kChain
                                ? "arm '" + world.chain.name + "' (" + world.chain.source + ")"
                                : std::string(gpmpc::core::to_string(world.arm)) + " arm";
    spdlog::info("{} on the {} plant, {} mode, {:.1f} Hz, step {} s, from {}", arm, gpmpc::core::to_string(world.plant),
                 sim::to_string(settings.mode), 1.0 / settings.control_period_s, world.sim_step_s, config.source);
    if (key_file.empty())
      spdlog::warn(
          "no bus key ([run] key_file, --key-file): the bus is trusted, any process on it may command the arm");
    else
      spdlog::info("messages authenticated with the key in {}; arm session {:016x}", key_file, simulator.session_id());
    if (o.verbose) {
      spdlog::info("lcm {}; states on {}, commands on {}", lcm_url, state_channel, command_channel);
      spdlog::info("command timeout {} s, hold damping {} N·m·s/rad, K = {}", settings.command_timeout_s,
                   settings.hold_damping_nms, settings.recent_states);
      for (int i = 0; i < simulator.num_joints(); ++i)
        spdlog::info("joint {} torque limits [{}, {}] N·m", i + 1, simulator.torque_limits().min_nm[i],
                     simulator.torque_limits().max_nm[i]);
    }

    gpmpc::setup::install_stop_signal_handlers();
    const std::int64_t duration_us = std::llround(o.duration_s * 1e6);
    LoopResult loop;
    if (settings.mode == sim::SimMode::kRealtime)
      run_realtime(simulator, lcm, publisher, csv, timing, duration_us, o.verbose, loop);
    else
      run_lockstep(simulator, lcm, publisher, csv, timing, duration_us, o.max_wait_s, o.max_rate_hz, loop);

    const char* reason = gpmpc::setup::stop_signal() != 0 ? gpmpc::setup::stop_signal_name()
                         : loop.gave_up                   ? "max_wait"
                                                          : "duration";
    print_summary(simulator, loop, publisher, timing, reason, world.plant);
    timing.write();
    if (loop.gave_up) {
      spdlog::error("no command for {} s in lockstep: giving up", o.max_wait_s);
      return kExitGaveUpWaiting;
    }
    return 0;
  } catch (const gpmpc::setup::ConfigError& e) {
    spdlog::error("{}", e.what());
    return kExitConfigError;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kExitSetupError;
  }
}
