// gpmpc-fuzz-skill-request: raw SKILL_COMMAND payloads through the daemon's
// SkillService::handle, the check and preparation of every skill request
// before the control loop carries it out. The input is a mode byte (bit 0:
// the service has the bus key) and a sequence of payloads
// (payload_frames.hpp), one service per input, so that request ids and the
// loaded skills carry from one payload to the next.
//
// Nothing touches the disk: the loader makes a small stand-in controller,
// or fails, as the path's last character says (stand_in_loader below). The
// control loop's side runs on a thread of its own and takes each posted
// request at once, carrying it out as ControlLoop::carry_out does (a table
// of at most kMaxLoadedSkills names, the running one not replaced).
//
// Beyond crashes and undefined behaviour the target traps when, for one
// payload:
//   - a keyed service lets an unsigned payload post anything (each payload
//     is given to it as it is, then signed with the key);
//   - an authentic payload gets no result, or more than one (a load may
//     report PENDING first), or one for another request id, or one other
//     than the one the request's own decode calls for (REQUEST_INVALID with
//     id -1 for a payload that does not decode, REQUEST_REPLAYED for an id
//     not above the newest);
//   - a report (a refusal, or PENDING) carries a controller, or a load
//     reaches the loop without one;
//   - the loader runs for anything but a load;
//   - afterwards the mailbox is not empty, or a stand-in controller lives
//     anywhere but in the loop's table (one left in the mailbox, or leaked).
// The service polls the mailbox every 0.5 ms while it waits for the loop,
// so a request costs that much at least: this target runs at about a
// hundred inputs a second, far slower than the others.
#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gpmpc/skill_command_t.hpp>
#include <spdlog/spdlog.h>

#include "bus_key.hpp"
#include "gpmpc/daemon/skill_requests.hpp"
#include "gpmpc/daemon/skill_service.hpp"
#include "gpmpc/lcm/checked_decode.hpp"
#include "gpmpc/lcm/message_auth.hpp"
#include "payload_frames.hpp"

namespace {

using gpmpc::daemon::PreparedRequest;
using gpmpc::daemon::RequestResult;
using gpmpc::daemon::SkillAction;
using gpmpc::daemon::SkillMailbox;
using gpmpc::daemon::SkillName;

constexpr const char* kArm = "planar2, 2 joints";
constexpr int kJoints = 2;
constexpr double kPeriodS = 0.01;
// A bound on the work of one input: each request is a hand-over or two.
constexpr int kMaxPayloads = 32;

std::atomic<int> live_controllers{0};

// A controller that is never stepped: only its spec (joints, period, name)
// matters to the service and the loop. Counts its instances.
class StandInController : public gpmpc::core::SkillController {
 public:
  explicit StandInController(gpmpc::core::SkillSpec spec) : SkillController(std::move(spec)) { ++live_controllers; }
  ~StandInController() override { --live_controllers; }
  const gpmpc::core::SkillStepOutput& step(double, const Eigen::Ref<const Eigen::VectorXd>&,
                                           const Eigen::Ref<const Eigen::VectorXd>&) noexcept override {
    __builtin_trap();
  }
  void reset() noexcept override {}
  void set_hold_damping(double) noexcept override {}
  void model_gravity(const Eigen::Ref<const Eigen::VectorXd>&,
                     Eigen::Ref<Eigen::VectorXd> tau) const noexcept override {
    tau.setZero();
  }
  const gpmpc::core::TimeGp& gp(int) const override { __builtin_trap(); }
  const gpmpc::core::HorizonScheduleData& schedule(int) const override { __builtin_trap(); }
};

// What the loader does with a path, by its last character: '1'..'7' one of
// the failures below, anything else a controller for this arm named "fuzz-skill".
//   '1' SkillLoadError(kLoadFailed)   '2' SkillLoadError(kWrongArm)
//   '3' std::runtime_error            '4' no controller
//   '5' a controller for the WAM      '6' one at another control period
//   '7' one whose name is too long for a request (kMaxSkillNameBytes)
int loader_calls = 0;
gpmpc::daemon::LoadedSkill stand_in_loader(const std::string& path) {
  ++loader_calls;
  gpmpc::core::SkillSpec spec;
  spec.name = "fuzz-skill";
  spec.period_s = kPeriodS;
  gpmpc::daemon::LoadedSkill loaded;
  loaded.arm = kArm;
  switch (path.empty() ? '\0' : path.back()) {
    case '1': throw gpmpc::daemon::SkillLoadError(RequestResult::kLoadFailed, path + ": damaged");
    case '2': throw gpmpc::daemon::SkillLoadError(RequestResult::kWrongArm, path + ": for another arm");
    case '3': throw std::runtime_error(path + ": unexpected");
    case '4': return loaded;
    case '5':
      spec.model.kind = gpmpc::core::ArmKind::kWam4;
      loaded.arm = "wam4, 4 joints";
      break;
    case '6': spec.period_s = 2 * kPeriodS; break;
    case '7': spec.name.assign(gpmpc::protocol::kMaxSkillNameBytes + 1, 'n'); break;
    default: break;
  }
  loaded.controller = std::make_unique<StandInController>(std::move(spec));
  return loaded;
}

// One request as the loop took it.
struct Taken {
  std::int64_t request_id;
  SkillAction action;
  RequestResult posted_result;  // kReport: the service's result
  bool had_controller;
  RequestResult outcome;  // the loop's answer
};

// The loop's side: a table of loaded skills, the running one, and the
// requests taken during the current payload.
struct LoopSide {
  SkillMailbox mailbox;
  std::array<SkillName, gpmpc::daemon::kMaxLoadedSkills> names{};
  std::array<std::unique_ptr<gpmpc::core::SkillController>, gpmpc::daemon::kMaxLoadedSkills> controllers{};
  int loaded = 0;
  int active = -1;
  std::vector<Taken> taken;

