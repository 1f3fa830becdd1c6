// gpmpc-fault-inject: faults between the daemon and the simulator, for the
// fault-injection scenarios (tools/fault/fault-scenarios). Run it inside the
// same private network namespace as the two programs (tools/lcm-netns).
//
//   gpmpc-fault-inject relay --map ARM_STATE=ARM_STATE_RELAYED --map ...
//       [--drop 0.1] [--delay-ms 0,4] [--seed 1] --seconds S
//     forwards each channel's raw messages to another channel, dropping a
//     fraction of them and delaying the rest by a uniform random time;
//   gpmpc-fault-inject garbage --channel ARM_STATE --channel ARM_COMMAND
//       [--rate 2000] [--start-after 3] --seconds S [--seed 1]
//     publishes bad messages: random bytes, truncated and oversized
//     messages, a wrong fingerprint, and well-formed states and commands
//     holding NaN, absurd values, a wrong joint count, or a replayed seq;
//   gpmpc-fault-inject forge [--commands] [--states] [--jump] [--torque 1e9]
//       --seconds S
//     an attacker on the bus without the key: answers each state it reads
//     with a forged command of ±torque (its seq, its session), and/or
//     sends a forged next state at once, 3 rad off, so that the real one
//     would come as a duplicate, and/or (--jump) after every fourth state
//     one a million seqs and 10⁴ s ahead (a skill's end in one packet).
// Each prints its counts at the end (also when stopped by SIGINT or SIGTERM).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <queue>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>

namespace {

using Clock = std::chrono::steady_clock;

// SIGINT or SIGTERM end a run early, with its counts printed.
volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }

// Says so on stderr when LCM did not open.
bool opened(lcm::LCM& lcm, const std::string& url) {
  if (lcm.good()) return true;
  std::fprintf(stderr, "gpmpc-fault-inject: cannot open LCM at %s\n", url.c_str());
  return false;
}

struct Delayed {
  Clock::time_point due;
  std::string channel;
  std::vector<std::uint8_t> bytes;
  bool operator>(const Delayed& other) const { return due > other.due; }
};

struct Relay {
  lcm::LCM* lcm = nullptr;
  std::map<std::string, std::string> map;
  double drop = 0.0;
  double delay_min_ms = 0.0, delay_max_ms = 0.0;
  std::mt19937_64 random;
  std::priority_queue<Delayed, std::vector<Delayed>, std::greater<>> pending;
  std::map<std::string, std::int64_t> received, dropped, forwarded;

  void on_message(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    ++received[channel];
    if (std::uniform_real_distribution<double>(0.0, 1.0)(random) < drop) {
      ++dropped[channel];
      return;
    }
    const double delay_ms = std::uniform_real_distribution<double>(delay_min_ms, delay_max_ms)(random);
    const auto* data = static_cast<const std::uint8_t*>(buffer->data);
    pending.push({Clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(delay_ms * 1e3)), map.at(channel),
                  std::vector<std::uint8_t>(data, data + buffer->data_size)});
  }

  void release_due() {
    const auto now = Clock::now();
    while (!pending.empty() && pending.top().due <= now) {
      const Delayed& d = pending.top();
      lcm->publish(d.channel, d.bytes.data(), static_cast<unsigned int>(d.bytes.size()));
      ++forwarded[d.channel];
      pending.pop();
    }
  }
};

int run_relay(const std::string& url, const std::vector<std::string>& maps, double drop, const std::string& delay,
              std::uint64_t seed, double seconds) {
  lcm::LCM lcm(url);
  if (!opened(lcm, url)) return 1;
  Relay relay;
  relay.lcm = &lcm;
  relay.drop = drop;
  relay.random.seed(seed);
  if (std::sscanf(delay.c_str(), "%lf,%lf", &relay.delay_min_ms, &relay.delay_max_ms) != 2 ||
      !(relay.delay_min_ms >= 0.0) || !(relay.delay_max_ms >= relay.delay_min_ms)) {
    std::fprintf(stderr, "gpmpc-fault-inject: --delay-ms wants MIN,MAX with 0 <= MIN <= MAX, got '%s'\n",
                 delay.c_str());
    return 2;
  }
  for (const std::string& m : maps) {
    const auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size() || m.substr(0, eq) == m.substr(eq + 1)) {
      std::fprintf(stderr, "gpmpc-fault-inject: --map wants FROM=TO with two different channels, got '%s'\n",
                   m.c_str());
      return 2;
    }
    relay.map[m.substr(0, eq)] = m.substr(eq + 1);
    lcm.subscribe(m.substr(0, eq), &Relay::on_message, &relay);
  }
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end && g_stop == 0) {
    // Wake at least every 0.5 ms so that delays are kept to that resolution.
    while (lcm.handleTimeout(0) > 0) {
    }
    relay.release_due();
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  for (const auto& [from, to] : relay.map)
    std::printf("%s->%s: received %lld, dropped %lld, forwarded %lld\n", from.c_str(), to.c_str(),
                static_cast<long long>(relay.received[from]), static_cast<long long>(relay.dropped[from]),
                static_cast<long long>(relay.forwarded[to]));
  return 0;
}

