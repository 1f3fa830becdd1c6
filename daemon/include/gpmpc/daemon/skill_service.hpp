// The daemon's skill service: the requests of SKILL_COMMAND
// (skill_command_t), checked and prepared off the real-time thread, handed
// to the control loop through a SkillMailbox (skill_requests.hpp).
//
// Per request, in order:
//   - with a bus key, the MAC is checked first; an unauthenticated request
//     is dropped, counted, and gets no result (a forger learns nothing);
//   - a request that does not decode: REQUEST_INVALID;
//   - a request_id not above the newest handled: REQUEST_REPLAYED (every
//     authentic request uses its id up, whatever comes of it);
//   - an unknown action, a name over kMaxSkillNameBytes, a path over
//     kMaxSkillPathBytes, a load without a path, a select without a name:
//     REQUEST_INVALID;
//   - ACTION_LOAD: REQUEST_PENDING at once, then the file read (a skill
//     file) or the skill trained (a configuration, .toml) on a loader
//     thread of the service's, so that a stop or a start is not kept
//     waiting behind a long training; a load while one is under way is
//     REQUEST_BUSY; a file that fails is REQUEST_LOAD_FAILED, a skill for
//     another arm (or another control period) REQUEST_WRONG_ARM, and the
//     loop adds the rest;
//   - the other actions go to the loop as they are (it knows the loaded
//     skills: REQUEST_UNKNOWN_SKILL).
// Whatever is refused, the running skill goes on.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include <lcm/lcm-cpp.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/daemon/skill_requests.hpp"
#include "gpmpc/lcm/message_auth.hpp"

namespace gpmpc::daemon {

// A skill read or trained for ACTION_LOAD: its controller, ready to run
// (warmed up, its hold damping set), and the arm it is for.
struct LoadedSkill {
  std::unique_ptr<core::SkillController> controller;
  std::string arm;  // the arm identity (setup/skill_file.hpp)
};

// A load that failed: its result (kLoadFailed, kWrongArm) and why.
class SkillLoadError : public std::runtime_error {
 public:
  SkillLoadError(RequestResult result, const std::string& what) : std::runtime_error(what), result_(result) {}
  RequestResult result() const noexcept { return result_; }

 private:
  RequestResult result_;
};

// Reads or trains the skill at a path; throws SkillLoadError.
using SkillLoader = std::function<LoadedSkill(const std::string& path)>;

struct SkillServiceOptions {
  protocol::MessageAuthenticator authenticator;
  std::string arm;  // the controller's arm identity: a skill for another is refused
  int joints = 0;
  double period_s = 0.01;
  // How long the service waits for the loop to take a request before it
  // gives up on it (a loop that no longer steps), s.
  double handover_timeout_s = 2.0;
  // Requests with an id at or below this are replays (the daemon: its
  // start time in us, so that a request recorded before it started is
  // refused; the senders' ids are their clock in us).
  std::int64_t newest_request_id = -1;
};

struct SkillServiceCounters {
  std::int64_t messages = 0;           // on the channel
  std::int64_t unauthenticated = 0;    // dropped without a result
  std::int64_t refused = 0;            // refused here (the loop counts its own)
  std::int64_t handed_over = 0;        // requests the loop carried out or refused
  std::int64_t handover_timeouts = 0;  // the loop did not take one in time
  std::int64_t loads = 0;              // skills read or trained
};

class SkillService {
 public:
  SkillService(SkillMailbox& mailbox, SkillLoader loader, SkillServiceOptions options);
  ~SkillService();  // stop()
  SkillService(const SkillService&) = delete;
  SkillService& operator=(const SkillService&) = delete;

  // One raw message of the channel. Blocks until the loop has taken what it
  // posts (at most handover_timeout_s per post); a load goes on on the
  // loader thread after its REQUEST_PENDING.
  void handle(const void* data, int size);

  // Waits for a load under way to end (tests, shutdown).
  void finish_loads();
  // No more waiting for the loop; waits for a load under way (training
  // cannot be interrupted), then returns.
  void stop();

  SkillServiceCounters counters() const;
  std::int64_t newest_request_id() const noexcept { return newest_request_id_; }

 private:
  // Posts to the loop and waits for its outcome; returns it (kNone on a
  // timeout or a stop). One post at a time, from either thread.
  RequestResult hand_over(PreparedRequest&& request);
  void refuse(std::int64_t request_id, RequestResult result, const std::string& why);
  void load(std::int64_t request_id, const skill_command_t& command, const SkillName& name);
  void count(std::int64_t SkillServiceCounters::*counter);

  SkillMailbox& mailbox_;
  SkillLoader loader_;
  SkillServiceOptions options_;
  mutable std::mutex counters_mutex_;
  SkillServiceCounters counters_;
  std::mutex hand_over_mutex_;
  std::int64_t newest_request_id_ = -1;
  std::atomic<bool> loading_{false};
  std::atomic<bool> stopping_{false};
  std::thread loader_thread_;
};

// The service on a thread of its own: its own LCM instance on the bus,
// subscribed to the skill command channel, until stop() or destruction.
class SkillServiceThread {
 public:
  // Throws std::runtime_error if LCM cannot be set up or subscribed.
  SkillServiceThread(const std::string& lcm_url, const std::string& channel, SkillService& service);
  ~SkillServiceThread();
  SkillServiceThread(const SkillServiceThread&) = delete;
  SkillServiceThread& operator=(const SkillServiceThread&) = delete;

  // Ends the LCM thread, then the service (stop()).
  void stop();

 private:
  lcm::LCM lcm_;
  SkillService& service_;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace gpmpc::daemon
