// Publishes the sample messages over a real LCM transport, and checks an
// lcm-logger log of them with lcm's C++ LogFile API: every event decodes as
// the type its channel carries and equals what was sent. Driven by
// log_roundtrip.sh inside a private network namespace, which brackets the
// samples with marker messages (channels "LOG_PROBE_MARK_*", one byte) to
// see in the log when the logger listens and when it has everything; the
// check skips those.
//
// Usage: lcm_log_probe publish URL ROUNDS
//        lcm_log_probe mark URL NAME        (one marker on LOG_PROBE_MARK_<NAME>)
//        lcm_log_probe check LOGFILE ROUNDS
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <lcm/lcm-cpp.hpp>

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
    if (lcm.publish(gpmpc::test::kArmStateChannel, &state) != 0 ||
        lcm.publish(gpmpc::test::kArmCommandChannel, &command) != 0 ||
        lcm.publish(gpmpc::test::kControllerStatusChannel, &status) != 0) {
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
  const int len = decoded.decode(event.data, 0, event.datalen);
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
  std::fprintf(stderr,
               "usage: lcm_log_probe publish URL ROUNDS\n"
               "       lcm_log_probe mark URL NAME\n"
               "       lcm_log_probe check LOGFILE ROUNDS\n");
  return 2;
}
