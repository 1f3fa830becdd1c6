// gpmpc-bench-loop: the timing of the real system, against the machine's
// floor. Inside a private network namespace it starts gpmpc-sim (real
// time, 1 kHz substeps) and gpmpc-daemon (state-triggered, or --clocked),
// both with --realtime, and beside them cyclictest (Debian rt-tests) at the
// daemon's priority and period for the same time: the wake-up latency any
// real-time thread gets on this machine. Both processes write their
// per-state timestamps on CLOCK_MONOTONIC (--timing-csv), which this tool
// joins by state seq. It prints one JSON object, each figure as count,
// p50, p99, max (µs):
//   state_to_command_latency_us  at the simulator: a state's publish to the
//                                arrival of the command that answers it
//   receive_lateness_us          the state's publish to the start of the
//                                daemon's handler (the delivery and the
//                                daemon's wake-up), and its two parts where
//                                the daemon reads the socket itself:
//   receive_publish_to_kernel_us   the publish to the kernel's receive stamp
//   receive_kernel_to_handler_us   that stamp to the handler (the wake-up)
//   daemon_compute_us            the handler's start to the command's publish,
//                                and its parts decode_us, wait_us (decoded
//                                to the step's start), step_us, encode_us,
//                                publish_us
//   cyclictest_us                the floor
//   floor_ratio                  receive lateness p99 and the simulator's
//                                wake-up p99 over cyclictest's p99
//   command_delay_substeps       after how many 1 kHz substeps of its state's
//                                publish each command acted
//   daemon_first_step            the first controller step (after the
//                                daemon's warm-up) against the median step
//   authentication_cost_us       the MAC of each message type, signed and
//                                verified here (p50, p99, max over 20 000
//                                each): what the bus key adds per message.
//                                Both processes run with a fresh key unless
//                                --no-key (then "authenticated": false)
// and the daemon's and the simulator's counters (deadline misses, late
// commands, holds).
//
//   gpmpc-bench-loop [--seconds 60] [--builtin planar-joint | --config FILE] [--out FILE]
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>

#include "gpmpc/lcm/message_auth.hpp"
#include "gpmpc/lcm/protocol.hpp"
#include "gpmpc/setup/message_key.hpp"
#include <gpmpc/arm_command_t.hpp>

namespace {

namespace fs = std::filesystem;

std::int64_t monotonic_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000 + t.tv_nsec;
}

double percentile(const std::vector<double>& sorted, double p) {
  const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(sorted.size())));
  return sorted[std::min(sorted.size() - 1, std::max<std::size_t>(rank, 1) - 1)];
}

