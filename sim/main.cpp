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

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/stop_signals.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/sim/simulator.hpp"

namespace {

namespace sim = gpmpc::sim;

constexpr double kRepublishInterval_s = 0.02;  // lockstep: re-send the waiting state
constexpr int kMaxMessagesPerDrain = 1000;     // bounds one drain of the socket
constexpr int kExitSetupError = 1;
constexpr int kExitGaveUpWaiting = 3;

double monotonic_s() noexcept {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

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
    if (lcm_.publish(channel_, data, static_cast<unsigned int>(size)) != 0) ++failures_;
  }
  std::int64_t failures() const noexcept { return failures_; }

 private:
  lcm::LCM& lcm_;
  const std::string channel_;  // built once: publish takes a const std::string&
  std::int64_t failures_ = 0;
};

void on_command_message(const lcm::ReceiveBuffer* buffer, const std::string& /*channel*/, sim::Simulator* simulator) {
  simulator->on_command(buffer->data, static_cast<int>(buffer->data_size), monotonic_s());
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
  std::string log_csv;
  bool verbose = false;
};

struct LoopResult {
  bool gave_up = false;
  std::int64_t missed_release_points = 0;  // realtime
};

bool duration_reached(const sim::Simulator& simulator, std::int64_t duration_us) {
  return duration_us > 0 && simulator.state().utime >= duration_us;
}

LoopResult run_realtime(sim::Simulator& simulator, lcm::LCM& lcm, CsvLog& csv, std::int64_t duration_us, bool verbose) {
  LoopResult result;
  const auto period_ns = static_cast<std::int64_t>(std::llround(simulator.settings().control_period_s * 1e9));
  const double period_s = simulator.settings().control_period_s;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  simulator.start(to_s(next));
  csv.write(simulator.state());
  bool was_holding = false;
  while (gpmpc::setup::stop_signal() == 0 && !duration_reached(simulator, duration_us)) {
    next = add_ns(next, period_ns);
    int rc = 0;
    do {
      rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    } while (rc == EINTR && gpmpc::setup::stop_signal() == 0);
    if (gpmpc::setup::stop_signal() != 0) break;
    drain(lcm);
    const double now = monotonic_s();
    // Overrun: count the release points missed and re-anchor; never burst.
    const double late_s = now - to_s(next);
    if (late_s > period_s) {
      result.missed_release_points += static_cast<std::int64_t>(late_s / period_s);
      clock_gettime(CLOCK_MONOTONIC, &next);
    }
    simulator.realtime_step(now);
    csv.write(simulator.state());
    if (verbose && simulator.holding() != was_holding)
      spdlog::info("{} at seq {}", simulator.holding() ? "damped hold engaged" : "hold released", simulator.seq());
    was_holding = simulator.holding();
  }
  return result;
}

// With max_rate_hz > 0 an accepted command waits until 1/max_rate_hz after
// the previous state before the next is integrated and published: the same
// states, only spread out in wall time (so that a recorder such as
// lcm-logger on a loaded machine does not lose a burst).
LoopResult run_lockstep(sim::Simulator& simulator, lcm::LCM& lcm, CsvLog& csv, std::int64_t duration_us,
                        double max_wait_s, double max_rate_hz) {
  LoopResult result;
  const double min_interval_s = max_rate_hz > 0.0 ? 1.0 / max_rate_hz : 0.0;
  double now = monotonic_s();
  simulator.start(now);
  csv.write(simulator.state());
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
  return result;
}

