// Publishes the sample messages over a real LCM transport, and checks an
// lcm-logger log of them with lcm's C++ LogFile API: every event decodes as
// the type its channel carries and equals what was sent. Driven by
// log_roundtrip.sh inside a private network namespace, which brackets the
// samples with marker messages (channels "LOG_PROBE_MARK_*", one byte) to
// see in the log when the logger listens and when it has everything; the
// check skips those.
//
// For the Java check (check_types_jar.sh, CheckSpyTypes.java) it also
// writes each sample as C++ encodes it, <DIR>/gpmpc.<type>.bin, beside
// <DIR>/gpmpc.<type>.fields: every field's value, one "name value" or
// "name[i] value" per line (reals in their shortest exact form), for the
// Java class to be compared with field by field.
//
// Usage: lcm_log_probe publish URL ROUNDS
//        lcm_log_probe mark URL NAME        (one marker on LOG_PROBE_MARK_<NAME>)
//        lcm_log_probe check LOGFILE ROUNDS
//        lcm_log_probe samples DIR
#include <charconv>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "gpmpc/lcm/checked_decode.hpp"
#include "sample_messages.hpp"

namespace {

const std::string kMarkerPrefix = "LOG_PROBE_MARK_";

// Round r carries the samples with seq advanced by r, so that the check can
// tell rounds apart and match each event to what was sent.
template <class Message>
Message in_round(Message m, int round) {
  m.seq += round;
  return m;
}

int publish(const char* url, int rounds) {
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "lcm_log_probe: cannot open LCM at %s\n", url);
    return 1;
  }
  for (int round = 0; round < rounds; ++round) {
    const auto state = in_round(gpmpc::test::sample_arm_state(), round);
    const auto command = in_round(gpmpc::test::sample_arm_command(), round);
    const auto status = in_round(gpmpc::test::sample_controller_status(), round);
    const auto skill_command = in_round(gpmpc::test::sample_skill_command(), round);
    if (lcm.publish(gpmpc::test::kArmStateChannel, &state) != 0 ||
        lcm.publish(gpmpc::test::kArmCommandChannel, &command) != 0 ||
        lcm.publish(gpmpc::test::kControllerStatusChannel, &status) != 0 ||
        lcm.publish(gpmpc::test::kSkillCommandChannel, &skill_command) != 0) {
      std::fprintf(stderr, "lcm_log_probe: publish failed in round %d\n", round);
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return 0;
}

int mark(const char* url, const char* name) {
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "lcm_log_probe: cannot open LCM at %s\n", url);
    return 1;
  }
  const std::uint8_t byte = 0;
  return lcm.publish(kMarkerPrefix + name, &byte, 1) == 0 ? 0 : 1;
}

// Decodes one logged payload as Message and compares it, byte for byte after
// re-encoding, with the sample of the round its seq names.
template <class Message>
bool matches_a_sent_message(const lcm::LogEvent& event, const Message& sample, int rounds) {
  Message decoded{};
  const int len = gpmpc::protocol::checked_decode(decoded, event.data, event.datalen);
  if (len != event.datalen) {
    std::fprintf(stderr, "event %lld on %s: decode returned %d of %d bytes\n", static_cast<long long>(event.eventnum),
                 event.channel.c_str(), len, event.datalen);
    return false;
  }
  const std::int64_t round = decoded.seq - sample.seq;
  if (round < 0 || round >= rounds) {
    std::fprintf(stderr, "event %lld on %s: seq %lld was never sent\n", static_cast<long long>(event.eventnum),
                 event.channel.c_str(), static_cast<long long>(decoded.seq));
    return false;
  }
  const auto sent = gpmpc::test::encode_to_bytes(in_round(sample, static_cast<int>(round)));
  const auto logged = gpmpc::test::encode_to_bytes(decoded);
  if (sent != logged) {
    std::fprintf(stderr, "event %lld on %s: contents differ from what was sent\n",
                 static_cast<long long>(event.eventnum), event.channel.c_str());
    return false;
  }
  return true;
}