nlohmann::json distribution(std::vector<double> samples) {
  nlohmann::json d = {{"count", samples.size()}};
  if (samples.empty()) return d;
  std::sort(samples.begin(), samples.end());
  d["p50"] = percentile(samples, 50);
  d["p99"] = percentile(samples, 99);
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
    execvp(args[0], args.data());
    std::fprintf(stderr, "exec %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  return pid;
}

// The exit status (or 128 + signal), waiting up to timeout_s, then SIGKILL.
int wait_for_exit(pid_t pid, double timeout_s) {
  const auto start = std::chrono::steady_clock::now();
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > timeout_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return 128 + SIGKILL;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int stop(pid_t pid, double timeout_s) {
  kill(pid, SIGINT);
  return wait_for_exit(pid, timeout_s);
}

bool exited(pid_t pid) {
  int status = 0;
  return waitpid(pid, &status, WNOHANG) == pid;
}

// The kernel's DAMON monitors that are running (sysfs), with their
// sampling interval. A DAMON monitor of physical memory clears the
// accessed bits of sampled pages every sample interval; in a virtual
// machine the next touch of such a page can cost a fault the guest does
// not see, and a loop that touches more pages per wake-up than cyclictest
// pays more of it (daemon/README.md, "Measured").
nlohmann::json running_damon_monitors() {
  nlohmann::json monitors = nlohmann::json::array();
  const fs::path root = "/sys/kernel/mm/damon/admin/kdamonds";
  std::error_code error;
  if (!fs::is_directory(root, error)) return monitors;
  const auto text_of = [](const fs::path& p) {
    std::ifstream in(p);
    std::string word;
    in >> word;
    return word;
  };
  for (const auto& kdamond : fs::directory_iterator(root, error)) {
    if (!kdamond.is_directory() || text_of(kdamond.path() / "state") != "on") continue;
    nlohmann::json m = {{"kdamond", kdamond.path().filename().string()}};
    const fs::path context = kdamond.path() / "contexts" / "0";
    m["operations"] = text_of(context / "operations");
    const std::string sample = text_of(context / "monitoring_attrs" / "intervals" / "sample_us");
    long long sample_us = 0;
    if (std::from_chars(sample.data(), sample.data() + sample.size(), sample_us).ec == std::errc())
      m["sample_us"] = sample_us;
    monitors.push_back(m);
  }
  return monitors;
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

// A CSV of integers with a header line: column name → values.
std::map<std::string, std::vector<std::int64_t>> read_integer_csv(const fs::path& path) {
  std::map<std::string, std::vector<std::int64_t>> columns;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error("cannot read " + path.string());
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string name; std::getline(header, name, ',');) names.push_back(name);
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::size_t i = 0;
    for (std::string cell; std::getline(row, cell, ',') && i < names.size(); ++i)
      columns[names[i]].push_back(std::strtoll(cell.c_str(), nullptr, 10));
  }
  return columns;
}

std::vector<std::int64_t> column(const std::map<std::string, std::vector<std::int64_t>>& csv, const std::string& name,
                                 const fs::path& path) {
  const auto it = csv.find(name);
  if (it == csv.end()) throw std::runtime_error(path.string() + " has no column " + name);
  return it->second;
}

// cyclictest's --histfile: "bucket count" lines in µs, '#' comments; the
// overflow count and the exact maximum come from the comments.
nlohmann::json read_cyclictest_histogram(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::pair<int, std::int64_t>> buckets;
  std::int64_t total = 0, overflows = 0;
  double max_us = 0.0;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      const auto number_after = [&line](const char* key) -> std::optional<double> {
        const auto at = line.find(key);
        if (at == std::string::npos) return std::nullopt;
        return std::strtod(line.c_str() + at + std::strlen(key), nullptr);
      };
      if (const auto m = number_after("# Max Latencies:")) max_us = *m;
      if (const auto o = number_after("# Histogram Overflows:")) overflows = static_cast<std::int64_t>(*o);
      continue;
    }
    int bucket = 0;
    long long count = 0;
    if (std::sscanf(line.c_str(), "%d %lld", &bucket, &count) == 2 && count > 0) {
      buckets.emplace_back(bucket, count);
      total += count;
    }
  }
  nlohmann::json d = {{"count", total + overflows}};
  if (total + overflows == 0) return d;
  const auto at = [&](double p) {
    const auto rank = static_cast<std::int64_t>(std::ceil(p / 100.0 * static_cast<double>(total + overflows)));
    std::int64_t seen = 0;
    for (const auto& [bucket, count] : buckets) {
      seen += count;
      if (seen >= rank) return static_cast<double>(bucket);
    }
    return max_us;  // in the overflow
  };
  d["p50"] = at(50);
  d["p99"] = at(99);
  d["max"] = max_us;
  d["overflows"] = overflows;
  return d;
}

// Listens only until the first command (both processes are up): every
// LCM socket on the group receives every message, and a listener during the
// measurement would add its delivery to each publish.
struct StartWatcher {
  bool measuring = false;
  std::int64_t window_start_ns = 0;

  void on_command(const lcm::ReceiveBuffer*, const std::string&, const gpmpc::arm_command_t*) {
    if (measuring) return;
    measuring = true;
    window_start_ns = monotonic_ns();
  }
};

struct Settings {
  double seconds = 60.0;
  std::string builtin = "planar-joint";
  std::string config_file;
  std::string out_file;
  std::string bin_dir;
  bool realtime = true;
  bool clocked = false;
  bool lcm_receive = false;
  bool keep_work = false;
  bool cyclictest = true;
  bool key = true;  // both processes authenticate with a fresh bus key
  int priority = 80;
  int cyclictest_interval_us = 10000;  // the skills' 10 ms period
  // Both processes (and cyclictest) on one CPU: a state and its answer then
  // wake threads without an inter-processor interrupt.
  int cpu = 1;
};