void print_summary(const sim::Simulator& simulator, const LoopResult& loop, const LcmStatePublisher& publisher,
                   const char* stop_reason) {
  const auto& c = simulator.counters();
  std::printf("gpmpc-sim summary\n");
  std::printf("  mode: %s\n", sim::to_string(simulator.settings().mode));
  std::printf("  stopped_by: %s\n", stop_reason);
  std::printf("  simulated_time_s: %.6f\n", simulator.time_s());
  std::printf("  states_published: %lld\n", static_cast<long long>(c.states_published));
  std::printf("  states_republished: %lld\n", static_cast<long long>(c.states_republished));
  std::printf("  publish_failures: %lld\n", static_cast<long long>(publisher.failures()));
  std::printf("  commands_accepted: %lld\n", static_cast<long long>(c.commands_accepted));
  std::printf("  last_accepted_state_seq: %lld\n", static_cast<long long>(simulator.last_accepted_state_seq()));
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
  std::printf("  missed_release_points: %lld\n", static_cast<long long>(loop.missed_release_points));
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
  app.add_option("--duration", o.duration_s, "stop after this many simulated seconds (default: run until a signal)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-wait", o.max_wait_s, "lockstep: give up after this many wall seconds without a command")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-rate", o.max_rate_hz,
                 "lockstep: at most this many states per wall second (default 0: as fast as commands come)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--command-timeout", o.command_timeout_s,
                 "realtime: damped hold after this long without a command, s (default: the configuration's)")
      ->check(CLI::PositiveNumber);
  app.add_option("--hold-damping", o.hold_damping_nms,
                 "K_d of the damped hold, N·m·s/rad (default: the configuration's)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--recent-states", o.recent_states, "K: a command must answer one of the last K published states")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--log-csv", o.log_csv, "write one row per published state to this file");
  app.add_flag("--verbose", o.verbose, "log the configuration and hold changes");
  CLI11_PARSE(app, argc, argv);
  o.mode = mode_name == "lockstep" ? sim::SimMode::kLockstep : sim::SimMode::kRealtime;

  try {
    const gpmpc::setup::SystemConfig config =
        o.config_file.empty() ? gpmpc::setup::builtin_config(o.builtin) : gpmpc::setup::load_config(o.config_file);
    const std::string lcm_url = o.lcm_url.empty() ? config.run.lcm_url : o.lcm_url;
    const std::string state_channel = o.state_channel.empty() ? config.run.state_channel : o.state_channel;
    const std::string command_channel = o.command_channel.empty() ? config.run.command_channel : o.command_channel;

    sim::SimulatorSettings settings;
    settings.mode = o.mode;
    settings.control_period_s = o.rate_hz > 0.0 ? 1.0 / o.rate_hz : config.skill.period_s;
    settings.command_timeout_s = o.command_timeout_s > 0.0 ? o.command_timeout_s : config.run.command_timeout_s;
    settings.hold_damping_nms = o.hold_damping_nms >= 0.0 ? o.hold_damping_nms : config.run.hold_damping_nms;
    settings.recent_states = o.recent_states;

    lcm::LCM lcm(lcm_url);
    if (!lcm.good()) throw gpmpc::core::SetupError("LCM could not start on " + lcm_url);
    LcmStatePublisher publisher(lcm, state_channel);
    sim::Simulator simulator(config.world, config.skill, settings, publisher);
    lcm.subscribeFunction(command_channel, &on_command_message, &simulator);
    CsvLog csv(o.log_csv, simulator.num_joints());

    spdlog::info("{} arm, {} mode, {:.1f} Hz, RK4 step {} s, from {}", gpmpc::core::to_string(config.world.arm),
                 sim::to_string(settings.mode), 1.0 / settings.control_period_s, config.world.sim_step_s,
                 config.source);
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
    const LoopResult loop = settings.mode == sim::SimMode::kRealtime
                                ? run_realtime(simulator, lcm, csv, duration_us, o.verbose)
                                : run_lockstep(simulator, lcm, csv, duration_us, o.max_wait_s, o.max_rate_hz);

    const char* reason = gpmpc::setup::stop_signal() != 0 ? gpmpc::setup::stop_signal_name()
                         : loop.gave_up                   ? "max_wait"
                                                          : "duration";
    print_summary(simulator, loop, publisher, reason);
    if (loop.gave_up) {
      spdlog::error("no command for {} s in lockstep: giving up", o.max_wait_s);
      return kExitGaveUpWaiting;
    }
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return kExitSetupError;
  }
}
