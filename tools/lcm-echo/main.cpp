// gpmpc-lcm-echo: the project's LCM traffic as text, without a display
// (lcm-spy's headless stand-in). Each message of the four gpmpc types
// (recognised by its LCM fingerprint, not its channel) is printed on one
// line, as text or JSON; other payloads get a line saying they are not a
// gpmpc type; one that fails to decode gets a line saying so.
//
//   gpmpc-lcm-echo [--lcm-url URL] [--channel REGEX] [--count N] [--duration S] [--json]
//       live, from the bus (the project's URL by default)
//   gpmpc-lcm-echo --log FILE [--channel REGEX] [--count N] [--duration S] [--json]
//       from an lcm-logger log
//   gpmpc-lcm-echo --log FILE --csv --channel NAME --out FILE.csv
//       one channel of a log as CSV, one row per message; anything on
//       that channel that does not fit (another type, an undecodable or
//       unknown payload, more array entries than the first message had)
//       is an error naming the event, and no file is left behind
// --only-known skips the lines of unknown types; --key-file FILE says for
// each message whether its MAC verifies under that bus key.
#include <sys/stat.h>

#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <regex>
#include <string>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>

#include "gpmpc/lcm/message_auth.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/message_key.hpp"
#include "message_fields.hpp"
#include "message_format.hpp"

namespace {

using gpmpc::tools::Arrival;
using gpmpc::tools::DecodedMessage;
using Clock = std::chrono::steady_clock;

constexpr const char* kProgram = "gpmpc-lcm-echo";

// SIGINT or SIGTERM end a live echo cleanly.
volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }

struct Options {
  std::string lcm_url = gpmpc::setup::RunConfig{}.lcm_url;
  std::string channel;  // a regex (full match), or the CSV's channel name
  std::int64_t count = 0;
  double duration_s = 0;
  std::string log;
  bool json = false;
  bool csv = false;
  std::string out;
  bool only_known = false;
  std::string key_file;
};

// Prints each message it is shown, within --count.
class Echo {
 public:
  Echo(const Options& options, const gpmpc::protocol::MessageAuthenticator& auth)
      : options_(options), auth_(auth), has_key_(!options.key_file.empty()) {}

  void show(Arrival arrival, const void* data, int size) {
    if (done()) return;
    arrival.size = size;
    const DecodedMessage message = gpmpc::tools::decode_gpmpc_message(data, size);
    if (message.outcome == DecodedMessage::Outcome::kUnknownType && options_.only_known) return;
    if (has_key_ && message.outcome == DecodedMessage::Outcome::kDecoded) {
      arrival.mac_verified = auth_.verify(data, size);
    }
    const std::string line =
        options_.json ? gpmpc::tools::json_line(arrival, message) : gpmpc::tools::text_line(arrival, message);
    std::fwrite(line.data(), 1, line.size(), stdout);
    std::fputc('\n', stdout);
    std::fflush(stdout);
    ++shown_;
  }

  bool done() const { return options_.count > 0 && shown_ >= options_.count; }

  // lcm::LCM's raw handler.
  void on_message(const lcm::ReceiveBuffer* buffer, const std::string& channel) {
    Arrival arrival;
    arrival.channel = channel;
    arrival.receive_utime = buffer->recv_utime;
    show(arrival, buffer->data, static_cast<int>(buffer->data_size));
  }

 private:
  const Options& options_;
  const gpmpc::protocol::MessageAuthenticator& auth_;
  bool has_key_;
  std::int64_t shown_ = 0;
};

int echo_live(const Options& options, Echo& echo) {
  lcm::LCM lcm(options.lcm_url);
  if (!lcm.good()) {
    std::fprintf(stderr, "%s: cannot open LCM at %s\n", kProgram, options.lcm_url.c_str());
    return 1;
  }
  lcm.subscribe(options.channel.empty() ? ".*" : options.channel, &Echo::on_message, &echo);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  const auto start = Clock::now();
  const auto end =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.duration_s));
  while (g_stop == 0 && !echo.done()) {
    int wait_ms = 100;  // to see a signal within that
    if (options.duration_s > 0) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
      if (left <= 0) break;
      wait_ms = static_cast<int>(std::min<std::int64_t>(wait_ms, left));
    }
    if (lcm.handleTimeout(wait_ms) < 0) {
      if (g_stop != 0) break;  // the signal interrupted the wait
      std::fprintf(stderr, "%s: LCM failed while receiving\n", kProgram);
      return 1;
    }
  }
  return 0;
}

// The log's events that --channel, --count and --duration let through
// (--duration: within that many seconds of the log's first event).
class LogReader {
 public:
  LogReader(const Options& options, std::regex channel) : options_(options), channel_(std::move(channel)) {}

  bool open() {
    log_.emplace(options_.log, "r");
    if (log_->good()) return true;
    std::fprintf(stderr, "%s: cannot read the log %s\n", kProgram, options_.log.c_str());
    return false;
  }

  const lcm::LogEvent* next() {
    while (const lcm::LogEvent* event = log_->readNextEvent()) {
      if (!first_utime_) first_utime_ = event->timestamp;
      if (options_.duration_s > 0 &&
          static_cast<double>(event->timestamp - *first_utime_) > 1e6 * options_.duration_s) {
        return nullptr;
      }
      if (std::regex_match(event->channel, channel_)) return event;
    }
    return nullptr;
  }

 private:
  const Options& options_;
  std::regex channel_;
  std::optional<lcm::LogFile> log_;
  std::optional<std::int64_t> first_utime_;
};