  int find(const SkillName& name) const {
    for (int i = 0; i < loaded; ++i)
      if (names[static_cast<std::size_t>(i)] == name) return i;
    return -1;
  }

  RequestResult carry_out(PreparedRequest& r) {
    switch (r.action) {
      case SkillAction::kReport: return r.result;
      case SkillAction::kLoad: {
        if (!r.controller || r.controller->num_joints() != kJoints) return RequestResult::kInvalid;
        const int index = find(r.skill);
        if (index >= 0 && index == active) return RequestResult::kInvalid;
        if (index >= 0) {
          r.released = std::move(controllers[static_cast<std::size_t>(index)]);
          controllers[static_cast<std::size_t>(index)] = std::move(r.controller);
          return RequestResult::kDone;
        }
        if (loaded >= gpmpc::daemon::kMaxLoadedSkills) return RequestResult::kInvalid;
        names[static_cast<std::size_t>(loaded)] = r.skill;
        controllers[static_cast<std::size_t>(loaded)] = std::move(r.controller);
        ++loaded;
        return RequestResult::kDone;
      }
      case SkillAction::kStart:
      case SkillAction::kSelect: {
        const int index = r.skill.size == 0 ? active : find(r.skill);
        if (index < 0) return RequestResult::kUnknownSkill;
        active = index;
        return RequestResult::kDone;
      }
      case SkillAction::kStop: return RequestResult::kDone;
    }
    return RequestResult::kInvalid;
  }

  // The loop thread: takes a posted request at once.
  void poll() {
    PreparedRequest* r = mailbox.take();
    if (r == nullptr) return;
    Taken t{r->request_id, r->action, r->result, r->controller != nullptr, RequestResult::kNone};
    t.outcome = carry_out(*r);
    r->result = t.outcome;
    taken.push_back(t);
    mailbox.finish();
  }

  // Only while the mailbox is empty (the loop thread does not touch it then).
  void reset() {
    for (auto& c : controllers) c.reset();
    names = {};
    loaded = 0;
    active = -1;
    taken.clear();
  }
};

// The loop side and its thread, for the whole run.
class Loop {
 public:
  Loop() : thread_([this] { run(); }) {}
  ~Loop() {
    stopping_.store(true);
    thread_.join();
  }
  LoopSide& side() { return side_; }

