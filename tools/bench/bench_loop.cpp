// gpmpc-bench-loop: the timing of the real system. Starts gpmpc-sim and
// gpmpc-daemon (both real time, the daemon with --realtime) inside a
// private network namespace, watches their LCM traffic for a fixed time,
// stops them, and prints one JSON object:
//   wake_lateness_us        how late the daemon's loop woke after each
//                           release point (the daemon's own measurement)
//   compute_us              the daemon's step, state in to command out
//   state_to_command_latency_us
//                           from a state's arrival here to the arrival of
//                           the command that answers it (its echoed
//                           state_seq), both on this process's clock: the
//                           phase between the sim's and the daemon's
//                           periods plus the daemon's compute and LCM's
//                           delivery
//   deadline_misses, overruns and the simulator's counters.
// Each figure as count, p50, p99, max (µs).
//
//   gpmpc-bench-loop [--seconds 60] [--builtin planar-joint] [--out FILE]
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include "gpmpc/lcm/protocol.hpp"
#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

nlohmann::json distribution(std::vector<double> samples) {
  nlohmann::json d = {{"count", samples.size()}};
  if (samples.empty()) return d;
  std::sort(samples.begin(), samples.end());
  const auto at = [&](double p) {
    const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(samples.size())));
    return samples[std::min(samples.size() - 1, std::max<std::size_t>(rank, 1) - 1)];
  };
  d["p50"] = at(50);
  d["p99"] = at(99);
  d["max"] = samples.back();
  return d;
}

// A child process with stdout and stderr sent to files.
pid_t spawn(const std::vector<std::string>& argv, const fs::path& out, const fs::path& err) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) _exit(127);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    std::fprintf(stderr, "exec %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  return pid;
}