template <class Message>
std::vector<std::uint8_t> encode(const Message& m) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

// One bad message for a channel carrying states (is_state) or commands.
std::vector<std::uint8_t> bad_message(bool is_state, std::mt19937_64& random,
                                      std::map<std::string, std::int64_t>& kinds) {
  const int kind = std::uniform_int_distribution<int>(0, 7)(random);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  gpmpc::arm_state_t state{};
  state.num_joints = 2;
  state.seq = std::uniform_int_distribution<std::int64_t>(0, 2000)(random);
  state.utime = state.seq * 10000;
  gpmpc::arm_command_t command{};
  command.num_joints = 2;
  command.state_seq = std::uniform_int_distribution<std::int64_t>(0, 2000)(random);
  command.tau[0] = 1.0;
  const auto valid = [&] { return is_state ? encode(state) : encode(command); };
  switch (kind) {
    case 0: {  // random bytes of a random length
      ++kinds["random_bytes"];
      std::vector<std::uint8_t> bytes(std::uniform_int_distribution<std::size_t>(0, 600)(random));
      for (auto& b : bytes) b = static_cast<std::uint8_t>(random());
      return bytes;
    }
    case 1: {  // a valid message cut short
      ++kinds["truncated"];
      std::vector<std::uint8_t> bytes = valid();
      bytes.resize(std::uniform_int_distribution<std::size_t>(0, bytes.size() - 1)(random));
      return bytes;
    }
    case 2: {  // a valid message with bytes after it
      ++kinds["oversized"];
      std::vector<std::uint8_t> bytes = valid();
      bytes.resize(bytes.size() + 1 + std::uniform_int_distribution<std::size_t>(0, 64)(random), 0xab);
      return bytes;
    }
    case 3: {  // the wrong fingerprint
      ++kinds["wrong_fingerprint"];
      std::vector<std::uint8_t> bytes = valid();
      bytes[std::uniform_int_distribution<std::size_t>(0, 7)(random)] ^= 0x5a;
      return bytes;
    }
    case 4:  // NaN where numbers go
      ++kinds["nan"];
      state.q[0] = nan;
      command.tau[1] = nan;
      return valid();
    case 5:  // absurd magnitudes (a command's torque is clipped by the sim)
      ++kinds["absurd"];
      state.qd[1] = 1e9;
      command.tau[0] = 1e12;
      return valid();
    case 6:  // the wrong joint count
      ++kinds["joint_count"];
      state.num_joints = 7;
      command.num_joints = 5;
      return valid();
    default:  // an old or far-future seq (replayed, time jump)
      ++kinds["seq_or_time"];
      state.seq = std::uniform_int_distribution<int>(0, 1)(random) ? -5 : 1000000;
      state.utime = std::uniform_int_distribution<int>(0, 1)(random) ? 0 : 1LL << 50;
      command.state_seq = -1;
      return valid();
  }
}

int run_garbage(const std::string& url, const std::vector<std::string>& channels, double rate_hz, double start_after_s,
                double seconds, std::uint64_t seed) {
  lcm::LCM lcm(url);
  if (!opened(lcm, url)) return 1;
  std::mt19937_64 random(seed);
  std::map<std::string, std::int64_t> kinds, per_channel;
  std::this_thread::sleep_for(std::chrono::duration<double>(start_after_s));
  const auto period = std::chrono::duration<double>(1.0 / rate_hz);
  const auto start = Clock::now();
  auto next = start;
  while (Clock::now() - start < std::chrono::duration<double>(seconds) && g_stop == 0) {
    for (const std::string& channel : channels) {
      const bool is_state = channel.find("STATE") != std::string::npos;
      const std::vector<std::uint8_t> bytes = bad_message(is_state, random, kinds);
      lcm.publish(channel, bytes.data(), static_cast<unsigned int>(bytes.size()));
      ++per_channel[channel];
    }
    next += std::chrono::duration_cast<Clock::duration>(period);
    std::this_thread::sleep_until(next);
  }
  for (const auto& [channel, n] : per_channel)
    std::printf("published_%s: %lld\n", channel.c_str(), static_cast<long long>(n));
  for (const auto& [kind, n] : kinds) std::printf("kind_%s: %lld\n", kind.c_str(), static_cast<long long>(n));
  return 0;
}

struct Forger {
  static constexpr std::int32_t kForgedFlag = 1 << 30;  // an unlisted bit: how the forger knows its own
  lcm::LCM* lcm = nullptr;
  bool commands = false, states = false, jump = false;
  double torque_nm = 1e9;
  std::int64_t last_seq = -1;
  std::int64_t forged_commands = 0, forged_states = 0, forged_jumps = 0, states_read = 0;
  std::vector<std::uint8_t> buffer = std::vector<std::uint8_t>(1024);

