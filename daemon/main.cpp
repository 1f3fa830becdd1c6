// gpmpc-daemon: the 100 Hz GP-MPC control loop between the arm (or
// gpmpc-sim) and LCM. Start-up does everything that may fail or allocate
// (configuration, GP training and cost schedules, controller workspace,
// LCM, a warm-up step, --realtime); the loop then only drains LCM, steps
// and publishes. See daemon/README.md.
#include <poll.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/daemon/clock.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/stop_signals.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/daemon/lcm_port.hpp"
#include "gpmpc/daemon/log_ring.hpp"
#include "gpmpc/daemon/release_schedule.hpp"

namespace {

using namespace gpmpc::daemon;
using namespace gpmpc::setup;
using gpmpc::core::LatencyHistogram;

// Touches the stack the loop may use, so that its pages are mapped (and,
// under mlockall, locked) before the first step.
[[gnu::noinline]] int prefault_stack() {
  constexpr std::size_t kBytes = 512 * 1024;
  volatile unsigned char pages[kBytes];
  for (std::size_t i = 0; i < kBytes; i += 4096) pages[i] = 0;
  return pages[0];
}

// mlockall and SCHED_FIFO; warns and goes on when not permitted. Returns
// whether both took effect.
bool enter_realtime(int priority) {
  bool ok = true;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    spdlog::warn("--realtime: mlockall failed ({}); memory is not locked", std::strerror(errno));
    ok = false;
  }
  (void)prefault_stack();
  sched_param param{};
  param.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
    spdlog::warn("--realtime: SCHED_FIFO priority {} not permitted ({}); running with the normal scheduler", priority,
                 std::strerror(errno));
    ok = false;
  } else {
    spdlog::info("--realtime: SCHED_FIFO priority {}", priority);
  }
  return ok;
}

struct Options {
  std::string config_file;
  std::string builtin = kDefaultBuiltinConfig;
  std::optional<std::string> lcm_url, state_channel, command_channel, status_channel;
  bool realtime = false;
  int priority = 80;
  bool lockstep = false;
  double exit_after_s = -1.0;
  bool print_config = false;
  int status_every = 1;
  std::string stats_json;
  double repeat_after_s = -1.0;
};

SystemConfig effective_config(const Options& o) {
  SystemConfig config = o.config_file.empty() ? builtin_config(o.builtin) : load_config(o.config_file);
  if (o.lcm_url) config.run.lcm_url = *o.lcm_url;
  if (o.state_channel) config.run.state_channel = *o.state_channel;
  if (o.command_channel) config.run.command_channel = *o.command_channel;
  if (o.status_channel) config.run.status_channel = *o.status_channel;
  return config;
}

void log_summary(const ControlLoop& loop, std::int64_t missed_release_points, const LogRing& ring) {
  const LoopCounters& c = loop.counters();
  const ComputeStatistics& s = loop.compute_statistics();
  spdlog::info(
      "loop: {} steps ({} controller, {} safe hold), {} commands, {} statuses, final mode: {}, skill time {:.3f} s",
      c.steps, c.controller_steps, c.hold_steps, c.commands, c.statuses, to_string(loop.mode()), loop.skill_time_s());
  spdlog::info(
      "compute (state in to command out) over {} steps: min {:.1f} us, mean {:.1f} us, max {:.1f} us, stdev {:.1f} us",
      s.count(), s.min_us(), s.mean_us(), s.max_us(), s.stdev_us());
  spdlog::info("overruns: {}, missed release points: {}, QP not optimal: {}", c.overruns, missed_release_points,
               c.qp_not_optimal);
  std::string rejected;
  for (RejectCause cause : kAllRejectCauses)
    rejected += (rejected.empty() ? "" : ", ") + std::string(to_string(cause)) + " " +
                std::to_string(loop.validator().rejected(cause));
  spdlog::info(
      "states rejected: {}; re-published {} (answered {}); sessions {}, watchdog trips {}; log records dropped {}",
      rejected, loop.validator().republished(), c.republished_answers, c.sessions, c.watchdog_trips, ring.dropped());
}

