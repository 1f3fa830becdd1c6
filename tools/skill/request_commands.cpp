// gpmpc-skill load, start, stop and select: skill requests to a running
// gpmpc-daemon over LCM (skill_command_t on SKILL_COMMAND), each waited for
// in the daemon's status (controller_status_t request_id and
// request_result) and printed. Exit 0 when the daemon carried the request
// out, kExitRefused when it refused it, kExitNoAnswer when no status
// answered it in time.
#include <chrono>
#include <cstdint>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include <gpmpc/controller_status_t.hpp>
#include <gpmpc/skill_command_t.hpp>

#include "gpmpc/lcm/checked_decode.hpp"
#include "gpmpc/lcm/message_auth.hpp"
#include "gpmpc/lcm/protocol.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/message_key.hpp"
#include "skill_commands.hpp"

namespace gpmpc::tools::skill {
namespace {

constexpr int kExitRefused = 3;
constexpr int kExitNoAnswer = 4;

struct BusOptions {
  std::string config_file;
  std::optional<std::string> lcm_url, key_file;
  std::string channel = protocol::kSkillCommandChannel;
  std::optional<std::string> status_channel;
  std::optional<std::int64_t> request_id;
  double timeout_s = 10.0;
};

struct Request {
  std::int32_t action = 0;
  std::string skill;
  std::string path;
};

const char* result_text(std::int32_t result) {
  switch (result) {
    case controller_status_t::REQUEST_NONE: return "no result";
    case controller_status_t::REQUEST_DONE: return "done";
    case controller_status_t::REQUEST_PENDING: return "pending";
    case controller_status_t::REQUEST_UNKNOWN_SKILL: return "refused: no loaded skill of that name";
    case controller_status_t::REQUEST_WRONG_ARM: return "refused: the skill is for another arm";
    case controller_status_t::REQUEST_LOAD_FAILED: return "refused: the file could not be loaded";
    case controller_status_t::REQUEST_INVALID: return "refused: invalid request";
    case controller_status_t::REQUEST_REPLAYED: return "refused: request id not above the newest handled";
    case controller_status_t::REQUEST_BUSY: return "refused: busy";
  }
  return "unknown result";
}

const char* mode_text(std::int32_t mode) {
  switch (mode) {
    case controller_status_t::MODE_WAITING_FOR_STATE: return "waiting for state";
    case controller_status_t::MODE_RUNNING_SKILL: return "running skill";
    case controller_status_t::MODE_HOLDING_FINAL_POSE: return "holding final pose";
    case controller_status_t::MODE_SAFE_HOLD: return "safe hold";
    case controller_status_t::MODE_NO_LEASE: return "no lease";
    case controller_status_t::MODE_STOPPED: return "stopped";
  }
  return "unknown mode";
}

// Waits on the status channel for the answer to one request id.
class StatusWatch {
 public:
  StatusWatch(std::int64_t request_id, const protocol::MessageAuthenticator& authenticator)
      : request_id_(request_id), authenticator_(authenticator) {}
  void on_status(const lcm::ReceiveBuffer* buffer, const std::string&) {
    const int size = static_cast<int>(buffer->data_size);
    if (!authenticator_.verify(buffer->data, size)) return;
    controller_status_t status;
    if (protocol::checked_decode(status, buffer->data, size) != size) return;
    if (!daemon_newest_) daemon_newest_ = status.request_id;
    if (status.request_id != request_id_) return;
    latest_ = status;
    if (status.request_result != controller_status_t::REQUEST_PENDING) answered_ = true;
  }
  bool answered() const { return answered_; }
  // The newest request id of the first status heard, before this request went out.
  const std::optional<std::int64_t>& daemon_newest() const { return daemon_newest_; }
  const std::optional<controller_status_t>& latest() const { return latest_; }

