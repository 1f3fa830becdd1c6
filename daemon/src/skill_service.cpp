#include "gpmpc/daemon/skill_service.hpp"

#include <chrono>
#include <cmath>

#include <spdlog/spdlog.h>

#include "gpmpc/lcm/checked_decode.hpp"

namespace gpmpc::daemon {
namespace {

bool known_action(std::int32_t action) noexcept {
  return action == skill_command_t::ACTION_LOAD || action == skill_command_t::ACTION_START ||
         action == skill_command_t::ACTION_STOP || action == skill_command_t::ACTION_SELECT;
}

}  // namespace

bool SkillName::assign(std::string_view name) noexcept {
  if (name.size() > static_cast<std::size_t>(protocol::kMaxSkillNameBytes)) return false;
  bytes.fill('\0');
  name.copy(bytes.data(), name.size());
  size = static_cast<int>(name.size());
  return true;
}

const char* to_string(SkillAction action) noexcept {
  switch (action) {
    case SkillAction::kLoad: return "load";
    case SkillAction::kStart: return "start";
    case SkillAction::kStop: return "stop";
    case SkillAction::kSelect: return "select";
    case SkillAction::kReport: return "report";
  }
  return "unknown";
}

const char* to_string(RequestResult result) noexcept {
  switch (result) {
    case RequestResult::kNone: return "none";
    case RequestResult::kDone: return "done";
    case RequestResult::kPending: return "pending";
    case RequestResult::kUnknownSkill: return "unknown skill";
    case RequestResult::kWrongArm: return "wrong arm";
    case RequestResult::kLoadFailed: return "load failed";
    case RequestResult::kInvalid: return "invalid";
    case RequestResult::kReplayed: return "replayed";
    case RequestResult::kBusy: return "busy";
  }
  return "unknown";
}

SkillService::SkillService(SkillMailbox& mailbox, SkillLoader loader, SkillServiceOptions options)
    : mailbox_(mailbox),
      loader_(std::move(loader)),
      options_(std::move(options)),
      newest_request_id_(options_.newest_request_id) {
  if (!loader_) throw std::invalid_argument("skill service: no loader");
  if (!(options_.handover_timeout_s > 0.0)) throw std::invalid_argument("skill service: handover_timeout_s <= 0");
}

SkillService::~SkillService() { stop(); }

void SkillService::finish_loads() {
  if (loader_thread_.joinable()) loader_thread_.join();
}

void SkillService::stop() {
  stopping_.store(true);
  finish_loads();
}

SkillServiceCounters SkillService::counters() const {
  std::lock_guard<std::mutex> lock(counters_mutex_);
  return counters_;
}

void SkillService::count(std::int64_t SkillServiceCounters::*counter) {
  std::lock_guard<std::mutex> lock(counters_mutex_);
  ++(counters_.*counter);
}

RequestResult SkillService::hand_over(PreparedRequest&& request) {
  std::lock_guard<std::mutex> lock(hand_over_mutex_);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(options_.handover_timeout_s);
  const auto wait_for = [&](auto ready) {
    while (!ready()) {
      if (stopping_.load() || std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    return true;
  };
  // A request this service gave up on may still be taken later: its outcome
  // is then read (and its controllers destroyed) here, before the next.
  if (mailbox_.done()) mailbox_.clear();
  if (!wait_for([&] {
        if (mailbox_.done()) mailbox_.clear();
        return mailbox_.empty();
      })) {
    count(&SkillServiceCounters::handover_timeouts);
    spdlog::error("skill request {}: the control loop did not take the previous request; dropped", request.request_id);
    return RequestResult::kNone;
  }
  mailbox_.slot() = std::move(request);
  mailbox_.post();
  if (!wait_for([&] { return mailbox_.done(); })) {
    count(&SkillServiceCounters::handover_timeouts);
    spdlog::error("skill request {}: the control loop has not taken it within {:.1f} s", mailbox_.slot().request_id,
                  options_.handover_timeout_s);
    return RequestResult::kNone;
  }
  count(&SkillServiceCounters::handed_over);
  const RequestResult result = mailbox_.slot().result;
  mailbox_.clear();  // destroys what the loop gave back, here
  return result;
}

void SkillService::refuse(std::int64_t request_id, RequestResult result, const std::string& why) {
  count(&SkillServiceCounters::refused);
  spdlog::warn("skill request {} refused ({}): {}", request_id, to_string(result), why);
  PreparedRequest report;
  report.request_id = request_id;
  report.action = SkillAction::kReport;
  report.result = result;
  report.refusal = true;
  hand_over(std::move(report));
}

void SkillService::load(std::int64_t request_id, const skill_command_t& command, const SkillName& name) {
  spdlog::info("skill request {}: loading {}", request_id, command.path);
  const auto t0 = std::chrono::steady_clock::now();
  LoadedSkill loaded;
  try {
    loaded = loader_(command.path);
  } catch (const SkillLoadError& e) {
    refuse(request_id, e.result(), e.what());
    return;
  } catch (const std::exception& e) {
    refuse(request_id, RequestResult::kLoadFailed, e.what());
    return;
  }
  const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!loaded.controller) {
    refuse(request_id, RequestResult::kLoadFailed, command.path + ": no skill");
    return;
  }
  const core::SkillController& controller = *loaded.controller;
  if (loaded.arm != options_.arm || controller.num_joints() != options_.joints) {
    refuse(request_id, RequestResult::kWrongArm,
           command.path + ": the skill is for " + loaded.arm + ", this controller runs " + options_.arm);
    return;
  }
  if (controller.spec().period_s != options_.period_s) {
    refuse(request_id, RequestResult::kWrongArm,
           command.path + ": the skill runs at a period of " + std::to_string(controller.spec().period_s) +
               " s, this controller at " + std::to_string(options_.period_s) + " s");
    return;
  }
  SkillName added = name;
  if (added.size == 0 && !added.assign(controller.spec().name)) {
    refuse(request_id, RequestResult::kInvalid,
           command.path + ": the skill's name \"" + controller.spec().name + "\" is longer than " +
               std::to_string(protocol::kMaxSkillNameBytes) + " bytes; name it in the request");
    return;
  }
  count(&SkillServiceCounters::loads);
  spdlog::info("skill request {}: \"{}\" ready ({} joints, {} outputs, N = {}, {:.1f} s) in {:.3f} s", request_id,
               added.view(), controller.num_joints(), controller.num_outputs(), controller.horizon(),
               controller.spec().duration_s, load_s);
  PreparedRequest request;
  request.request_id = request_id;
  request.action = SkillAction::kLoad;
  request.skill = added;
  request.controller = std::move(loaded.controller);
  const RequestResult result = hand_over(std::move(request));
  if (result != RequestResult::kDone)
    spdlog::warn("skill request {}: the control loop refused \"{}\" ({}: a full table, or the running skill's name)",
                 request_id, added.view(), to_string(result));
}

void SkillService::handle(const void* data, int size) {
  count(&SkillServiceCounters::messages);
  if (!options_.authenticator.verify(data, size)) {
    count(&SkillServiceCounters::unauthenticated);
    mailbox_.dropped_unauthenticated.fetch_add(1, std::memory_order_relaxed);
    const std::int64_t dropped = counters().unauthenticated;
    if (dropped <= 10 || dropped % 1000 == 0)
      spdlog::warn("skill request dropped: not authenticated with the bus key ({} so far)", dropped);
    return;
  }
  skill_command_t command;
  if (protocol::checked_decode(command, data, size) != size) {
    refuse(-1, RequestResult::kInvalid, "the message does not decode as skill_command_t");
    return;
  }
  const std::int64_t id = command.request_id;
  // First: every authentic request uses its id up, whatever comes of it.
  if (id <= newest_request_id_) {
    refuse(
        id, RequestResult::kReplayed,
        "request_id " + std::to_string(id) + " is not above the newest handled, " + std::to_string(newest_request_id_));
    return;
  }
  newest_request_id_ = id;
  if (!known_action(command.action)) {
    refuse(id, RequestResult::kInvalid, "unknown action " + std::to_string(command.action));
    return;
  }
  SkillName name;
  if (!name.assign(command.skill)) {
    refuse(id, RequestResult::kInvalid,
           "the skill name is longer than " + std::to_string(protocol::kMaxSkillNameBytes) + " bytes");
    return;
  }
  if (command.path.size() > static_cast<std::size_t>(protocol::kMaxSkillPathBytes)) {
    refuse(id, RequestResult::kInvalid,
           "the path is longer than " + std::to_string(protocol::kMaxSkillPathBytes) + " bytes");
    return;
  }
  const auto action = static_cast<SkillAction>(command.action);
  if (action == SkillAction::kLoad) {
    if (command.path.empty()) {
      refuse(id, RequestResult::kInvalid, "a load needs a path");
      return;
    }
    if (loading_.exchange(true)) {
      refuse(id, RequestResult::kBusy, "another load is under way");
      return;
    }
    PreparedRequest pending;
    pending.request_id = id;
    pending.action = SkillAction::kReport;
    pending.result = RequestResult::kPending;
    hand_over(std::move(pending));
    finish_loads();  // the previous loader thread has ended: collect it
    loader_thread_ = std::thread([this, id, command, name] {
      load(id, command, name);
      loading_.store(false);
    });
    return;
  }
  if (action == SkillAction::kSelect && name.size == 0) {
    refuse(id, RequestResult::kInvalid, "a select needs a skill name");
    return;
  }
  PreparedRequest request;
  request.request_id = id;
  request.action = action;
  request.skill = name;
  const RequestResult result = hand_over(std::move(request));
  if (result == RequestResult::kDone)
    spdlog::info("skill request {}: {} \"{}\" done", id, to_string(action), name.view());
  else
    spdlog::warn("skill request {}: {} \"{}\" refused ({})", id, to_string(action), name.view(), to_string(result));
}

SkillServiceThread::SkillServiceThread(const std::string& lcm_url, const std::string& channel, SkillService& service)
    : lcm_(lcm_url), service_(service) {
  if (!lcm_.good()) throw std::runtime_error("LCM cannot be set up for \"" + lcm_url + "\" (skill requests)");
  lcm::Subscription* subscription = lcm_.subscribeFunction(
      channel,
      +[](const lcm::ReceiveBuffer* buffer, const std::string&, SkillService* s) {
        s->handle(buffer->data, static_cast<int>(buffer->data_size));
      },
      &service_);
  if (subscription == nullptr) throw std::runtime_error("LCM cannot subscribe to \"" + channel + "\"");
  thread_ = std::thread([this] {
    while (!stopping_.load(std::memory_order_relaxed))
      if (lcm_.handleTimeout(50) < 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));  // not a spin
  });
}

SkillServiceThread::~SkillServiceThread() { stop(); }

void SkillServiceThread::stop() {
  stopping_.store(true, std::memory_order_relaxed);
  if (thread_.joinable()) thread_.join();
  service_.stop();
}

}  // namespace gpmpc::daemon