 private:
  void run() {
    while (!stopping_.load(std::memory_order_relaxed)) {
      side_.poll();
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
  }
  LoopSide side_;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

Loop& loop() {
  static Loop instance;
  return instance;
}

// The request's id, or none if it does not decode.
std::optional<std::int64_t> decoded_id(const std::uint8_t* payload, int size) {
  gpmpc::skill_command_t command;
  if (gpmpc::protocol::checked_decode(command, payload, size) == size) return command.request_id;
  return std::nullopt;
}

// The checks of one authentic payload's requests (see the header comment).
void check_results(const LoopSide& side, std::optional<std::int64_t> id, bool replayed, int loader_runs) {
  const std::vector<Taken>& taken = side.taken;
  if (taken.empty()) __builtin_trap();
  int finals = 0;
  bool load = false;
  for (std::size_t i = 0; i < taken.size(); ++i) {
    const Taken& t = taken[i];
    if (t.request_id != id.value_or(-1)) __builtin_trap();
    if (t.action == SkillAction::kReport && t.had_controller) __builtin_trap();
    if (t.action == SkillAction::kLoad && !t.had_controller) __builtin_trap();
    const bool pending = t.action == SkillAction::kReport && t.posted_result == RequestResult::kPending;
    if (pending) {
      if (i != 0) __builtin_trap();  // PENDING first, once
      load = true;
    } else {
      ++finals;
      if (i + 1 != taken.size()) __builtin_trap();  // nothing after the result
    }
  }
  if (finals != 1) __builtin_trap();
  if (loader_runs > (load ? 1 : 0)) __builtin_trap();
  const Taken& last = taken.back();
  if (!id && !(last.action == SkillAction::kReport && last.outcome == RequestResult::kInvalid)) __builtin_trap();
  if (replayed && !(last.action == SkillAction::kReport && last.outcome == RequestResult::kReplayed)) __builtin_trap();
}

}  // namespace

// The service logs every refusal; at this rate that is all the run would do.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  spdlog::set_level(spdlog::level::off);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool keyed = (data[0] & 1) != 0;
  LoopSide& side = loop().side();
  side.reset();
  gpmpc::daemon::SkillServiceOptions options;
  if (keyed) options.authenticator = gpmpc::fuzz::bus_key();
  options.arm = kArm;
  options.joints = kJoints;
  options.period_s = kPeriodS;
  options.handover_timeout_s = 5.0;  // the loop thread takes a request within microseconds
  gpmpc::daemon::SkillService service(side.mailbox, stand_in_loader, options);
  std::int64_t newest = -1;
  int payloads = 0;
  std::vector<std::uint8_t> signed_copy;
  gpmpc::fuzz::for_each_frame(data + 1, size - 1, [&](const std::uint8_t* payload, int payload_size) {
    if (++payloads > kMaxPayloads) return;
    const std::uint8_t* request = payload;
    if (keyed) {
      // As it is, its MAC whatever the input holds: dropped, no result.
      const std::int64_t dropped = service.counters().unauthenticated;
      side.taken.clear();
      loader_calls = 0;
      service.handle(payload, payload_size);
      if (!side.taken.empty() || loader_calls != 0 || service.counters().unauthenticated != dropped + 1)
        __builtin_trap();
      if (payload_size < gpmpc::protocol::kMacBytes) return;
      signed_copy.assign(payload, payload + payload_size);
      gpmpc::fuzz::bus_key().sign(signed_copy.data(), payload_size);
      request = signed_copy.data();
    }
    const std::optional<std::int64_t> id = decoded_id(request, payload_size);
    const bool replayed = id && *id <= newest;
    if (id && *id > newest) newest = *id;
    side.taken.clear();
    loader_calls = 0;
    service.handle(request, payload_size);
    service.finish_loads();  // a load goes on on the service's loader thread
    check_results(side, id, replayed, loader_calls);
    if (service.counters().handover_timeouts != 0 || !side.mailbox.empty()) __builtin_trap();
    int in_table = 0;
    for (const auto& c : side.controllers) in_table += c != nullptr ? 1 : 0;
    if (live_controllers.load() != in_table) __builtin_trap();
  });
  side.reset();
  if (live_controllers.load() != 0) __builtin_trap();
  return 0;
}