 private:
  std::int64_t request_id_;
  const protocol::MessageAuthenticator& authenticator_;
  std::optional<controller_status_t> latest_;
  std::optional<std::int64_t> daemon_newest_;
  bool answered_ = false;
};

int send_request(const BusOptions& o, const Request& r) {
  setup::RunConfig run;
  try {
    if (!o.config_file.empty()) run = setup::load_config(o.config_file).run;
    if (o.lcm_url) run.lcm_url = *o.lcm_url;
    if (o.key_file) run.resolved_key_file = *o.key_file;
    if (o.status_channel) run.status_channel = *o.status_channel;
    const protocol::MessageAuthenticator authenticator = setup::bus_authenticator(run.resolved_key_file);
    lcm::LCM lcm(run.lcm_url);
    if (!lcm.good()) {
      std::cerr << kProgram << ": LCM cannot be set up for \"" << run.lcm_url << "\"\n";
      return kExitFailure;
    }
    const std::int64_t id = o.request_id.value_or(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
            .count());
    StatusWatch watch(id, authenticator);
    lcm.subscribe(run.status_channel, &StatusWatch::on_status, &watch);

    // First a status: the daemon is up, and a status that already names
    // this id (or a later one) cannot be taken for this request's answer.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.timeout_s);
    while (!watch.daemon_newest() && std::chrono::steady_clock::now() < deadline) lcm.handleTimeout(50);
    if (!watch.daemon_newest()) {
      std::cerr << kProgram << ": no status on " << run.status_channel << " within " << o.timeout_s
                << " s (is gpmpc-daemon running on " << run.lcm_url << ", with the same bus key?)\n";
      return kExitNoAnswer;
    }
    if (*watch.daemon_newest() >= id) {
      std::cerr << kProgram << ": request id " << id << " is not above the daemon's newest, " << *watch.daemon_newest()
                << " (ids must increase; leave --request-id out to use the clock)\n";
      return kExitRefused;
    }

    skill_command_t command{};
    command.utime = id;
    command.seq = 0;
    command.request_id = id;
    command.action = r.action;
    command.skill = r.skill;
    command.path = r.path;
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(command.getEncodedSize()));
    const int size = command.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    authenticator.sign(bytes.data(), size);
    lcm.publish(o.channel, bytes.data(), static_cast<unsigned int>(size));
    std::cerr << kProgram << ": request " << id << " sent on " << o.channel << "; waiting for the answer on "
              << run.status_channel << std::endl;

    bool said_pending = false;
    while (!watch.answered() && std::chrono::steady_clock::now() < deadline) {
      lcm.handleTimeout(50);
      if (!said_pending && watch.latest() && watch.latest()->request_result == controller_status_t::REQUEST_PENDING) {
        std::cerr << kProgram << ": request " << id << " accepted, under way" << std::endl;
        said_pending = true;
      }
    }
    if (!watch.answered()) {
      std::cerr << kProgram << ": no status answered request " << id << " within " << o.timeout_s
                << " s (is gpmpc-daemon running on " << run.lcm_url << ", with the same bus key?)\n";
      return kExitNoAnswer;
    }
    const controller_status_t& s = *watch.latest();
    std::cout << "request " << id << ": " << result_text(s.request_result) << "; active skill \"" << s.active_skill
              << "\" (" << mode_text(s.mode) << ", " << static_cast<int>(s.skill_progress * 100.0 + 0.5) << " %), "
              << s.loaded_skills << " loaded, " << s.requests_refused << " refused since start-up\n";
    if (s.request_result != controller_status_t::REQUEST_DONE) {
      std::cerr << kProgram << ": the daemon refused the request; its log says why\n";
      return kExitRefused;
    }
    return 0;
  } catch (const setup::ConfigError& e) {
    std::cerr << kProgram << ": " << e.what() << "\n";
    return kExitFailure;
  }
}

void add_bus_options(CLI::App& app, BusOptions& o) {
  app.add_option("--config", o.config_file, "take the LCM URL, the status channel and the key from this [run]")
      ->check(CLI::ExistingFile);
  app.add_option("--lcm-url", o.lcm_url, "LCM URL (default: the configuration's, else the project's)");
  app.add_option("--key-file", o.key_file, "the bus key (gpmpc-keygen), when the daemon uses one");
  app.add_option("--channel", o.channel, "skill_command_t channel")->capture_default_str();
  app.add_option("--status-channel", o.status_channel, "controller_status_t channel (default CONTROLLER_STATUS)");
  app.add_option("--request-id", o.request_id, "the request's id (default: the time in us; must increase)");
  app.add_option("--timeout", o.timeout_s, "seconds to wait for the daemon's answer")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
}

}  // namespace

void add_request_commands(CLI::App& program, Commands& commands) {
  struct Parsed {
    BusOptions bus;
    Request request;
  };
  const auto add = [&](const char* name, const char* help, std::int32_t action) {
    auto parsed = std::make_shared<Parsed>();
    parsed->request.action = action;
    CLI::App* app = program.add_subcommand(name, help);
    add_bus_options(*app, parsed->bus);
    commands.push_back({app, [parsed] { return send_request(parsed->bus, parsed->request); }});
    return std::pair{app, parsed};
  };
  {
    auto [app, parsed] = add("load", "load a skill file (or a configuration, trained by the daemon) into the daemon",
                             skill_command_t::ACTION_LOAD);
    app->add_option("path", parsed->request.path, "the file, as the daemon's machine sees it")->required();
    app->add_option("--as", parsed->request.skill, "the name to load it under (default: the skill's own)");
    parsed->bus.timeout_s = 120.0;  // a configuration is trained first
  }
  {
    auto [app, parsed] = add("start", "start a loaded skill from its beginning (switching from a running one)",
                             skill_command_t::ACTION_START);
    app->add_option("skill", parsed->request.skill, "the skill's name (default: the active one)");
  }
  add("stop", "stop the running skill: the arm holds where it is", skill_command_t::ACTION_STOP);
  {
    auto [app, parsed] = add("select", "make a loaded skill the active one (it starts at once if one is running)",
                             skill_command_t::ACTION_SELECT);
    app->add_option("skill", parsed->request.skill, "the skill's name")->required();
  }
}

}  // namespace gpmpc::tools::skill
