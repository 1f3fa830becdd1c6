// gpmpc-daemon: the 100 Hz GP-MPC control loop between the arm (or
// gpmpc-sim) and LCM. Start-up does everything that may fail or allocate
// (configuration, GP training and cost schedules, controller workspace,
// LCM, a warm-up step, --realtime); the loop then answers each state as it
// arrives (or, --clocked, steps on its own clock). See daemon/README.md.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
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
#include "gpmpc/setup/message_key.hpp"
#include "gpmpc/setup/realtime.hpp"
#include "gpmpc/setup/skill_file.hpp"
#include "gpmpc/setup/stop_signals.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/daemon/cycle_timing.hpp"
#include "gpmpc/daemon/lcm_port.hpp"
#include "gpmpc/daemon/log_ring.hpp"
#include "gpmpc/daemon/run_loop.hpp"
#include "gpmpc/daemon/skill_service.hpp"

namespace {

using namespace gpmpc::daemon;
using namespace gpmpc::setup;
using gpmpc::core::LatencyHistogram;

// --exit-after: how long beyond it the skill clock may stand still before
// the daemon gives up, s (a start-up or a sender's restart takes seconds).
constexpr double kStallGraceS = 10.0;
constexpr int kExitStalled = 3;

struct Options {
  std::string config_file;
  std::string builtin = kDefaultBuiltinConfig;
  std::optional<std::string> lcm_url, state_channel, command_channel, status_channel, key_file;
  bool realtime = false;
  int priority = 80;
  int cpu = -1;
  bool lockstep = false;
  bool clocked = false;
  bool lcm_receive = false;
  double answer_deadline_us = 1000.0;
  double lockstep_timeout_s = 2.0;
  double exit_after_s = -1.0;
  bool print_config = false;
  int status_every = 1;
  std::string stats_json;
  std::string timing_csv;
  std::int64_t timing_capacity = 360000;
  double repeat_after_s = -1.0;
  std::string skill_file;
  std::string skill_channel = gpmpc::protocol::kSkillCommandChannel;
  bool skill_requests = true;
  bool wait_for_start = false;
  double switch_torque_step_nm = 2.0;
  double stop_stiffness_nm_per_rad = 50.0;
};

SystemConfig effective_config(const Options& o) {
  SystemConfig config = o.config_file.empty() ? builtin_config(o.builtin) : load_config(o.config_file);
  if (o.lcm_url) {
    if (const std::string problem = control_lcm_url_problem(*o.lcm_url); !problem.empty())
      throw ConfigError("--lcm-url: " + problem);
    config.run.lcm_url = *o.lcm_url;
  }
  if (o.state_channel) config.run.state_channel = *o.state_channel;
  if (o.command_channel) config.run.command_channel = *o.command_channel;
  if (o.status_channel) config.run.status_channel = *o.status_channel;
  if (o.key_file) config.run.key_file = config.run.resolved_key_file = *o.key_file;
  return config;
}

// ACTION_LOAD's work, on the skill service's thread: a configuration
// (.toml) is trained, anything else read as a skill file; either way the
// controller is warmed up here, so that its first step on the loop costs
// what any step does.
LoadedSkill load_requested_skill(const std::string& path, double hold_damping_nms) {
  LoadedSkill loaded;
  if (std::filesystem::path(path).extension() == ".toml") {
    SystemConfig config;
    try {
      config = load_config(path);
      loaded.controller = gpmpc::core::make_skill_controller(config.skill, hold_damping_nms);
    } catch (const std::exception& e) {
      throw SkillLoadError(RequestResult::kLoadFailed, path + ": " + e.what());
    }
    loaded.arm = arm_identity(config.skill.model);
  } else {
    try {
      SkillFile file = read_skill_file(path);
      loaded.arm = file.arm;
      loaded.controller = gpmpc::setup::make_skill_controller(std::move(file));
    } catch (const std::exception& e) {
      throw SkillLoadError(RequestResult::kLoadFailed, e.what());
    }
    loaded.controller->set_hold_damping(hold_damping_nms);
  }
  loaded.controller->warm_up();
  return loaded;
}

// What the own socket read besides states: the loop's own command and
// status come back to it, and everything else on the group.
nlohmann::json socket_json(const LcmPort& port) {
  nlohmann::json j = {{"path", to_string(port.receive_path())}};
  if (const UdpmReceiver* socket = port.socket()) {
    const UdpmReceiverCounters& c = socket->counters();
    j["datagrams"] = c.datagrams;
    j["states"] = c.states;
    j["other_channels"] = c.other_channels;
    j["fragments_dropped"] = c.fragments;
    j["not_lcm"] = c.not_lcm;
    j["kernel_buffer_bytes"] = socket->receive_buffer_bytes();
  }
  return j;
}

void log_summary(const ControlLoop& loop, const LogRing& ring, const LcmPort& port) {
  const LoopCounters& c = loop.counters();
  const ComputeStatistics& s = loop.compute_statistics();
  spdlog::info(
      "loop: {} steps ({} controller, {} safe hold, {} without the lease), {} commands, {} statuses, final mode: {}, "
      "skill time {:.3f} s",
      c.steps, c.controller_steps, c.hold_steps, c.no_lease_steps, c.commands, c.statuses, to_string(loop.mode()),
      loop.skill_time_s());
  if (const std::int64_t holder = loop.lease_holder_elsewhere(); holder != 0)
    spdlog::warn("the arm is leased to controller session {:016x}: this daemon did not command it", holder);
  spdlog::info(
      "compute (state in to command out) over {} steps: min {:.1f} us, mean {:.1f} us, max {:.1f} us, stdev {:.1f} us",
      s.count(), s.min_us(), s.mean_us(), s.max_us(), s.stdev_us());
  spdlog::info("overruns: {}, missed release points: {}, late answers: {}, superseded states: {}, QP not optimal: {}",
               c.overruns, c.missed_release_points, c.late_answers, c.superseded_states, c.qp_not_optimal);
  std::string rejected;
  for (RejectCause cause : kAllRejectCauses)
    rejected += (rejected.empty() ? "" : ", ") + std::string(to_string(cause)) + " " +
                std::to_string(loop.validator().rejected(cause));
  spdlog::info(
      "states rejected: {}; re-published {} (answered {}); sessions {}, watchdog trips {}; log records dropped {}",
      rejected, loop.validator().republished(), c.republished_answers, c.sessions, c.watchdog_trips, ring.dropped());
  if (const UdpmReceiver* socket = port.socket()) {
    const UdpmReceiverCounters& r = socket->counters();
    spdlog::info("state socket: {} datagrams, {} states, {} on other channels, {} fragments dropped, {} not LCM",
                 r.datagrams, r.states, r.other_channels, r.fragments, r.not_lcm);
  }
}

// Run-time skill control: requests, switches, and the torque change at a
// switch against that of ordinary steps.
nlohmann::json skills_json(const ControlLoop& loop, const LoopOptions& options, const SkillService* service) {
  const LoopCounters& c = loop.counters();
  const TorqueStepStatistics& t = loop.torque_steps();
  nlohmann::json j = {
      {"active", std::string(loop.active_skill())},
      {"loaded", loop.loaded_skills()},
      {"requests", c.skill_requests},
      {"refused", c.skill_requests_refused},
      {"switches", c.skill_switches},
      {"stopped_steps", c.stopped_steps},
      {"switch_torque_step_nm", options.switch_torque_step_nm},
      {"switch_limited_steps", c.switch_limited_steps},
      {"torque_change_nm",
       {{"max_ordinary", t.max_ordinary_nm},
        {"ordinary_steps", t.ordinary_steps},
        {"max_at_switch", t.max_at_switch_nm},
        {"switch_steps", t.switch_steps}}},
  };
  if (service != nullptr) {
    const SkillServiceCounters& s = service->counters();
    j["service"] = {{"messages", s.messages},       {"unauthenticated", s.unauthenticated},     {"refused", s.refused},
                    {"handed_over", s.handed_over}, {"handover_timeouts", s.handover_timeouts}, {"loads", s.loads}};
  }
  return j;
}

// The loop's whole-run timing and counters as JSON (benchmarks, scripts).
void write_stats_json(const std::string& path, const ControlLoop& loop, const LatencyHistogram& wake_lateness,
                      const LogRing& ring, const LoopOptions& options, std::int64_t timing_rows_dropped,
                      const LcmPort& port, const SkillService* service) {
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
      {"mode", options.lockstep ? "lockstep" : "realtime"},
      {"trigger", to_string(options.trigger)},
      {"realtime_scheduling", options.realtime},
      {"period_s", loop.period_s()},
      {"steps", c.steps},
      {"controller_steps", c.controller_steps},
      {"hold_steps", c.hold_steps},
      {"commands", c.commands},
      {"statuses", c.statuses},
      {"skill_time_s", loop.skill_time_s()},
      {"wake_lateness_us", distribution(wake_lateness)},
      {"compute_us", distribution(loop.compute_histogram())},
      {"decode_us", distribution(loop.decode_histogram())},
      {"step_us", distribution(loop.step_histogram())},
      {"encode_us", distribution(loop.encode_histogram())},
      {"publish_us", distribution(loop.publish_histogram())},
      {"overruns", c.overruns},
      {"deadline_misses", c.missed_release_points + c.late_answers},
      {"missed_release_points", c.missed_release_points},
      {"late_answers", c.late_answers},
      {"superseded_states", c.superseded_states},
      {"timing_rows_dropped", timing_rows_dropped},
      {"qp_not_optimal", c.qp_not_optimal},
      {"repetitions", c.repetitions},
      {"watchdog_trips", c.watchdog_trips},
      {"sessions", c.sessions},
      {"envelope_hold_steps", c.envelope_hold_steps},
      {"stale_on_arrival", c.stale_on_arrival},
      {"no_lease_steps", c.no_lease_steps},
      {"states_leased_elsewhere", c.states_leased_elsewhere},
      {"lease_released", c.lease_releases > 0},
      {"authenticated", options.authenticator.has_key()},
      {"states_republished", loop.validator().republished()},
      {"republished_answers", c.republished_answers},
      {"log_records_dropped", ring.dropped()},
      {"states_rejected", states_rejected},
      {"state_receive", socket_json(port)},
      {"skills", skills_json(loop, options, service)},
  };
  if (options.trigger == Trigger::kState)
    stats["wake_lateness_us"]["note"] = "state trigger: only the watchdog's timed wake-ups (no state came)";
  std::ofstream out(path);
  out << stats.dump(2) << '\n';
  if (!out) spdlog::error("--stats-json: cannot write {}", path);
}