// SIGINT, then up to timeout_s for a clean exit, then SIGKILL. Returns the
// exit status (or 128 + signal).
int stop(pid_t pid, double timeout_s) {
  kill(pid, SIGINT);
  const auto start = Clock::now();
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (seconds_between(start, Clock::now()) > timeout_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return 128 + SIGKILL;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

bool exited(pid_t pid) {
  int status = 0;
  return waitpid(pid, &status, WNOHANG) == pid;
}

// "key: value" lines (gpmpc-sim's summary) into JSON numbers or strings.
nlohmann::json read_key_values(const fs::path& path) {
  nlohmann::json j = nlohmann::json::object();
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const auto colon = line.find(": ");
    if (colon == std::string::npos) continue;
    const auto first = line.find_first_not_of(' ');
    if (first == std::string::npos || first >= colon) continue;
    const std::string key = line.substr(first, colon - first), value = line.substr(colon + 2);
    char* end = nullptr;
    const double number = std::strtod(value.c_str(), &end);
    if (end != value.c_str() && *end == '\0')
      j[key] = number;
    else
      j[key] = value;
  }
  return j;
}

struct Observer {
  Clock::time_point window_start{}, window_end{};
  bool measuring = false;
  std::map<std::int64_t, Clock::time_point> state_arrivals;
  std::map<std::int64_t, bool> answered;
  std::vector<double> latency_us;
  std::int64_t states = 0, commands = 0, statuses = 0, commands_for_unseen_states = 0;
  std::optional<gpmpc::controller_status_t> last_status;

  void on_state(const lcm::ReceiveBuffer*, const std::string&, const gpmpc::arm_state_t* s) {
    if (!measuring) return;
    if (state_arrivals.emplace(s->seq, Clock::now()).second) ++states;
  }
  void on_command(const lcm::ReceiveBuffer*, const std::string&, const gpmpc::arm_command_t* c) {
    const auto now = Clock::now();
    if (!measuring) {
      measuring = true;  // the first command: both processes are up
      window_start = now;
      return;
    }
    ++commands;
    const auto state = state_arrivals.find(c->state_seq);
    if (state == state_arrivals.end()) {
      ++commands_for_unseen_states;
      return;
    }
    if (!answered.emplace(c->state_seq, true).second) return;  // the same state answered again
    latency_us.push_back(std::chrono::duration<double, std::micro>(now - state->second).count());
  }
  void on_status(const lcm::ReceiveBuffer*, const std::string&, const gpmpc::controller_status_t* s) {
    if (measuring) ++statuses;
    last_status = *s;
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "gpmpc-bench-loop: gpmpc-sim and gpmpc-daemon in real time inside a private network namespace; "
      "wake-up lateness, compute time and state-to-command latency as JSON"};
  double seconds = 60.0;
  std::string builtin = "planar-joint";
  std::string out_file;
  std::string bin_dir = fs::path(argv[0]).parent_path().string();
  bool realtime = true;
  app.add_option("--seconds", seconds, "measurement time after the first command, s")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  app.add_option("--builtin", builtin, "the built-in system configuration (gpmpc-daemon --builtin)")
      ->capture_default_str();
  app.add_option("--out", out_file, "also write the JSON to this file");
  app.add_option("--bin", bin_dir, "folder of gpmpc-sim and gpmpc-daemon")->capture_default_str();
  app.add_flag("!--no-realtime", realtime, "run the daemon without --realtime (SCHED_FIFO, mlockall)");
  CLI11_PARSE(app, argc, argv);

  // Everything below opens UDP multicast: inside a private namespace only.
  const char* in_netns = std::getenv("GPMPC_IN_LCM_NETNS");
  if (in_netns == nullptr || std::strcmp(in_netns, "1") != 0) {
    std::error_code error;
    const fs::path self = fs::read_symlink("/proc/self/exe", error);
    std::vector<std::string> args = {GPMPC_LCM_NETNS, error ? std::string(argv[0]) : self.string()};
    for (int i = 1; i < argc; ++i) args.emplace_back(argv[i]);
    if (std::find(args.begin(), args.end(), "--bin") == args.end()) {
      args.emplace_back("--bin");
      args.push_back(fs::absolute(bin_dir).string());
    }
    std::vector<char*> c_args;
    for (auto& a : args) c_args.push_back(a.data());
    c_args.push_back(nullptr);
    execv(GPMPC_LCM_NETNS, c_args.data());
    std::fprintf(stderr, "gpmpc-bench-loop: cannot run %s: %s\n", GPMPC_LCM_NETNS, std::strerror(errno));
    return 1;
  }

  const fs::path sim = fs::path(bin_dir) / "gpmpc-sim", daemon = fs::path(bin_dir) / "gpmpc-daemon";
  for (const auto& p : {sim, daemon})
    if (!fs::exists(p)) {
      std::fprintf(stderr, "gpmpc-bench-loop: %s not found (--bin)\n", p.c_str());
      return 2;
    }
  char work_template[] = "/tmp/gpmpc-bench-loop.XXXXXX";
  if (mkdtemp(work_template) == nullptr) {
    std::fprintf(stderr, "gpmpc-bench-loop: mkdtemp: %s\n", std::strerror(errno));
    return 1;
  }
  const fs::path work = work_template;
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";

  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "gpmpc-bench-loop: cannot open LCM at %s\n", url.c_str());
    return 1;
  }
  Observer observer;
  lcm.subscribe(gpmpc::protocol::kStateChannel, &Observer::on_state, &observer);
  lcm.subscribe(gpmpc::protocol::kCommandChannel, &Observer::on_command, &observer);
  lcm.subscribe(gpmpc::protocol::kStatusChannel, &Observer::on_status, &observer);

  const fs::path stats = work / "daemon-stats.json";
  const pid_t sim_pid = spawn({sim.string(), "--builtin", builtin, "--mode", "realtime", "--lcm-url", url},
                              work / "sim-summary.txt", work / "sim.log");
  std::vector<std::string> daemon_args = {daemon.string(), "--builtin",   builtin, "--lcm-url", url,
                                          "--stats-json",  stats.string()};
  if (realtime) daemon_args.emplace_back("--realtime");
  const pid_t daemon_pid = spawn(daemon_args, work / "daemon.out", work / "daemon.log");
  std::fprintf(stderr, "gpmpc-bench-loop: %s, %.0f s in real time (daemon %s); logs in %s\n", builtin.c_str(), seconds,
               realtime ? "--realtime" : "normal scheduling", work.c_str());

  // Start-up (GP training, schedules) must reach the first command within 30 s.
  const auto start = Clock::now();
  double next_report = 10.0;
  bool failed = false;
  while (true) {
    lcm.handleTimeout(50);
    const auto now = Clock::now();
    if (!observer.measuring && seconds_between(start, now) > 30.0) {
      std::fprintf(stderr, "gpmpc-bench-loop: no command within 30 s of start\n");
      failed = true;
      break;
    }
    if (observer.measuring) {
      const double elapsed = seconds_between(observer.window_start, now);
      if (elapsed >= seconds) {
        observer.window_end = now;
        break;
      }
      if (elapsed >= next_report) {
        std::fprintf(stderr, "  %.0f / %.0f s\n", elapsed, seconds);
        next_report += 10.0;
      }
    }
    if (exited(sim_pid) || exited(daemon_pid)) {
      std::fprintf(stderr, "gpmpc-bench-loop: a process exited early (see %s)\n", work.c_str());
      failed = true;
      break;
    }
  }
  observer.measuring = false;
  const int daemon_exit = stop(daemon_pid, 5.0);
  const int sim_exit = stop(sim_pid, 5.0);
  if (failed) return 1;

  nlohmann::json result = {{"configuration", builtin},
                           {"seconds", seconds_between(observer.window_start, observer.window_end)},
                           {"daemon_exit", daemon_exit},
                           {"sim_exit", sim_exit}};
  std::ifstream stats_in(stats);
  if (stats_in) {
    const nlohmann::json d = nlohmann::json::parse(stats_in, nullptr, false);
    if (!d.is_discarded()) {
      for (const char* key : {"realtime_scheduling", "period_s", "steps", "wake_lateness_us", "compute_us",
                              "deadline_misses", "overruns", "qp_not_optimal", "watchdog_trips", "states_rejected"})
        if (d.contains(key)) result[key] = d[key];
    }
  }
  if (!result.contains("compute_us")) std::fprintf(stderr, "gpmpc-bench-loop: the daemon wrote no %s\n", stats.c_str());
  result["state_to_command_latency_us"] = distribution(observer.latency_us);
  result["states_observed"] = observer.states;
  result["commands_observed"] = observer.commands;
  result["states_unanswered"] = observer.states - static_cast<std::int64_t>(observer.answered.size());
  result["commands_for_unseen_states"] = observer.commands_for_unseen_states;
  result["statuses_observed"] = observer.statuses;
  const nlohmann::json sim_summary = read_key_values(work / "sim-summary.txt");
  nlohmann::json sim_part = nlohmann::json::object();
  for (const char* key :
       {"missed_release_points", "commands_accepted", "commands_ignored", "hold_engagements", "saturated_periods"})
    if (sim_summary.contains(key)) sim_part[key] = sim_summary[key];
  result["sim"] = sim_part;

  const std::string text = result.dump(2);
  std::printf("%s\n", text.c_str());
  if (!out_file.empty()) {
    std::ofstream out(out_file);
    out << text << '\n';
    if (!out) {
      std::fprintf(stderr, "gpmpc-bench-loop: cannot write %s\n", out_file.c_str());
      return 1;
    }
  }
  std::error_code ignored;
  fs::remove_all(work, ignored);
  return daemon_exit == 0 && sim_exit == 0 ? 0 : 1;
}
