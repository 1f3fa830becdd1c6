// gpmpc-record: records demonstrations from the running system, the arm
// states on ARM_STATE, as the project's demonstration CSV (joint space),
// one demonstration per start and stop of the arm (or of SIGUSR1). See
// tools/record/README.md.
//
//   gpmpc-record --channel ARM_STATE --out demos.csv [--key-file bus.key]
//   gpmpc-record --config config.toml --out demos.csv --segment signal
//
// States are authenticated (with a bus key) and decoded here, fed to
// setup::DemoSegmenter, and each demonstration that ends is appended to
// the file at once (setup::DemoCsvFile). SIGINT/SIGTERM, --duration or
// --max-demos end the recording. Exit codes: 0 after a recording, 1 when
// LCM does not open or the file cannot be written, 2 for a usage or
// configuration error.
#include <poll.h>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>

#include "gpmpc/arm_state_t.hpp"
#include "gpmpc/lcm/message_auth.hpp"
#include "gpmpc/setup/demo_csv_file.hpp"
#include "gpmpc/setup/demo_segmenter.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/message_key.hpp"
#include "gpmpc/setup/stop_signals.hpp"

namespace {

using gpmpc::setup::Demonstration;

volatile std::sig_atomic_t g_toggles = 0;  // SIGUSR1s received
extern "C" void on_toggle_signal(int) { g_toggles = g_toggles + 1; }

void install_toggle_handler() {
  struct sigaction action {};
  action.sa_handler = on_toggle_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: poll returns at once
  sigaction(SIGUSR1, &action, nullptr);
}

double monotonic_s() {
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

std::string pose(const Demonstration& demo, std::size_t index) {
  std::string text = "(";
  char value[32];
  for (int j = 0; j < demo.num_joints; ++j) {
    std::snprintf(value, sizeof value, "%s%.4f", j == 0 ? "" : ", ",
                  demo.samples[index].q[static_cast<std::size_t>(j)]);
    text += value;
  }
  return text + ")";
}

// Receives the channel's messages: authenticates (with a key), decodes and
// feeds them to the segmenter.
class StateReceiver {
 public:
  StateReceiver(gpmpc::setup::DemoSegmenter& segmenter, const gpmpc::protocol::MessageAuthenticator& auth)
      : segmenter_(segmenter), auth_(auth), encoded_size_(gpmpc::arm_state_t{}.getEncodedSize()) {}

  void on_message(const lcm::ReceiveBuffer* buffer, const std::string& /*channel*/) {
    const int size = static_cast<int>(buffer->data_size);
    if (auth_.has_key() && (size != encoded_size_ || !auth_.verify(buffer->data, size))) {
      ++unauthenticated;
      return;
    }
    if (state_.decode(buffer->data, 0, size) != size) {
      ++decode_failures;
      return;
    }
    segmenter_.feed(state_, monotonic_s());
  }

  long unauthenticated = 0;
  long decode_failures = 0;

 private:
  gpmpc::setup::DemoSegmenter& segmenter_;
  const gpmpc::protocol::MessageAuthenticator& auth_;
  const int encoded_size_;
  gpmpc::arm_state_t state_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-record: record demonstrations (joint positions) from the arm states on LCM as a CSV file"};
  std::string out_path, config_path, key_file, segment = "rest";
  gpmpc::setup::RunConfig run;
  std::string lcm_url = run.lcm_url, channel = run.state_channel;
  bool force = false;
  int max_demos = 0;
  double duration_s = 0.0;
  gpmpc::setup::SegmenterSettings settings;
  app.add_option("--out", out_path, "the demonstration CSV to write (it must not exist, unless --force)")->required();
  app.add_flag("--force", force, "overwrite an existing --out");
  app.add_option("--config", config_path, "a configuration: lcm_url, state_channel and key_file from its [run]");
  auto* url_option =
      app.add_option("--lcm-url", lcm_url, "LCM provider (default the configuration's, " + lcm_url + ")");
  auto* channel_option = app.add_option("--channel", channel, "the arm_state_t channel (default ARM_STATE)");
  auto* key_option = app.add_option("--key-file", key_file, "the bus key: unauthenticated states are dropped");
  app.add_option("--segment", segment, "rest: the arm at rest separates demonstrations; signal: SIGUSR1 starts/stops")
      ->check(CLI::IsMember({"rest", "signal"}));
  app.add_option("--rest-velocity", settings.rest_velocity_radps, "at rest: every |qd| at or below this, rad/s")
      ->capture_default_str();
  app.add_option("--rest-time", settings.rest_time_s, "at rest this long (states' utime) ends a demonstration, s")
      ->capture_default_str();
  app.add_option("--gap", settings.gap_s, "no state for longer than this ends a demonstration, s")
      ->capture_default_str();
  app.add_option("--min-duration", settings.min_duration_s, "shorter demonstrations are dropped, s")
      ->capture_default_str();
  app.add_option("--max-demos", max_demos, "stop after writing N demonstrations (0: no limit)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--duration", duration_s, "stop after S wall seconds (0: until SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  settings.mode = segment == "signal" ? gpmpc::setup::SegmentMode::kSignal : gpmpc::setup::SegmentMode::kRest;

  std::string resolved_key_file = key_file;
  try {
    if (!config_path.empty()) {
      const gpmpc::setup::SystemConfig config = gpmpc::setup::load_config(config_path);
      if (url_option->count() == 0) lcm_url = config.run.lcm_url;
      if (channel_option->count() == 0) channel = config.run.state_channel;
      if (key_option->count() == 0) resolved_key_file = config.run.resolved_key_file;
    }
  } catch (const gpmpc::setup::ConfigError& e) {
    std::fprintf(stderr, "gpmpc-record: %s\n", e.what());
    return 2;
  }
  gpmpc::protocol::MessageAuthenticator auth;
  try {
    auth = gpmpc::setup::bus_authenticator(resolved_key_file);
  } catch (const gpmpc::setup::ConfigError& e) {
    std::fprintf(stderr, "gpmpc-record: %s\n", e.what());
    return 2;
  }
  std::optional<gpmpc::setup::DemoSegmenter> segmenter_or_none;
  try {
    segmenter_or_none.emplace(settings);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  gpmpc::setup::DemoSegmenter& segmenter = *segmenter_or_none;

  lcm::LCM lcm(lcm_url);
  if (!lcm.good()) {
    std::fprintf(stderr, "gpmpc-record: cannot open LCM at %s\n", lcm_url.c_str());
    return 1;
  }
  std::unique_ptr<gpmpc::setup::DemoCsvFile> file;
  try {
    file = std::make_unique<gpmpc::setup::DemoCsvFile>(out_path, channel, utc_now(), force);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "gpmpc-record: %s\n", e.what());
    return 2;
  }
  StateReceiver receiver(segmenter, auth);
  lcm.subscribe(channel, &StateReceiver::on_message, &receiver);
  gpmpc::setup::install_stop_signal_handlers();
  install_toggle_handler();
  if (!auth.has_key())
    std::fprintf(stderr, "gpmpc-record: warning: no bus key, every state on %s is taken as the arm's\n",
                 channel.c_str());
  std::fprintf(stderr, "gpmpc-record: recording %s on %s into %s (segmentation: %s)\n", channel.c_str(),
               lcm_url.c_str(), out_path.c_str(),
               settings.mode == gpmpc::setup::SegmentMode::kRest ? "rest" : "signal, SIGUSR1 starts and stops");

  int dropped = 0;
  int exit_code = 0;
  std::string stopped_by;
  // Writes what ended; false once --max-demos is reached or a write failed.
  auto write_ended = [&]() {
    for (const Demonstration& demo : segmenter.take_ended()) {
      if (max_demos > 0 && file->demos_written() >= max_demos) break;
      if (!demo.kept) {
        ++dropped;
        std::fprintf(stderr,
                     "gpmpc-record: dropped a demonstration of %.3f s, %zu samples (ended by %s): "
                     "shorter than --min-duration %g s or fewer than 2 samples\n",
                     demo.duration_s(), demo.samples.size(), to_string(demo.end), settings.min_duration_s);
        continue;
      }
      try {
        const int index = file->append(demo);
        std::fprintf(stderr, "gpmpc-record: demo %d: %.3f s, %zu samples, ended by %s, q %s -> %s\n", index,
                     demo.duration_s(), demo.samples.size(), to_string(demo.end), pose(demo, 0).c_str(),
                     pose(demo, demo.samples.size() - 1).c_str());
      } catch (const std::runtime_error& e) {
        ++dropped;
        std::fprintf(stderr, "gpmpc-record: %s\n", e.what());
        if (file->num_joints() == demo.num_joints) {  // the write itself failed
          exit_code = 1;
          stopped_by = "write failure";
          return false;
        }
      }
    }
    if (max_demos > 0 && file->demos_written() >= max_demos) {
      stopped_by = "--max-demos";
      return false;
    }
    return true;
  };

  const double start_s = monotonic_s();
  int toggles_seen = 0;
  while (stopped_by.empty()) {
    if (gpmpc::setup::stop_signal() != 0) {
      stopped_by = gpmpc::setup::stop_signal_name();
      break;
    }
    const double now_s = monotonic_s();
    if (duration_s > 0.0 && now_s - start_s >= duration_s) {
      stopped_by = "--duration";
      break;
    }
    for (; toggles_seen < g_toggles; ++toggles_seen) {
      if (settings.mode != gpmpc::setup::SegmentMode::kSignal) {
        std::fprintf(stderr, "gpmpc-record: SIGUSR1 ignored (segmentation by rest)\n");
        continue;
      }
      segmenter.toggle();
      std::fprintf(stderr, "gpmpc-record: SIGUSR1: %s\n",
                   segmenter.started() ? "recording" : "stopped, waiting for SIGUSR1");
    }
    int timeout_ms = 50;
    if (duration_s > 0.0) {
      const double left_ms = (start_s + duration_s - now_s) * 1e3;
      if (left_ms < timeout_ms) timeout_ms = left_ms < 1.0 ? 1 : static_cast<int>(left_ms);
    }
    pollfd fd{lcm.getFileno(), POLLIN, 0};
    const int ready = poll(&fd, 1, timeout_ms);
    if (ready < 0 && errno != EINTR) {
      std::fprintf(stderr, "gpmpc-record: poll failed: %s\n", std::strerror(errno));
      exit_code = 1;
      break;
    }
    // Bounded: at most this many messages before the signals are looked at again.
    for (int i = 0; ready > 0 && i < 1000 && lcm.handleTimeout(0) > 0; ++i) {
    }
    segmenter.poll(monotonic_s());
    if (!write_ended()) break;
  }
  segmenter.finish();
  if (stopped_by != "--max-demos" && stopped_by != "write failure") write_ended();

  const auto& counts = segmenter.counts();
  std::fprintf(stderr,
               "gpmpc-record: stopped by %s: wrote %d demonstrations (%ld rows) to %s, dropped %d\n"
               "gpmpc-record: states: %lld decoded, %lld re-sends, %ld unauthenticated, %ld decode failures, "
               "%lld malformed, %lld session changes, %lld gaps, %lld times going back\n",
               stopped_by.c_str(), file->demos_written(), file->rows_written(), out_path.c_str(), dropped,
               static_cast<long long>(counts.states), static_cast<long long>(counts.resends), receiver.unauthenticated,
               receiver.decode_failures, static_cast<long long>(counts.malformed),
               static_cast<long long>(counts.session_changes), static_cast<long long>(counts.gaps),
               static_cast<long long>(counts.time_backwards));
  return exit_code;
}