// One row per commanded cycle (cycle_timing.hpp), CLOCK_MONOTONIC ns.
void write_timing_csv(const std::string& path, const CycleTimingLog& timing) {
  std::ofstream out(path);
  out << "state_seq,kernel_received_ns,received_ns,decoded_ns,step_start_ns,stepped_ns,encoded_ns,published_ns\n";
  for (const CycleTiming& r : timing.rows())
    out << r.state_seq << ',' << r.kernel_received_ns << ',' << r.received_ns << ',' << r.decoded_ns << ','
        << r.step_start_ns << ',' << r.stepped_ns << ',' << r.encoded_ns << ',' << r.published_ns << '\n';
  if (!out) spdlog::error("--timing-csv: cannot write {}", path);
  if (timing.dropped() > 0)
    spdlog::warn("--timing-csv: {} cycles past --timing-capacity were not recorded", timing.dropped());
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

  // Before the long start-up: a key file that cannot be used ends it at once.
  const gpmpc::protocol::MessageAuthenticator authenticator = bus_authenticator(config.run.resolved_key_file);

  const auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<gpmpc::core::SkillController> controller;
  if (!o.skill_file.empty()) {
    // The skill from its file, for the configuration's arm; [run] from the configuration.
    try {
      SkillFile file = read_skill_file(o.skill_file);
      check_arm(file, config.skill.model);
      config.skill = file.spec;
      controller = gpmpc::setup::make_skill_controller(std::move(file));
    } catch (const SkillFileError& e) {
      throw ConfigError(std::string("--skill: ") + e.what());
    }
    controller->set_hold_damping(config.run.hold_damping_nms);
  } else {
    try {
      controller = gpmpc::core::make_skill_controller(config.skill, config.run.hold_damping_nms);
    } catch (const gpmpc::core::SetupError& e) {
      throw ConfigError(config.source + ": the skill cannot be built: " + e.what());
    }
  }
  const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("skill \"{}\": {} joints, {} outputs, N = {}, {} s; {} in {:.3f} s", config.skill.name,
               controller->num_joints(), controller->num_outputs(), controller->horizon(), config.skill.duration_s,
               o.skill_file.empty() ? "GPs trained and schedules built" : "read from " + o.skill_file, setup_s);

  // The log thread first: it must not inherit SCHED_FIFO. LCM's receive
  // thread (--lcm-receive, memq://) after --realtime: it must, or each
  // state would wait for a thread of normal priority to be scheduled before
  // the loop hears of it.
  LogRing ring;
  LogWriter writer(ring);
  // The skill service's thread (and its LCM's) before --realtime too.
  SkillMailbox mailbox;
  std::unique_ptr<SkillService> service;
  std::unique_ptr<SkillServiceThread> service_thread;
  if (o.skill_requests) {
    SkillServiceOptions service_options;
    service_options.authenticator = authenticator;
    service_options.arm = arm_identity(config.skill.model);
    service_options.joints = controller->num_joints();
    service_options.period_s = config.skill.period_s;
    // A request recorded before this start is a replay.
    service_options.newest_request_id =
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
            .count();
    const double hold_damping_nms = config.run.hold_damping_nms;
    service = std::make_unique<SkillService>(
        mailbox, [hold_damping_nms](const std::string& path) { return load_requested_skill(path, hold_damping_nms); },
        service_options);
    service_thread = std::make_unique<SkillServiceThread>(config.run.lcm_url, o.skill_channel, *service);
  }
  const RealtimeResult entered = enter_realtime({o.realtime, o.priority, o.cpu});
  for (const std::string& w : entered.warnings) spdlog::warn("--realtime/--cpu: {}", w);
  for (const std::string& n : entered.notes) spdlog::info("--realtime/--cpu: {}", n);
  // FLAG_REALTIME is reported only when both mlockall and SCHED_FIFO took.
  const bool realtime = entered.ok();

  LcmPort port(config.run.lcm_url, o.lcm_receive ? StateReceivePath::kLcm : StateReceivePath::kOwnSocket);
  MonotonicClock clock;
  LoopOptions loop_options;
  loop_options.trigger = o.clocked ? Trigger::kClock : Trigger::kState;
  loop_options.lockstep = o.lockstep;
  loop_options.answer_deadline_s = o.answer_deadline_us * 1e-6;
  loop_options.lockstep_timeout_s = o.lockstep_timeout_s;
  loop_options.status_every = o.status_every;
  loop_options.repeat_after_s = o.repeat_after_s;
  loop_options.realtime = realtime;
  loop_options.defer_status = !o.clocked;  // the runner publishes it once the command has left
  loop_options.authenticator = authenticator;
  loop_options.skill_requests = o.skill_requests ? &mailbox : nullptr;
  loop_options.switch_torque_step_nm = o.switch_torque_step_nm;
  loop_options.start_stopped = o.wait_for_start;
  loop_options.stop_stiffness_nm_per_rad = o.stop_stiffness_nm_per_rad;
  // Reserved now, so that recording never allocates.
  CycleTimingLog timing(o.timing_csv.empty() ? 0 : static_cast<std::size_t>(o.timing_capacity));
  ControlLoop loop(config, std::move(controller), port, clock, loop_options, &ring,
                   o.timing_csv.empty() ? nullptr : &timing);
  port.subscribe_states(config.run.state_channel, loop);
  loop.warm_up();
  spdlog::info("LCM {}: states on {} ({}), commands on {}, status on {}; {} at {:.0f} Hz", config.run.lcm_url,
               config.run.state_channel,
               port.receive_path() == StateReceivePath::kOwnSocket ? "read by the loop from its own socket"
                                                                   : "through LCM's receive thread",
               config.run.command_channel, config.run.status_channel,
               o.lockstep  ? "lock-step"
               : o.clocked ? "real time, clock-triggered"
                           : "real time, state-triggered",
               1.0 / loop.period_s());
  if (config.run.resolved_key_file.empty())
    spdlog::warn("no bus key ([run] key_file, --key-file): the bus is trusted, any process on it may send states");
  else
    spdlog::info("messages authenticated with the key in {}", config.run.resolved_key_file);
  spdlog::info("controller session {:016x}", loop.session_id());
  if (o.skill_requests)
    spdlog::info(
        "skill requests on {} (load, start, stop, select); a switch moves each torque by at most {} N·m per step",
        o.skill_channel, o.switch_torque_step_nm);
  install_stop_signal_handlers();

  LatencyHistogram wake_lateness;
  RunLimits limits;
  limits.exit_after_s = o.exit_after_s;
  // A run meant to end (--exit-after) ends even when the arm never lets
  // the skill finish (held outside the envelope, no lease, gone).
  if (o.exit_after_s >= 0.0) limits.stall_ns = static_cast<std::int64_t>((o.exit_after_s + kStallGraceS) * 1e9);
  const StopReason stopped = o.clocked ? run_clocked(loop, port, clock, limits, wake_lateness)
                                       : run_state_triggered(loop, port, clock, limits, wake_lateness);

  loop.release_lease();
  if (service_thread) service_thread->stop();
  writer.stop();
  if (stopped == StopReason::kStalled)
    spdlog::error(
        "gpmpc-daemon: the skill clock has not moved for {:.1f} s (mode: {}): giving up, the skill did not "
        "finish",
        o.exit_after_s + kStallGraceS, to_string(loop.mode()));
  else
    spdlog::info("gpmpc-daemon: stopping ({})",
                 stopped == StopReason::kSignal ? stop_signal_name() : to_string(stopped));
  log_summary(loop, ring, port);
  if (o.skill_requests) {
    const LoopCounters& c = loop.counters();
    const TorqueStepStatistics& t = loop.torque_steps();
    spdlog::info(
        "skills: {} loaded, active \"{}\"; {} requests ({} refused, {} unauthenticated), {} switches; largest torque "
        "change per step: {:.3f} N·m at ordinary steps, {:.3f} N·m at switches (limit {} N·m)",
        loop.loaded_skills(), loop.active_skill(), c.skill_requests, c.skill_requests_refused,
        service->counters().unauthenticated, c.skill_switches, t.max_ordinary_nm, t.max_at_switch_nm,
        o.switch_torque_step_nm);
  }
  if (wake_lateness.count() > 0)
    spdlog::info("wake-up lateness over {} {}: p50 {:.0f} us, p99 {:.0f} us, max {:.1f} us", wake_lateness.count(),
                 o.clocked ? "release points" : "timed wake-ups", wake_lateness.percentile_us(50),
                 wake_lateness.percentile_us(99), wake_lateness.max_us());
  if (!o.stats_json.empty())
    write_stats_json(o.stats_json, loop, wake_lateness, ring, loop_options, timing.dropped(), port, service.get());
  if (!o.timing_csv.empty()) write_timing_csv(o.timing_csv, timing);
  return stopped == StopReason::kStalled ? kExitStalled : 0;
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
  app.add_option("--key-file", o.key_file,
                 "the bus key (gpmpc-keygen): authenticate every message (overrides [run] key_file)");
  app.add_flag("--realtime", o.realtime, "mlockall and SCHED_FIFO (warns and goes on when not permitted)");
  app.add_option("--priority", o.priority, "SCHED_FIFO priority under --realtime, clamped to [1, 90]")
      ->capture_default_str();
  app.add_option("--cpu", o.cpu,
                 "pin the loop (and, under --lcm-receive, LCM's receive thread) to this CPU (the simulator's, on one "
                 "machine); -1: not pinned")
      ->check(CLI::Range(-1, 1023))
      ->capture_default_str();
  auto* lockstep = app.add_flag("--lockstep", o.lockstep,
                                "the sender waits for each answer (gpmpc-sim --mode lockstep): answer its re-sends "
                                "again, no answer deadline");
  app.add_flag("--clocked", o.clocked,
               "step on the daemon's own clock every period, on the newest state (a sender faster than the "
               "control rate), instead of answering each state as it arrives")
      ->excludes(lockstep);
  app.add_flag("--lcm-receive", o.lcm_receive,
               "take states through LCM's receive thread instead of the loop's own socket on a udpm URL (one more "
               "wake-up per state; for comparison)");
  app.add_option("--lockstep-timeout", o.lockstep_timeout_s,
                 "lock-step: safe hold after this many wall seconds without a state (the sender has gone)")
      ->check(CLI::Range(1e-3, 60.0))
      ->needs(lockstep)
      ->capture_default_str();
  app.add_option("--answer-deadline", o.answer_deadline_us,
                 "state trigger: an answer later than this after its state's arrival is a missed deadline, us")
      ->check(CLI::Range(1.0, 1e6))
      ->capture_default_str();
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
  app.add_option("--timing-csv", o.timing_csv,
                 "at shutdown, write each commanded cycle's timestamps (CLOCK_MONOTONIC ns) to this CSV file");
  app.add_option("--timing-capacity", o.timing_capacity, "--timing-csv: cycles to reserve room for")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{100000000}))
      ->capture_default_str();
  app.add_option("--skill", o.skill_file,
                 "start from this skill file (gpmpc-skill train) instead of training; [run] still comes from --config "
                 "or --builtin, whose arm the skill must be for")
      ->check(CLI::ExistingFile);
  app.add_option("--skill-channel", o.skill_channel, "skill_command_t channel (run-time skill requests)")
      ->capture_default_str();
  auto* no_requests = app.add_flag("!--no-skill-requests", o.skill_requests, "do not listen for skill requests");
  app.add_flag("--wait-for-start", o.wait_for_start,
               "hold the arm where it is (mode stopped) until a skill start request, instead of starting the skill at "
               "the first state")
      ->excludes(no_requests);
  app.add_option("--stop-stiffness", o.stop_stiffness_nm_per_rad,
                 "stopped: the stiffness holding each joint at the pose where it stopped, N·m/rad (damping: [run] "
                 "hold_damping_nms)")
      ->check(CLI::Range(0.0, 1e4))
      ->capture_default_str();
  app.add_option("--switch-torque-step", o.switch_torque_step_nm,
                 "at a skill start, switch or stop: the most a joint's torque may change per step until the new "
                 "skill's torque is reached, N·m")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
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