// Signing and verifying one encoded message of each type, µs per call.
template <class Message>
nlohmann::json mac_cost(const gpmpc::protocol::MessageAuthenticator& auth) {
  constexpr int kRuns = 20000;
  const Message message{};
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(message.getEncodedSize()));
  const int size = message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  std::vector<double> sign_us, verify_us;
  sign_us.reserve(kRuns);
  verify_us.reserve(kRuns);
  bool verified = true;
  for (int k = 0; k < kRuns; ++k) {
    bytes[16] = static_cast<std::uint8_t>(k);  // a different message each time
    const std::int64_t t0 = monotonic_ns();
    auth.sign(bytes.data(), size);
    const std::int64_t t1 = monotonic_ns();
    verified = auth.verify(bytes.data(), size) && verified;
    const std::int64_t t2 = monotonic_ns();
    sign_us.push_back(static_cast<double>(t1 - t0) * 1e-3);
    verify_us.push_back(static_cast<double>(t2 - t1) * 1e-3);
  }
  if (!verified) throw std::runtime_error("a signed message did not verify");
  return {{"bytes", size}, {"sign", distribution(sign_us)}, {"verify", distribution(verify_us)}};
}

nlohmann::json authentication_cost() {
  const gpmpc::protocol::MessageAuthenticator auth(gpmpc::protocol::new_message_key());
  return {{"arm_state_t", mac_cost<gpmpc::arm_state_t>(auth)},
          {"arm_command_t", mac_cost<gpmpc::arm_command_t>(auth)},
          {"controller_status_t", mac_cost<gpmpc::controller_status_t>(auth)},
          {"note",
           "per state answered: the daemon verifies the state and signs the command and the status, the simulator "
           "signs the state and verifies the command"}};
}

// The per-state figures from both processes' timing files, for the states
// published within [from_ns, to_ns].
nlohmann::json join_timings(const fs::path& sim_csv, const fs::path& daemon_csv, std::int64_t from_ns,
                            std::int64_t to_ns, double substep_us) {
  const auto sim = read_integer_csv(sim_csv);
  const auto daemon = read_integer_csv(daemon_csv);
  const auto seq = column(sim, "seq", sim_csv), published = column(sim, "publish_ns", sim_csv),
             answered = column(sim, "first_answer_ns", sim_csv), applied = column(sim, "applied_substep", sim_csv);
  std::map<std::int64_t, std::size_t> daemon_row;  // state seq → row
  const auto state_seq = column(daemon, "state_seq", daemon_csv), received = column(daemon, "received_ns", daemon_csv),
             kernel_received = column(daemon, "kernel_received_ns", daemon_csv),
             decoded = column(daemon, "decoded_ns", daemon_csv),
             step_start = column(daemon, "step_start_ns", daemon_csv),
             stepped = column(daemon, "stepped_ns", daemon_csv), encoded = column(daemon, "encoded_ns", daemon_csv),
             published_cmd = column(daemon, "published_ns", daemon_csv);
  for (std::size_t i = 0; i < state_seq.size(); ++i)
    if (state_seq[i] >= 0) daemon_row.emplace(state_seq[i], i);

  std::vector<double> latency, receive, to_kernel, kernel_to_handler, compute, decode, wait, step, encode, publish;
  std::map<std::int64_t, std::int64_t> delay_counts;
  std::int64_t states = 0, unanswered = 0, not_stepped = 0;
  const auto us = [](std::int64_t a, std::int64_t b) { return static_cast<double>(b - a) * 1e-3; };
  for (std::size_t i = 0; i < seq.size(); ++i) {
    if (published[i] < from_ns || published[i] > to_ns) continue;
    ++states;
    if (answered[i] < 0) {
      ++unanswered;
    } else {
      latency.push_back(us(published[i], answered[i]));
      ++delay_counts[applied[i]];
    }
    const auto row = daemon_row.find(seq[i]);
    if (row == daemon_row.end()) {
      ++not_stepped;
      continue;
    }
    const std::size_t r = row->second;
    receive.push_back(us(published[i], received[r]));
    if (kernel_received[r] > 0) {
      to_kernel.push_back(us(published[i], kernel_received[r]));
      kernel_to_handler.push_back(us(kernel_received[r], received[r]));
    }
    compute.push_back(us(received[r], published_cmd[r]));
    decode.push_back(us(received[r], decoded[r]));
    wait.push_back(us(decoded[r], step_start[r]));
    step.push_back(us(step_start[r], stepped[r]));
    encode.push_back(us(stepped[r], encoded[r]));
    publish.push_back(us(encoded[r], published_cmd[r]));
  }
  // The daemon's first controller step (before the window: it answers the
  // first state) against the median of every controller step.
  std::vector<double> all_steps;
  std::optional<double> first_step;
  for (std::size_t i = 0; i < state_seq.size(); ++i) {
    if (state_seq[i] < 0) continue;
    all_steps.push_back(us(step_start[i], stepped[i]));
    if (!first_step) first_step = all_steps.back();
  }
  nlohmann::json first = nlohmann::json::object();
  if (first_step) {
    std::sort(all_steps.begin(), all_steps.end());
    const double median = percentile(all_steps, 50);
    first = {{"first_step_us", *first_step}, {"median_step_us", median}, {"ratio", *first_step / median}};
  }
  nlohmann::json delays = nlohmann::json::object();
  for (const auto& [substeps, count] : delay_counts) delays[std::to_string(substeps)] = count;
  return {{"states", states},
          {"states_unanswered", unanswered},
          {"states_not_stepped_by_the_daemon", not_stepped},
          {"state_to_command_latency_us", distribution(latency)},
          {"receive_lateness_us", distribution(receive)},
          {"receive_publish_to_kernel_us", distribution(to_kernel)},
          {"receive_kernel_to_handler_us", distribution(kernel_to_handler)},
          {"daemon_compute_us",
           {{"total", distribution(compute)},
            {"decode_us", distribution(decode)},
            {"wait_us", distribution(wait)},
            {"step_us", distribution(step)},
            {"encode_us", distribution(encode)},
            {"publish_us", distribution(publish)}}},
          {"command_delay_substeps", delays},
          {"daemon_first_step", first},
          {"substep_us", substep_us}};
}