  void on_state(const lcm::ReceiveBuffer* buffer_in, const std::string& channel) {
    gpmpc::arm_state_t state;
    if (state.decode(buffer_in->data, 0, static_cast<int>(buffer_in->data_size)) <= 0) return;
    if (state.seq == last_seq || (state.flags & kForgedFlag) != 0) return;  // a re-send, or its own forgery
    ++states_read;
    last_seq = state.seq;
    if (commands) {
      gpmpc::arm_command_t c{};
      c.seq = forged_commands;
      c.state_seq = state.seq;
      c.state_utime = state.utime;
      c.state_session_id = state.session_id;
      c.session_id = 0x0bad;
      c.num_joints = state.num_joints;
      for (int i = 0; i < state.num_joints && i < 8; ++i) c.tau[i] = (i % 2 == 0 ? 1.0 : -1.0) * torque_nm;
      c.mode = 2;
      publish("ARM_COMMAND", c);
      ++forged_commands;
    }
    if (states) {
      gpmpc::arm_state_t f = state;  // the real one's MAC comes along: it no longer fits
      for (int i = 0; i < f.num_joints && i < 8; ++i) f.q[i] += 3.0;
      f.seq = state.seq + 1;  // ahead of the real next state, so that it is taken as a duplicate
      f.utime = state.utime + 10000;
      f.flags |= kForgedFlag;
      publish(channel, f);
      ++forged_states;
    }
    if (jump && states_read % 4 == 0) {
      gpmpc::arm_state_t f = state;
      f.seq = state.seq + 1000000;
      f.utime = state.utime + 10'000'000'000;
      f.flags |= kForgedFlag;
      publish(channel, f);
      ++forged_jumps;
    }
  }

  template <class Message>
  void publish(const std::string& channel, const Message& m) {
    const int size = m.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
    if (size > 0) lcm->publish(channel, buffer.data(), static_cast<unsigned int>(size));
  }
};

int run_forge(const std::string& url, bool commands, bool states, bool jump, double torque_nm, double seconds) {
  lcm::LCM lcm(url);
  if (!opened(lcm, url)) return 1;
  Forger forger;
  forger.lcm = &lcm;
  forger.commands = commands;
  forger.states = states;
  forger.jump = jump;
  forger.torque_nm = torque_nm;
  lcm.subscribe("ARM_STATE", &Forger::on_state, &forger);
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end && g_stop == 0) lcm.handleTimeout(50);
  std::printf("states_read: %lld\nforged_commands: %lld\nforged_states: %lld\nforged_jumps: %lld\n",
              static_cast<long long>(forger.states_read), static_cast<long long>(forger.forged_commands),
              static_cast<long long>(forger.forged_states), static_cast<long long>(forger.forged_jumps));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-fault-inject: message loss, delay and garbage between gpmpc-daemon and gpmpc-sim"};
  app.require_subcommand(1);
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  app.add_option("--lcm-url", url, "LCM URL (inside a private network namespace)")->capture_default_str();
  std::uint64_t seed = 1;
  double seconds = 10.0;

  CLI::App* relay = app.add_subcommand("relay", "forward channels to others with loss and delay");
  std::vector<std::string> maps;
  double drop = 0.0;
  std::string delay = "0,0";
  relay->add_option("--map", maps, "FROM=TO, repeatable")->required();
  relay->add_option("--drop", drop, "fraction of messages dropped")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  relay->add_option("--delay-ms", delay, "MIN,MAX: each forwarded message is delayed uniformly in it")
      ->capture_default_str();
  relay->add_option("--seed", seed, "random seed")->capture_default_str();
  relay->add_option("--seconds", seconds, "run time")->required()->check(CLI::Range(0.1, 3600.0));

  CLI::App* garbage = app.add_subcommand("garbage", "publish bad messages on channels");
  std::vector<std::string> channels;
  double rate_hz = 2000.0, start_after_s = 0.0;
  garbage->add_option("--channel", channels, "channel, repeatable (STATE in the name: state-shaped messages)")
      ->required();
  garbage->add_option("--rate", rate_hz, "messages per second per channel")
      ->check(CLI::Range(1.0, 100000.0))
      ->capture_default_str();
  garbage->add_option("--start-after", start_after_s, "wait this long first, s")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  garbage->add_option("--seconds", seconds, "burst length")->required()->check(CLI::Range(0.01, 3600.0));
  garbage->add_option("--seed", seed, "random seed")->capture_default_str();

  CLI::App* forge = app.add_subcommand("forge", "forge commands and states from what the bus carries (no key)");
  bool forge_commands = false, forge_states = false, forge_jump = false;
  double torque_nm = 1e9;
  forge->add_flag("--commands", forge_commands, "answer each state with a forged command");
  forge->add_flag("--states", forge_states, "send a forged copy of each state, 3 rad off, one seq ahead");
  forge->add_flag("--jump", forge_jump, "after every fourth state, one a million seqs and 1e4 s ahead");
  forge->add_option("--torque", torque_nm, "forged torque, N m")->capture_default_str();
  forge->add_option("--seconds", seconds, "run time")->required()->check(CLI::Range(0.1, 3600.0));

  CLI11_PARSE(app, argc, argv);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  if (relay->parsed()) return run_relay(url, maps, drop, delay, seed, seconds);
  if (forge->parsed()) return run_forge(url, forge_commands, forge_states, forge_jump, torque_nm, seconds);
  return run_garbage(url, channels, rate_hz, start_after_s, seconds, seed);
}