// The loop's whole-run timing and counters as JSON (benchmarks, scripts).
void write_stats_json(const std::string& path, const ControlLoop& loop, const LatencyHistogram& wake_lateness,
                      const LogRing& ring, bool lockstep, bool realtime) {
  const auto distribution = [](const LatencyHistogram& h) {
    nlohmann::json d = {{"count", h.count()}};
    if (h.count() == 0) return d;
    d["p50"] = h.percentile_us(50);
    d["p99"] = h.percentile_us(99);
    d["max"] = h.max_us();
    d["mean"] = h.mean_us();
    return d;
  };
  const LoopCounters& c = loop.counters();
  nlohmann::json states_rejected = nlohmann::json::object();
  for (RejectCause cause : kAllRejectCauses) states_rejected[key_of(cause)] = loop.validator().rejected(cause);
  nlohmann::json stats = {
      {"mode", lockstep ? "lockstep" : "realtime"},
      {"realtime_scheduling", realtime},
      {"period_s", loop.period_s()},
      {"steps", c.steps},
      {"controller_steps", c.controller_steps},
      {"hold_steps", c.hold_steps},
      {"commands", c.commands},
      {"statuses", c.statuses},
      {"skill_time_s", loop.skill_time_s()},
      {"wake_lateness_us", distribution(wake_lateness)},
      {"compute_us", distribution(loop.compute_histogram())},
      {"overruns", c.overruns},
      {"deadline_misses", c.missed_release_points},
      {"qp_not_optimal", c.qp_not_optimal},
      {"repetitions", c.repetitions},
      {"watchdog_trips", c.watchdog_trips},
      {"sessions", c.sessions},
      {"states_republished", loop.validator().republished()},
      {"republished_answers", c.republished_answers},
      {"log_records_dropped", ring.dropped()},
      {"states_rejected", states_rejected},
  };
  if (lockstep) stats["wake_lateness_us"]["note"] = "lock-step steps on arrival, not on release points";
  std::ofstream out(path);
  out << stats.dump(2) << '\n';
  if (!out) spdlog::error("--stats-json: cannot write {}", path);
}

bool should_exit(const ControlLoop& loop, double exit_after_s) {
  return exit_after_s >= 0.0 && loop.skill_time_s() >= loop.duration_s() + exit_after_s;
}

// Real time: absolute release points every period on CLOCK_MONOTONIC.
// Records how late each wake-up came after its release point.
void run_periodic(ControlLoop& loop, LcmPort& port, const MonotonicClock& clock, double exit_after_s,
                  LatencyHistogram& wake_lateness) {
  const auto period_ns = static_cast<std::int64_t>(std::llround(loop.period_s() * 1e9));
  ReleaseSchedule schedule(period_ns, clock.now_ns() + period_ns);
  while (stop_signal() == 0) {
    if (!sleep_until_ns(schedule.next_release_ns())) continue;  // a signal: check it
    wake_lateness.record(static_cast<double>(clock.now_ns() - schedule.next_release_ns()) * 1e-3);
    port.drain();
    loop.step();
    loop.add_missed_release_points(schedule.advance(clock.now_ns()));
    if (should_exit(loop, exit_after_s)) break;
  }
}

// Lock-step: a step as soon as a new state is accepted; without one, a
// watchdog step every period.
void run_lockstep(ControlLoop& loop, LcmPort& port, const MonotonicClock& clock, double exit_after_s) {
  const auto period_ns = static_cast<std::int64_t>(std::llround(loop.period_s() * 1e9));
  std::int64_t next_tick_ns = clock.now_ns() + period_ns;
  pollfd fd{};
  fd.fd = port.file_descriptor();
  fd.events = POLLIN;
  while (stop_signal() == 0) {
    const std::int64_t wait_ns = std::max<std::int64_t>(0, next_tick_ns - clock.now_ns());
    timespec timeout{};
    timeout.tv_sec = static_cast<time_t>(wait_ns / 1000000000);
    timeout.tv_nsec = static_cast<long>(wait_ns % 1000000000);
    if (ppoll(&fd, 1, &timeout, nullptr) > 0) port.drain();
    const std::int64_t now = clock.now_ns();
    if (loop.has_new_state() || now >= next_tick_ns) {
      loop.step();
      next_tick_ns = clock.now_ns() + period_ns;
    }
    if (should_exit(loop, exit_after_s)) break;
  }
}

