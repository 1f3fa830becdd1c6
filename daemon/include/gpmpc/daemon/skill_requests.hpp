// Run-time skill control between the skill service (skill_service.hpp),
// which reads SKILL_COMMAND, checks each request and does the slow work
// (reading a skill file, training from a configuration) on its own thread,
// and the control loop, which carries the prepared request out at a step
// boundary without allocating.
//
// SkillMailbox is a single slot passed back and forth: the service fills
// it (kEmpty -> kPosted), the loop takes it at the start of a step, acts,
// writes the outcome and hands back what it let go of (a controller it
// replaced must not be destroyed on the real-time thread) (kPosted ->
// kDone); the service then reads the outcome, destroys what came back and
// empties it (kDone -> kEmpty). Each side only touches the slot in its own
// states, so the atomic state is the only synchronisation.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string_view>

#include <gpmpc/controller_status_t.hpp>
#include <gpmpc/skill_command_t.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/lcm/protocol.hpp"

namespace gpmpc::daemon {

// Skills one loop holds at once, the start-up skill among them.
inline constexpr int kMaxLoadedSkills = 8;

// A skill's name in a fixed buffer (the loop copies names, never allocates).
struct SkillName {
  std::array<char, protocol::kMaxSkillNameBytes + 1> bytes{};
  int size = 0;

  // Names longer than kMaxSkillNameBytes do not fit: false.
  bool assign(std::string_view name) noexcept;
  std::string_view view() const noexcept { return {bytes.data(), static_cast<std::size_t>(size)}; }
  bool operator==(const SkillName& other) const noexcept { return view() == other.view(); }
};

enum class SkillAction : std::int32_t {
  kLoad = skill_command_t::ACTION_LOAD,
  kStart = skill_command_t::ACTION_START,
  kStop = skill_command_t::ACTION_STOP,
  kSelect = skill_command_t::ACTION_SELECT,
  // No action for the loop: the service refused the request (or reports
  // that a load is under way); the loop only publishes the result.
  kReport = 0,
};

const char* to_string(SkillAction action) noexcept;

// controller_status_t::REQUEST_*.
enum class RequestResult : std::int32_t {
  kNone = controller_status_t::REQUEST_NONE,
  kDone = controller_status_t::REQUEST_DONE,
  kPending = controller_status_t::REQUEST_PENDING,
  kUnknownSkill = controller_status_t::REQUEST_UNKNOWN_SKILL,
  kWrongArm = controller_status_t::REQUEST_WRONG_ARM,
  kLoadFailed = controller_status_t::REQUEST_LOAD_FAILED,
  kInvalid = controller_status_t::REQUEST_INVALID,
  kReplayed = controller_status_t::REQUEST_REPLAYED,
  kBusy = controller_status_t::REQUEST_BUSY,
};

const char* to_string(RequestResult result) noexcept;

struct PreparedRequest {
  std::int64_t request_id = -1;
  SkillAction action = SkillAction::kReport;
  SkillName skill;  // kLoad: the name to add; kStart, kSelect: the one to run (empty: the active one)
  // kLoad: the ready controller (trained or read, warmed up).
  std::unique_ptr<core::SkillController> controller;
  // kReport: the result to publish; otherwise the loop's outcome.
  RequestResult result = RequestResult::kNone;
  // Counted among requests_refused when the loop reports it.
  bool refusal = false;
  // Given back by the loop: a controller it replaced (kLoad of a loaded name).
  std::unique_ptr<core::SkillController> released;
};

class SkillMailbox {
 public:
  enum class State : int { kEmpty, kPosted, kDone };

  // Service side.
  bool empty() const noexcept { return state_.load(std::memory_order_acquire) == State::kEmpty; }
  // Only when empty(): the slot to fill, then post().
  PreparedRequest& slot() noexcept { return request_; }
  void post() noexcept { state_.store(State::kPosted, std::memory_order_release); }
  bool done() const noexcept { return state_.load(std::memory_order_acquire) == State::kDone; }
  // Only when done(): read the outcome, then clear().
  void clear() noexcept {
    request_.controller.reset();
    request_.released.reset();
    request_ = PreparedRequest{};
    state_.store(State::kEmpty, std::memory_order_release);
  }

  // Loop side: the posted request, or null.
  PreparedRequest* take() noexcept {
    return state_.load(std::memory_order_acquire) == State::kPosted ? &request_ : nullptr;
  }
  void finish() noexcept { state_.store(State::kDone, std::memory_order_release); }

  // Requests the service dropped without a result (unauthenticated ones).
  std::atomic<std::int64_t> dropped_unauthenticated{0};

 private:
  std::atomic<State> state_{State::kEmpty};
  PreparedRequest request_;
};

}  // namespace gpmpc::daemon