std::optional<double> number_at(const nlohmann::json& j, const std::vector<std::string>& path) {
  const nlohmann::json* at = &j;
  for (const auto& key : path) {
    if (!at->is_object() || !at->contains(key)) return std::nullopt;
    at = &(*at)[key];
  }
  if (!at->is_number()) return std::nullopt;
  return at->get<double>();
}

int run(const Settings& s) {
  const fs::path sim = fs::path(s.bin_dir) / "gpmpc-sim", daemon = fs::path(s.bin_dir) / "gpmpc-daemon";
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

  std::optional<lcm::LCM> lcm;
  lcm.emplace(url);
  if (!lcm->good()) {
    std::fprintf(stderr, "gpmpc-bench-loop: cannot open LCM at %s\n", url.c_str());
    return 1;
  }
  StartWatcher observer;
  lcm->subscribe(gpmpc::protocol::kCommandChannel, &StartWatcher::on_command, &observer);

  std::vector<std::string> configuration = {"--builtin", s.builtin};
  if (!s.config_file.empty()) configuration = {"--config", fs::absolute(s.config_file).string()};
  const fs::path stats = work / "daemon-stats.json", sim_timing = work / "sim-timing.csv",
                 daemon_timing = work / "daemon-timing.csv", histogram = work / "cyclictest.hist";
  std::vector<std::string> sim_args = {sim.string(), "--mode",       "realtime",         "--lcm-url",
                                       url,          "--timing-csv", sim_timing.string()};
  std::vector<std::string> daemon_args = {daemon.string(), "--lcm-url",           url, "--stats-json", stats.string(),
                                          "--timing-csv",  daemon_timing.string()};
  for (auto* args : {&sim_args, &daemon_args})
    args->insert(args->begin() + 1, configuration.begin(), configuration.end());
  if (s.key) {
    const fs::path key = work / "bus.key";
    gpmpc::setup::write_new_message_key(key.string());
    for (auto* args : {&sim_args, &daemon_args}) args->insert(args->end(), {"--key-file", key.string()});
  }
  if (s.realtime) {
    // The simulator one below the daemon, as run-over-lcm runs them: the
    // daemon's threads, woken by a state, need not wait for the
    // simulator's to finish.
    sim_args.insert(sim_args.end(), {"--realtime", "--priority", std::to_string(s.priority - 1)});
    daemon_args.insert(daemon_args.end(), {"--realtime", "--priority", std::to_string(s.priority)});
  }
  if (s.clocked) daemon_args.emplace_back("--clocked");
  if (s.lcm_receive) daemon_args.emplace_back("--lcm-receive");
  if (s.cpu >= 0)
    for (auto* args : {&sim_args, &daemon_args}) args->insert(args->end(), {"--cpu", std::to_string(s.cpu)});
  const pid_t sim_pid = spawn(sim_args, work / "sim-summary.txt", work / "sim.log");
  const pid_t daemon_pid = spawn(daemon_args, work / "daemon.out", work / "daemon.log");
  const std::string what = s.config_file.empty() ? s.builtin : s.config_file;
  std::fprintf(stderr, "gpmpc-bench-loop: %s, %.0f s in real time (%s, daemon %s); logs in %s\n", what.c_str(),
               s.seconds, s.realtime ? "--realtime" : "normal scheduling",
               s.clocked ? "clock-triggered" : "state-triggered", work.c_str());

  // Start-up (GP training, schedules) must reach the first command within 60 s.
  const std::int64_t start_ns = monotonic_ns();
  std::int64_t window_end_ns = 0;
  double next_report = 10.0;
  bool failed = false;
  std::optional<pid_t> cyclictest_pid;
  while (true) {
    if (lcm) {
      lcm->handleTimeout(50);
      if (observer.measuring) lcm.reset();
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    const std::int64_t now = monotonic_ns();
    if (!observer.measuring && now - start_ns > 60'000'000'000) {
      std::fprintf(stderr, "gpmpc-bench-loop: no command within 60 s of start\n");
      failed = true;
      break;
    }
    if (observer.measuring) {
      if (s.cyclictest && !cyclictest_pid) {
        // The same priority and period as the daemon, for the same time.
        const auto period_us = std::to_string(s.cyclictest_interval_us);
        std::vector<std::string> args = {"cyclictest",
                                         "-m",
                                         "-q",
                                         "-p",
                                         std::to_string(s.priority),
                                         "-i",
                                         period_us,
                                         "-D",
                                         std::to_string(static_cast<int>(std::ceil(s.seconds))),
                                         "-h",
                                         "20000",
                                         "--histfile=" + histogram.string()};
        if (s.cpu >= 0) args.insert(args.end(), {"-a", std::to_string(s.cpu)});
        cyclictest_pid = spawn(args, work / "cyclictest.out", work / "cyclictest.log");
      }
      const double elapsed = static_cast<double>(now - observer.window_start_ns) * 1e-9;
      if (elapsed >= s.seconds) {
        window_end_ns = now;
        break;
      }
      if (elapsed >= next_report) {
        std::fprintf(stderr, "  %.0f / %.0f s\n", elapsed, s.seconds);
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
  const int daemon_exit = stop(daemon_pid, 10.0);
  const int sim_exit = stop(sim_pid, 10.0);
  const int cyclictest_exit = cyclictest_pid ? wait_for_exit(*cyclictest_pid, 15.0) : -1;
  if (failed) return 1;

  nlohmann::json result = {{"configuration", what},
                           {"trigger", s.clocked ? "clock" : "state"},
                           {"state_receive", s.lcm_receive ? "LCM" : "own socket"},
                           {"realtime", s.realtime},
                           {"cpu", s.cpu},
                           {"seconds", static_cast<double>(window_end_ns - observer.window_start_ns) * 1e-9},
                           {"daemon_exit", daemon_exit},
                           {"sim_exit", sim_exit}};
  const nlohmann::json sim_summary = read_key_values(work / "sim-summary.txt");
  double substep_us = 1000.0;
  if (const auto sub = number_at(sim_summary, {"substep_us"})) substep_us = *sub;
  try {
    result.update(join_timings(sim_timing, daemon_timing, observer.window_start_ns, window_end_ns, substep_us));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-bench-loop: %s (logs in %s)\n", e.what(), work.c_str());
    return 1;
  }
  std::ifstream stats_in(stats);
  const nlohmann::json d = stats_in ? nlohmann::json::parse(stats_in, nullptr, false) : nlohmann::json();
  if (d.is_object()) {
    nlohmann::json part = nlohmann::json::object();
    for (const char* key : {"realtime_scheduling", "period_s", "steps", "wake_lateness_us", "compute_us", "step_us",
                            "deadline_misses", "late_answers", "missed_release_points", "superseded_states", "overruns",
                            "qp_not_optimal", "watchdog_trips", "states_rejected"})
      if (d.contains(key)) part[key] = d[key];
    result["daemon"] = part;
  } else {
    std::fprintf(stderr, "gpmpc-bench-loop: the daemon wrote no %s\n", stats.c_str());
  }
  nlohmann::json sim_part = nlohmann::json::object();
  for (auto it = sim_summary.begin(); it != sim_summary.end(); ++it)
    if (it.key() != "mode" && it.key() != "stopped_by") sim_part[it.key()] = it.value();
  result["sim"] = sim_part;
  result["authenticated"] = s.key;
  result["authentication_cost_us"] = authentication_cost();
  result["damon_monitors_running"] = running_damon_monitors();
  if (!result["damon_monitors_running"].empty())
    std::fprintf(stderr,
                 "gpmpc-bench-loop: a DAMON monitor ran during the measurement (damon_monitors_running): expect a "
                 "tail of late states once per sample interval (daemon/README.md)\n");

  if (cyclictest_pid) {
    result["cyclictest_exit"] = cyclictest_exit;
    const nlohmann::json floor = read_cyclictest_histogram(histogram);
    result["cyclictest_us"] = floor;
    const auto floor_p99 = number_at(floor, {"p99"});
    nlohmann::json ratio = nlohmann::json::object();
    if (floor_p99 && *floor_p99 > 0.0) {
      if (const auto r = number_at(result, {"receive_lateness_us", "p99"}))
        ratio["receive_lateness_p99"] = *r / *floor_p99;
      if (const auto w = number_at(sim_summary, {"wake_lateness_p99_us"}))
        ratio["sim_wake_lateness_p99"] = *w / *floor_p99;
    }
    result["floor_ratio"] = ratio;
    if (cyclictest_exit != 0)
      std::fprintf(stderr, "gpmpc-bench-loop: cyclictest exited with %d (see %s)\n", cyclictest_exit, work.c_str());
  }

  const std::string text = result.dump(2);
  std::printf("%s\n", text.c_str());
  if (!s.out_file.empty()) {
    std::ofstream out(s.out_file);
    out << text << '\n';
    if (!out) {
      std::fprintf(stderr, "gpmpc-bench-loop: cannot write %s\n", s.out_file.c_str());
      return 1;
    }
  }
  if (s.keep_work) {
    std::fprintf(stderr, "gpmpc-bench-loop: the timing files and logs stay in %s\n", work.c_str());
  } else {
    std::error_code ignored;
    fs::remove_all(work, ignored);
  }
  return daemon_exit == 0 && sim_exit == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "gpmpc-bench-loop: gpmpc-sim and gpmpc-daemon in real time inside a private network namespace, beside "
      "cyclictest; state-to-command latency, the daemon's compute in parts and the ratio to the machine's floor, "
      "as JSON"};
  Settings s;
  s.bin_dir = fs::path(argv[0]).parent_path().string();
  app.add_option("--seconds", s.seconds, "measurement time after the first command, s")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  auto* config_option = app.add_option("--config", s.config_file,
                                       "a configuration file for both processes (e.g. config/lasa-gshape.toml)")
                            ->check(CLI::ExistingFile);
  app.add_option("--builtin", s.builtin, "the built-in configuration for both processes")
      ->excludes(config_option)
      ->capture_default_str();
  app.add_option("--out", s.out_file, "also write the JSON to this file");
  app.add_option("--bin", s.bin_dir, "folder of gpmpc-sim and gpmpc-daemon")->capture_default_str();
  app.add_flag("!--no-realtime", s.realtime, "run both processes without --realtime (SCHED_FIFO, mlockall)");
  app.add_option("--priority", s.priority, "SCHED_FIFO priority of the daemon and cyclictest (the simulator: one less)")
      ->check(CLI::Range(2, 90))
      ->capture_default_str();
  app.add_flag("--clocked", s.clocked, "run the daemon --clocked (its own 100 Hz clock) instead of state-triggered");
  app.add_flag("--lcm-receive", s.lcm_receive,
               "run the daemon --lcm-receive (states through LCM's receive thread) instead of its own socket");
  app.add_flag("--keep", s.keep_work,
               "keep the work folder (both processes' per-state timing CSVs, their logs, cyclictest's histogram)");
  app.add_flag("!--no-cyclictest", s.cyclictest, "do not run cyclictest beside the loop");
  app.add_flag("!--no-key", s.key, "run both processes without a bus key (a trusted bus), to compare");
  app.add_option("--cpu", s.cpu, "the CPU of the simulator, the daemon and cyclictest; -1: not pinned")
      ->check(CLI::Range(-1, 1023))
      ->capture_default_str();
  app.add_option("--cyclictest-interval", s.cyclictest_interval_us, "cyclictest's period, us (the control period)")
      ->check(CLI::Range(100, 1000000))
      ->capture_default_str();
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
      args.push_back(fs::absolute(s.bin_dir).string());
    }
    std::vector<char*> c_args;
    for (auto& a : args) c_args.push_back(a.data());
    c_args.push_back(nullptr);
    execv(GPMPC_LCM_NETNS, c_args.data());
    std::fprintf(stderr, "gpmpc-bench-loop: cannot run %s: %s\n", GPMPC_LCM_NETNS, std::strerror(errno));
    return 1;
  }
  try {
    return run(s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-bench-loop: %s\n", e.what());
    return 1;
  }
}