int check(const char* path, int rounds) {
  lcm::LogFile log(path, "r");
  if (!log.good()) {
    std::fprintf(stderr, "lcm_log_probe: cannot read log %s\n", path);
    return 1;
  }
  std::map<std::string, int> decoded_per_channel = {
      {gpmpc::test::kArmStateChannel, 0},
      {gpmpc::test::kArmCommandChannel, 0},
      {gpmpc::test::kControllerStatusChannel, 0},
      {gpmpc::test::kSkillCommandChannel, 0},
  };
  int failures = 0;
  while (const lcm::LogEvent* event = log.readNextEvent()) {
    if (event->channel.compare(0, kMarkerPrefix.size(), kMarkerPrefix) == 0) continue;
    bool ok = false;
    if (event->channel == gpmpc::test::kArmStateChannel) {
      ok = matches_a_sent_message(*event, gpmpc::test::sample_arm_state(), rounds);
    } else if (event->channel == gpmpc::test::kArmCommandChannel) {
      ok = matches_a_sent_message(*event, gpmpc::test::sample_arm_command(), rounds);
    } else if (event->channel == gpmpc::test::kControllerStatusChannel) {
      ok = matches_a_sent_message(*event, gpmpc::test::sample_controller_status(), rounds);
    } else if (event->channel == gpmpc::test::kSkillCommandChannel) {
      ok = matches_a_sent_message(*event, gpmpc::test::sample_skill_command(), rounds);
    } else {
      std::fprintf(stderr, "event %lld: unexpected channel %s\n", static_cast<long long>(event->eventnum),
                   event->channel.c_str());
    }
    if (ok) {
      ++decoded_per_channel[event->channel];
    } else {
      ++failures;
    }
  }
  for (const auto& [channel, count] : decoded_per_channel) {
    std::printf("%-18s %d of %d messages logged and decoded\n", channel.c_str(), count, rounds);
    // Loopback multicast in a private namespace loses nothing; a missing
    // message means the log or the types are wrong.
    if (count != rounds) {
      ++failures;
    }
  }
  return failures == 0 ? 0 : 1;
}

// The .fields file of one sample: "name value" lines.
class FieldsFile {
 public:
  explicit FieldsFile(const std::string& path) : out_(path) {}
  bool good() const { return static_cast<bool>(out_); }

  void integer(const char* name, std::int64_t value) { out_ << name << ' ' << value << '\n'; }
  void real(const char* name, double value) { out_ << name << ' ' << shortest(value) << '\n'; }
  void text(const char* name, const std::string& value) { out_ << name << ' ' << value << '\n'; }
  template <class T, std::size_t N>
  void integers(const char* name, const T (&values)[N]) {
    for (std::size_t i = 0; i < N; ++i)
      out_ << name << '[' << i << "] " << static_cast<std::int64_t>(values[i]) << '\n';
  }
  template <std::size_t N>
  void reals(const char* name, const double (&values)[N]) {
    for (std::size_t i = 0; i < N; ++i) out_ << name << '[' << i << "] " << shortest(values[i]) << '\n';
  }

 private:
  static std::string shortest(double value) {
    char buffer[32];
    const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
    return std::string(buffer, result.ptr);
  }
  std::ofstream out_;
};

void list_fields(const gpmpc::arm_state_t& m, FieldsFile& f) {
  f.integer("utime", m.utime);
  f.integer("seq", m.seq);
  f.integer("num_joints", m.num_joints);
  f.reals("q", m.q);
  f.reals("qd", m.qd);
  f.reals("tau_measured", m.tau_measured);
  f.integer("flags", m.flags);
  f.integer("session_id", m.session_id);
  f.integer("lease_session_id", m.lease_session_id);
  f.integers("mac", m.mac);
}

void list_fields(const gpmpc::arm_command_t& m, FieldsFile& f) {
  f.integer("utime", m.utime);
  f.integer("seq", m.seq);
  f.integer("state_seq", m.state_seq);
  f.integer("state_utime", m.state_utime);
  f.integer("num_joints", m.num_joints);
  f.reals("tau", m.tau);
  f.integer("mode", m.mode);
  f.integer("flags", m.flags);
  f.integer("session_id", m.session_id);
  f.integer("state_session_id", m.state_session_id);
  f.integers("mac", m.mac);
}