int run(const Options& o) {
  SystemConfig config = effective_config(o);
  if (o.print_config) {
    // stdout stays TOML (the warnings are also comments in it).
    for (const auto& w : config.warnings) std::cerr << "gpmpc-daemon: warning: " << config.source << ": " << w << "\n";
    std::cout << to_toml(config);
    return 0;
  }
  spdlog::info("gpmpc-daemon: configuration {}", config.source);
  for (const auto& w : config.warnings) spdlog::warn("{}: {}", config.source, w);
  spdlog::info("effective configuration:\n{}", to_toml(config));

  const auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<gpmpc::core::SkillController> controller;
  try {
    controller = gpmpc::core::make_skill_controller(config.skill, config.run.hold_damping_nms);
  } catch (const gpmpc::core::SetupError& e) {
    throw ConfigError(config.source + ": the skill cannot be built: " + e.what());
  }
  const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("skill \"{}\": {} joints, {} outputs, N = {}, {} s; GPs trained and schedules built in {:.2f} s",
               config.skill.name, controller->num_joints(), controller->num_outputs(), controller->horizon(),
               config.skill.duration_s, setup_s);

  LcmPort port(config.run.lcm_url);
  MonotonicClock clock;
  LogRing ring;
  LoopOptions loop_options;
  loop_options.lockstep = o.lockstep;
  loop_options.status_every = o.status_every;
  loop_options.repeat_after_s = o.repeat_after_s;
  ControlLoop loop(config, std::move(controller), port, clock, loop_options, &ring);
  port.subscribe_states(config.run.state_channel, loop);
  loop.warm_up();
  spdlog::info("LCM {}: states on {}, commands on {}, status on {}; {} at {:.0f} Hz", config.run.lcm_url,
               config.run.state_channel, config.run.command_channel, config.run.status_channel,
               o.lockstep ? "lock-step" : "real time", 1.0 / loop.period_s());

  // The log thread first: it must not inherit SCHED_FIFO.
  LogWriter writer(ring);
  if (o.realtime) {
    const int priority = std::clamp(o.priority, 1, 90);
    if (priority != o.priority) spdlog::warn("--priority {} clamped to {}", o.priority, priority);
    loop_options.realtime = enter_realtime(priority);
  }
  // FLAG_REALTIME is reported only when both mlockall and SCHED_FIFO took.
  if (loop_options.realtime) loop.set_realtime(true);
  install_stop_signal_handlers();

  LatencyHistogram wake_lateness;
  if (o.lockstep)
    run_lockstep(loop, port, clock, o.exit_after_s);
  else
    run_periodic(loop, port, clock, o.exit_after_s, wake_lateness);

  writer.stop();
  spdlog::info("gpmpc-daemon: stopping ({})", stop_signal() != 0 ? stop_signal_name() : "--exit-after");
  log_summary(loop, loop.counters().missed_release_points, ring);
  if (wake_lateness.count() > 0)
    spdlog::info("wake-up lateness over {} release points: p50 {:.0f} us, p99 {:.0f} us, max {:.1f} us",
                 wake_lateness.count(), wake_lateness.percentile_us(50), wake_lateness.percentile_us(99),
                 wake_lateness.max_us());
  if (!o.stats_json.empty())
    write_stats_json(o.stats_json, loop, wake_lateness, ring, o.lockstep, loop_options.realtime);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-daemon: the GP-MPC control loop (arm state in, torque command and status out over LCM)"};
  Options o;
  auto* config_option =
      app.add_option("--config", o.config_file, "TOML configuration file (config/README.md)")->check(CLI::ExistingFile);
  std::string names;
  for (const auto& n : builtin_config_names()) names += (names.empty() ? "" : ", ") + n;
  app.add_option("--builtin", o.builtin, "built-in configuration: " + names)
      ->excludes(config_option)
      ->capture_default_str();
  app.add_option("--lcm-url", o.lcm_url, "LCM URL (overrides [run] lcm_url)");
  app.add_option("--state-channel", o.state_channel, "arm_state_t channel");
  app.add_option("--command-channel", o.command_channel, "arm_command_t channel");
  app.add_option("--status-channel", o.status_channel, "controller_status_t channel");
  app.add_flag("--realtime", o.realtime, "mlockall and SCHED_FIFO (warns and goes on when not permitted)");
  app.add_option("--priority", o.priority, "SCHED_FIFO priority under --realtime, clamped to [1, 90]")
      ->capture_default_str();
  app.add_flag(
      "--lockstep", o.lockstep,
      "step once per new state, skill time from the state's utime (deterministic with gpmpc-sim --mode lockstep)");
  app.add_option("--exit-after", o.exit_after_s, "stop this many seconds (skill time) after the skill ends")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--print-config", o.print_config, "print the effective configuration as TOML and exit");
  app.add_option("--status-every", o.status_every, "publish the status every N steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  auto* exit_after = app.get_option("--exit-after");
  app.add_option("--repeat-after", o.repeat_after_s,
                 "start the skill again this many seconds (skill time) after it ends, until stopped (soak runs)")
      ->check(CLI::NonNegativeNumber)
      ->excludes(exit_after);
  app.add_option("--stats-json", o.stats_json,
                 "at shutdown, write the whole run's wake-up lateness, compute time and counters to this JSON file");
  CLI11_PARSE(app, argc, argv);

  try {
    return run(o);
  } catch (const ConfigError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("start-up failed: {}", e.what());
    return 1;
  }
}