Arrival arrival_of(const lcm::LogEvent& event) {
  Arrival arrival;
  arrival.channel = event.channel;
  arrival.receive_utime = event.timestamp;
  arrival.event = event.eventnum;
  arrival.size = event.datalen;
  return arrival;
}

int echo_log(const Options& options, Echo& echo) {
  LogReader reader(options, std::regex(options.channel.empty() ? ".*" : options.channel));
  if (!reader.open()) return 1;
  while (!echo.done()) {
    const lcm::LogEvent* event = reader.next();
    if (event == nullptr) break;
    echo.show(arrival_of(*event), event->data, event->datalen);
  }
  return 0;
}

std::string event_name(const lcm::LogEvent& event) {
  return "event " + std::to_string(event.eventnum) + " on " + event.channel;
}

// Writes one channel of the log as CSV to options.out (through a
// temporary file renamed at the end, so a failed run leaves none).
int log_to_csv(const Options& options, const gpmpc::protocol::MessageAuthenticator& auth) {
  LogReader reader(options,
                   std::regex(std::regex_replace(options.channel, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)")));
  if (!reader.open()) return 1;
  const std::string partial = options.out + ".partial";
  std::ofstream out(partial);
  if (!out) {
    std::fprintf(stderr, "%s: cannot write %s\n", kProgram, partial.c_str());
    return 1;
  }
  auto fail = [&](const std::string& why) {
    out.close();
    std::filesystem::remove(partial);
    std::fprintf(stderr, "%s: %s: %s; no CSV written\n", kProgram, options.log.c_str(), why.c_str());
    return 1;
  };
  std::optional<gpmpc::tools::CsvLayout> layout;
  std::int64_t rows = 0;
  while (options.count == 0 || rows < options.count) {
    const lcm::LogEvent* event = reader.next();
    if (event == nullptr) break;
    const DecodedMessage message = gpmpc::tools::decode_gpmpc_message(event->data, event->datalen);
    if (message.outcome == DecodedMessage::Outcome::kUnknownType) {
      return fail(event_name(*event) + ": " + std::to_string(event->datalen) + " bytes, not a gpmpc type");
    }
    if (message.outcome == DecodedMessage::Outcome::kDecodeFailed) {
      return fail(event_name(*event) + ": " + message.error);
    }
    if (!layout) {
      layout.emplace(message, !options.key_file.empty());
      out << layout->header() << '\n';
    } else if (message.type != layout->type()) {
      return fail(event_name(*event) + ": a " + message.type + " where the channel's first message was a " +
                  layout->type() + " (a CSV holds one type)");
    }
    Arrival arrival = arrival_of(*event);
    if (!options.key_file.empty()) arrival.mac_verified = auth.verify(event->data, event->datalen);
    std::string problem;
    const std::string row = layout->row(arrival, message, problem);
    if (!problem.empty()) return fail(event_name(*event) + ": " + problem + " (use --json for such a log)");
    out << row << '\n';
    ++rows;
  }
  if (!layout) return fail("no message on channel " + options.channel);
  out.close();
  if (!out) return fail("cannot write " + partial);
  std::filesystem::rename(partial, options.out);
  std::fprintf(stderr, "%s: %lld %s rows of %s written to %s\n", kProgram, static_cast<long long>(rows),
               layout->type().c_str(), options.channel.c_str(), options.out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  CLI::App app{
      "gpmpc-lcm-echo: print gpmpc's LCM messages decoded, one line each, live or from an lcm-logger log; or one "
      "channel of a log as CSV"};
  app.add_option("--lcm-url", options.lcm_url, "LCM URL to listen on (live)")->capture_default_str();
  app.add_option("--channel", options.channel,
                 "channels to show, a regular expression matching the whole name (default: all); with --csv, the "
                 "one channel's name");
  app.add_option("--count", options.count, "stop after N messages shown")->check(CLI::PositiveNumber);
  app.add_option("--duration", options.duration_s,
                 "stop after S seconds (live); with --log, show the events of the log's first S seconds")
      ->check(CLI::PositiveNumber);
  auto* log =
      app.add_option("--log", options.log, "read an lcm-logger log instead of the bus")->check(CLI::ExistingFile);
  auto* json = app.add_flag("--json", options.json, "JSON lines: every field, plus channel, type, receive_utime");
  auto* csv = app.add_flag("--csv", options.csv, "with --log, --channel and --out: that channel as CSV");
  auto* out = app.add_option("--out", options.out, "the CSV file to write (with --csv)");
  app.add_flag("--only-known", options.only_known, "skip messages of other types than gpmpc's");
  app.add_option("--key-file", options.key_file, "bus key file: also say whether each message's MAC verifies");
  json->excludes(csv);
  csv->needs(log)->needs(out);
  out->needs(csv);
  app.get_option("--lcm-url")->excludes(log);
  CLI11_PARSE(app, argc, argv);
  if (options.csv && options.channel.empty()) {
    std::fprintf(stderr, "%s: --csv needs --channel NAME (one channel, one message type per CSV)\n", kProgram);
    return 2;
  }

  gpmpc::protocol::MessageAuthenticator auth;
  try {
    if (!options.key_file.empty()) auth = gpmpc::setup::bus_authenticator(options.key_file);
    if (!options.csv && !options.channel.empty()) std::regex check(options.channel);
  } catch (const gpmpc::setup::ConfigError& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return 2;
  } catch (const std::regex_error& e) {
    std::fprintf(stderr, "%s: --channel %s is not a regular expression: %s\n", kProgram, options.channel.c_str(),
                 e.what());
    return 2;
  }
  if (options.csv) return log_to_csv(options, auth);
  Echo echo(options, auth);
  return options.log.empty() ? echo_live(options, echo) : echo_log(options, echo);
}