void list_fields(const gpmpc::controller_status_t& m, FieldsFile& f) {
  f.integer("utime", m.utime);
  f.integer("seq", m.seq);
  f.integer("state_seq", m.state_seq);
  f.integer("state_utime", m.state_utime);
  f.integer("mode", m.mode);
  f.integer("qp_status", m.qp_status);
  f.integer("qp_iterations", m.qp_iterations);
  f.integer("active_set_size", m.active_set_size);
  f.integer("flags", m.flags);
  f.integer("step_count", m.step_count);
  f.real("step_time_us", m.step_time_us);
  f.integer("compute_window_steps", m.compute_window_steps);
  f.real("step_time_p50_us", m.step_time_p50_us);
  f.real("step_time_p99_us", m.step_time_p99_us);
  f.real("step_time_max_us", m.step_time_max_us);
  f.integer("deadline_misses", m.deadline_misses);
  f.integers("rejected", m.rejected);
  f.integer("num_tracked", m.num_tracked);
  f.reals("tracking_error", m.tracking_error);
  f.reals("gp_mean", m.gp_mean);
  f.reals("gp_std", m.gp_std);
  f.real("skill_time_s", m.skill_time_s);
  f.integer("session_id", m.session_id);
  f.text("active_skill", m.active_skill);
  f.real("skill_progress", m.skill_progress);
  f.integer("loaded_skills", m.loaded_skills);
  f.integer("request_id", m.request_id);
  f.integer("request_result", m.request_result);
  f.integer("requests_refused", m.requests_refused);
  f.integer("skill_switches", m.skill_switches);
  f.integers("adaptive", m.adaptive);
  f.integers("mac", m.mac);
}

void list_fields(const gpmpc::skill_command_t& m, FieldsFile& f) {
  f.integer("utime", m.utime);
  f.integer("seq", m.seq);
  f.integer("request_id", m.request_id);
  f.integer("action", m.action);
  f.text("skill", m.skill);
  f.text("path", m.path);
  f.integers("mac", m.mac);
}

// A MAC that is not all zero, so that its bytes are compared too.
template <class Message>
Message with_mac(Message m) {
  for (int i = 0; i < 32; ++i) m.mac[i] = static_cast<std::uint8_t>(0x81 + 3 * i);
  return m;
}

template <class Message>
bool write_sample(const std::string& dir, const Message& m) {
  const std::string base = dir + "/gpmpc." + Message::getTypeName();
  const auto bytes = gpmpc::test::encode_to_bytes(m);
  std::ofstream bin(base + ".bin", std::ios::binary);
  bin.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  FieldsFile fields(base + ".fields");
  list_fields(m, fields);
  if (bytes.empty() || !bin || !fields.good()) {
    std::fprintf(stderr, "lcm_log_probe: cannot write %s.bin or .fields\n", base.c_str());
    return false;
  }
  return true;
}

int samples(const std::string& dir) {
  const bool ok = write_sample(dir, with_mac(gpmpc::test::sample_arm_state())) &&
                  write_sample(dir, with_mac(gpmpc::test::sample_arm_command())) &&
                  write_sample(dir, with_mac(gpmpc::test::sample_controller_status())) &&
                  write_sample(dir, with_mac(gpmpc::test::sample_skill_command()));
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "publish") == 0) {
    return publish(argv[2], std::atoi(argv[3]));
  }
  if (argc == 4 && std::strcmp(argv[1], "mark") == 0) {
    return mark(argv[2], argv[3]);
  }
  if (argc == 4 && std::strcmp(argv[1], "check") == 0) {
    return check(argv[2], std::atoi(argv[3]));
  }
  if (argc == 3 && std::strcmp(argv[1], "samples") == 0) {
    return samples(argv[2]);
  }
  std::fprintf(stderr,
               "usage: lcm_log_probe publish URL ROUNDS\n"
               "       lcm_log_probe mark URL NAME\n"
               "       lcm_log_probe check LOGFILE ROUNDS\n"
               "       lcm_log_probe samples DIR\n");
  return 2;
}
