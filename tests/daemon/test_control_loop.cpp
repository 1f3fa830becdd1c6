#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/lcm/message_auth.hpp"
#include "support/allocation_counter.hpp"

using namespace gpmpc::daemon;
using gpmpc::arm_command_t;
using gpmpc::arm_state_t;
using gpmpc::controller_status_t;
using gpmpc::setup::builtin_config;
using gpmpc::setup::SystemConfig;

namespace {

constexpr std::int64_t kPeriodNs = 10'000'000;  // 10 ms, the planar skills' period

// Keeps a copy of the last payload per channel and counts them, without
// allocating.
class RecordingSink final : public MessageSink {
 public:
  void publish(const std::string& channel, const void* data, int size) noexcept override {
    Slot& slot = channel == "ARM_COMMAND" ? command_ : status_;
    std::memcpy(slot.bytes.data(), data, static_cast<std::size_t>(size));
    slot.size = size;
    ++slot.count;
  }
  arm_command_t command() const {
    arm_command_t c{};
    REQUIRE(c.decode(command_.bytes.data(), 0, command_.size) == command_.size);
    return c;
  }
  controller_status_t status() const {
    controller_status_t s{};
    REQUIRE(s.decode(status_.bytes.data(), 0, status_.size) == status_.size);
    return s;
  }
  int commands() const { return command_.count; }
  int statuses() const { return status_.count; }
  // Whether the last command (status) carries auth's MAC.
  bool command_verifies(const gpmpc::protocol::MessageAuthenticator& auth) const {
    return auth.verify(command_.bytes.data(), command_.size);
  }
  bool status_verifies(const gpmpc::protocol::MessageAuthenticator& auth) const {
    return auth.verify(status_.bytes.data(), status_.size);
  }

 private:
  struct Slot {
    std::array<unsigned char, 2048> bytes{};
    int size = 0;
    int count = 0;
  };
  Slot command_, status_;
};

struct StateBytes {
  std::array<unsigned char, 512> bytes{};
  int size = 0;
};

arm_state_t planar_state(std::int64_t seq, std::int64_t utime, double q1 = 1.05, double q2 = 1.2) {
  arm_state_t s{};
  s.utime = utime;
  s.seq = seq;
  s.num_joints = 2;
  s.q[0] = q1;
  s.q[1] = q2;
  s.qd[0] = 0.1;
  s.qd[1] = -0.2;
  s.flags = 0;
  return s;
}

StateBytes encode(const arm_state_t& s) {
  StateBytes b;
  b.size = s.encode(b.bytes.data(), 0, static_cast<int>(b.bytes.size()));
  REQUIRE(b.size > 0);
  return b;
}

// What a SpyController saw, and what it makes its output report instead
// of the real controller's (when edit is set).
struct SpyState {
  int resets = 0;
  const gpmpc::core::SkillStepOutput* last = nullptr;  // the real controller's last output
  bool edit = false;
  gpmpc::core::QpStatus qp_status = gpmpc::core::QpStatus::kOptimal;
  bool relaxed = false;
  bool torque_clipped = false;
  gpmpc::core::MpcFallback fallback = gpmpc::core::MpcFallback::kNone;
  // When set, each step takes step_cost_ns of this clock (a slow controller).
  ManualClock* clock = nullptr;
  std::int64_t step_cost_ns = 0;
};

// A real controller underneath; counts reset() calls and can override the
// status fields of its output (the torque stays the real one).
class SpyController final : public gpmpc::core::SkillController {
 public:
  SpyController(std::unique_ptr<gpmpc::core::SkillController> inner, SpyState& state)
      : SkillController(inner->spec()), inner_(std::move(inner)), state_(state) {}

  const gpmpc::core::SkillStepOutput& step(double t_s, const Eigen::Ref<const Eigen::VectorXd>& q,
                                           const Eigen::Ref<const Eigen::VectorXd>& qd) noexcept override {
    if (state_.clock != nullptr) state_.clock->advance_ns(state_.step_cost_ns);
    const gpmpc::core::SkillStepOutput& real = inner_->step(t_s, q, qd);
    state_.last = &real;
    if (!state_.edit) return real;
    edited_.emplace(real);  // the same views, its own status
    edited_->qp_status = state_.qp_status;
    edited_->relaxed = state_.relaxed;
    edited_->torque_clipped = state_.torque_clipped;
    edited_->fallback = state_.fallback;
    return *edited_;
  }
  void reset() noexcept override {
    ++state_.resets;
    inner_->reset();
  }
  void set_hold_damping(double damping_nms) noexcept override { inner_->set_hold_damping(damping_nms); }
  gpmpc::core::AdaptiveModelView adaptive_model() const noexcept override { return inner_->adaptive_model(); }
  void model_gravity(const Eigen::Ref<const Eigen::VectorXd>& q,
                     Eigen::Ref<Eigen::VectorXd> tau) const noexcept override {
    inner_->model_gravity(q, tau);
  }
  const gpmpc::core::TimeGp& gp(int output) const override { return inner_->gp(output); }
  const gpmpc::core::HorizonScheduleData& schedule(int output) const override { return inner_->schedule(output); }

 private:
  std::unique_ptr<gpmpc::core::SkillController> inner_;
  SpyState& state_;
  std::optional<gpmpc::core::SkillStepOutput> edited_;
};

LoopOptions loop_options(bool lockstep, double repeat_after_s, Trigger trigger = Trigger::kState) {
  LoopOptions options;
  options.trigger = trigger;
  options.lockstep = lockstep;
  options.repeat_after_s = repeat_after_s;
  return options;
}

LoopOptions clocked_options() { return loop_options(false, -1.0, Trigger::kClock); }

// One loop on the built-in planar-joint skill (or the given configuration),
// a manual clock and a recording sink; with a spy, its controller is a
// SpyController around the real one.
struct LoopFixture {
  static const SystemConfig& config() {
    static const SystemConfig c = builtin_config("planar-joint");
    return c;
  }
  explicit LoopFixture(bool lockstep = false, double repeat_after_s = -1.0)
      : LoopFixture(config(), loop_options(lockstep, repeat_after_s)) {}
  LoopFixture(const SystemConfig& c, const LoopOptions& options, SpyState* spy = nullptr) {
    std::unique_ptr<gpmpc::core::SkillController> controller = gpmpc::core::make_skill_controller(c.skill);
    if (spy != nullptr) controller = std::make_unique<SpyController>(std::move(controller), *spy);
    loop = std::make_unique<ControlLoop>(c, std::move(controller), sink, clock, options, &ring);
    loop->warm_up();
  }
  void feed(const arm_state_t& s) {
    const StateBytes b = encode(s);
    loop->on_state_message(b.bytes.data(), b.size);
  }
  // One period passes, then a state arrives and the step runs.
  void period_with_state(std::int64_t seq) {
    clock.advance_ns(kPeriodNs);
    feed(planar_state(seq, seq * 10'000));
    loop->step();
  }
  ManualClock clock{1'000'000'000};
  RecordingSink sink;
  LogRing ring;
  std::unique_ptr<ControlLoop> loop;
};

// The planar-joint skill with the disturbance observer on, so that the
// controller carries an estimate from step to step besides its warm start.
const SystemConfig& observer_config() {
  static const SystemConfig c = [] {
    SystemConfig config = builtin_config("planar-joint");
    config.skill.disturbance_observer = true;
    return config;
  }();
  return c;
}

// The last command and status answer state s as a newly built controller's
// first step at the loop's skill time does.
void check_answers_like_a_fresh_controller(const LoopFixture& f, const SystemConfig& c, const arm_state_t& s) {
  const auto fresh = gpmpc::core::make_skill_controller(c.skill);
  Eigen::VectorXd q(2), qd(2);
  q << s.q[0], s.q[1];
  qd << s.qd[0], s.qd[1];
  const gpmpc::core::SkillStepOutput& expected = fresh->step(f.loop->skill_time_s(), q, qd);
  const auto command = f.sink.command();
  CHECK(command.state_seq == s.seq);
  CHECK(command.tau[0] == expected.torque_nm(0));
  CHECK(command.tau[1] == expected.torque_nm(1));
  CHECK(f.sink.status().qp_iterations == expected.qp_iterations);
}

// Three running steps, then a non-finite state: safe hold at once, on
// planar_state's q and q̇.
void enter_safe_hold(LoopFixture& f) {
  for (int k = 0; k < 3; ++k) f.period_with_state(k);
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(3, 30'000, std::nan("")));
  f.loop->step();
  REQUIRE(f.loop->mode() == DaemonMode::kSafeHold);
}

}  // namespace

TEST_CASE("DoesNotAllocateInTheControlStep: decode, validate, step, encode, publish", "[daemon][alloc]") {
  LoopFixture f;
  f.period_with_state(0);  // first step outside the guard
  std::array<StateBytes, 60> states;
  for (std::size_t k = 0; k < states.size(); ++k) {
    const auto seq = static_cast<std::int64_t>(k + 1);
    states[k] = encode(planar_state(seq, seq * 10'000, 1.05 + 0.001 * static_cast<double>(k)));
  }
  StateBytes nan_state = encode(planar_state(100, 1'000'000, std::numeric_limits<double>::quiet_NaN()));
  StateBytes garbage;
  garbage.size = 40;

  std::int64_t allocations = 0;
  for (const StateBytes& s : states) {
    f.clock.advance_ns(kPeriodNs);
    gpmpc::test::NoAllocationGuard guard;
    f.loop->on_state_message(s.bytes.data(), s.size);
    f.loop->on_state_message(s.bytes.data(), s.size);  // re-published copy
    f.loop->step();
    allocations += guard.stop();
  }
  REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
  {
    // Rejections and the safe hold, too.
    gpmpc::test::NoAllocationGuard guard;
    f.loop->on_state_message(nan_state.bytes.data(), nan_state.size);
    f.loop->on_state_message(garbage.bytes.data(), garbage.size);
    f.loop->step();
    f.clock.advance_ns(10 * kPeriodNs);
    f.loop->step();
    allocations += guard.stop();
  }
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  CHECK(f.loop->counters().controller_steps == 61);
  CHECK(allocations == 0);
}

TEST_CASE("waiting for state: status every step, no command", "[daemon]") {
  LoopFixture f;
  for (int k = 0; k < 5; ++k) {
    f.clock.advance_ns(kPeriodNs);
    f.loop->step();
  }
  CHECK(f.sink.commands() == 0);
  REQUIRE(f.sink.statuses() == 5);
  const auto s = f.sink.status();
  CHECK(s.mode == controller_status_t::MODE_WAITING_FOR_STATE);
  CHECK(s.qp_status == controller_status_t::QP_NOT_SOLVED);
  CHECK((s.flags & controller_status_t::FLAG_STATE_TIMEOUT) != 0);
  CHECK(s.state_seq == -1);
  CHECK(s.seq == 4);
}

TEST_CASE("running: the command answers the newest accepted state with the controller's torque", "[daemon]") {
  LoopFixture f;
  for (int k = 0; k < 10; ++k) f.period_with_state(k);
  REQUIRE(f.sink.commands() == 10);
  const auto c = f.sink.command();
  CHECK(c.state_seq == 9);
  CHECK(c.state_utime == 90'000);
  CHECK(c.num_joints == 2);
  CHECK(c.mode == controller_status_t::MODE_RUNNING_SKILL);
  CHECK(c.seq == 9);
  for (int j = 2; j < 8; ++j) CHECK(c.tau[j] == 0.0);
  CHECK(std::abs(c.tau[0]) <= 40.0);
  const auto s = f.sink.status();
  CHECK(s.mode == controller_status_t::MODE_RUNNING_SKILL);
  CHECK(s.qp_status == controller_status_t::QP_OPTIMAL);
  CHECK(s.qp_iterations >= 0);
  CHECK(s.num_tracked == 2);
  CHECK(s.gp_std[0] > 0.0);
  CHECK(s.compute_window_steps == 10);
  // Skill time from 0 at the first state, the states' utime after it.
  CHECK(s.skill_time_s == Approx(0.09));
  CHECK(s.step_count == 10);
}

TEST_CASE("each rejection cause is counted under its index", "[daemon]") {
  LoopFixture f;
  f.period_with_state(10);  // utime 100 ms
  const auto rejected = [&] { return f.loop->validator().rejected(); };
  using C = controller_status_t;

  SECTION("decode failure: garbage, truncated, trailing bytes") {
    StateBytes good = encode(planar_state(11, 110'000));
    f.loop->on_state_message(good.bytes.data(), 20);
    f.loop->on_state_message(good.bytes.data(), good.size + 1);
    unsigned char junk[228] = {1, 2, 3};
    f.loop->on_state_message(junk, sizeof junk);
    f.loop->on_state_message(nullptr, 0);
    CHECK(rejected()[C::REJECT_DECODE_FAILURE] == 4);
  }
  SECTION("non-finite and out-of-envelope values") {
    f.feed(planar_state(11, 110'000, std::nan("")));
    f.feed(planar_state(11, 110'000, 1.0, std::numeric_limits<double>::infinity()));
    auto s = planar_state(11, 110'000);
    s.tau_measured[7] = std::nan("");  // an unused entry counts too
    f.feed(s);
    f.feed(planar_state(11, 110'000, 101.0));
    s = planar_state(11, 110'000);
    s.qd[1] = -150.0;
    f.feed(s);
    // A state failing several checks is counted under the first.
    s = planar_state(11, 110'000, std::nan(""));
    s.num_joints = 4;
    f.feed(s);
    s = planar_state(11, 110'000, 1e6);
    s.num_joints = 4;
    f.feed(s);
    CHECK(rejected()[C::REJECT_NON_FINITE] == 4);
    CHECK(rejected()[C::REJECT_OUT_OF_ENVELOPE] == 3);
    CHECK(rejected()[C::REJECT_JOINT_COUNT] == 0);
  }
  SECTION("joint count") {
    auto s = planar_state(11, 110'000);
    s.num_joints = 4;
    f.feed(s);
    s.num_joints = 0;
    f.feed(s);
    CHECK(rejected()[C::REJECT_JOINT_COUNT] == 2);
  }
  SECTION("stale, duplicate, re-published, replayed") {
    f.period_with_state(11);
    f.feed(planar_state(10, 100'000));       // one behind: late
    f.feed(planar_state(11, 110'000, 0.3));  // same seq, other contents
    f.feed(planar_state(11, 110'000));       // byte-identical: a re-publish
    f.clock.advance_ns(489 * kPeriodNs);
    f.period_with_state(500);    // seq may skip ahead (lost messages, the time they took)
    f.feed(planar_state(0, 0));  // far behind: an old sender or a log
    CHECK(rejected()[C::REJECT_SEQ_STALE] == 1);
    CHECK(rejected()[C::REJECT_SEQ_DUPLICATE] == 1);
    CHECK(rejected()[C::REJECT_SEQ_REPLAYED] == 1);
    CHECK(f.loop->validator().republished() == 1);
  }
  SECTION("time jumps") {
    f.feed(planar_state(11, 99'000));  // backwards
    f.clock.advance_ns(kPeriodNs);
    f.feed(planar_state(11, 110'000 + 1'000'001));  // 1 s beyond the period that passed
    f.clock.advance_ns(kPeriodNs);
    f.feed(planar_state(12, 120'000 + 1'000'000));  // within the allowance
    CHECK(rejected()[C::REJECT_TIME_JUMP] == 2);
    CHECK(f.loop->validator().last_seq() == 12);
  }
  f.clock.advance_ns(kPeriodNs);
  f.loop->step();
  const auto status = f.sink.status();
  for (int i = 0; i < 8; ++i) CHECK(status.rejected[i] == rejected()[static_cast<std::size_t>(i)]);
  CHECK(status.rejected[7] == 0);
}

TEST_CASE("time jumps: a sender's seq cannot stretch the allowance beyond the time that passed", "[daemon]") {
  LoopFixture f;
  for (int k = 0; k < 10; ++k) f.period_with_state(k);
  REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
  const auto rejected = [&] { return f.loop->validator().rejected(RejectCause::kTimeJump); };
  // One packet with seq + 10^6 and utime + 10^10 us: its seq step would
  // allow 10^4 s, but only a period passed.
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(9 + 1'000'000, 90'000 + 10'000'000'000));
  CHECK(rejected() == 1);
  CHECK(f.loop->validator().last_seq() == 9);
  // Lost messages: seq + 6 after six periods is taken.
  f.clock.advance_ns(5 * kPeriodNs);
  f.feed(planar_state(15, 150'000));
  CHECK(f.loop->validator().last_seq() == 15);
  // max_time_jump_s (1 s) beyond the time passed, and no more.
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(1015, 150'000 + 10'000 + 1'000'001));
  CHECK(rejected() == 2);
  f.feed(planar_state(1015, 150'000 + 10'000 + 1'000'000));
  CHECK(f.loop->validator().last_seq() == 1015);
}

TEST_CASE("utime arithmetic near the ends of int64 is exact and defined", "[daemon]") {
  // A session that starts at the lowest utime: the skill clock is the
  // difference, computed without overflow (UBSan checks the build).
  LoopFixture f;
  const std::int64_t first = std::numeric_limits<std::int64_t>::min() + 1;
  for (int k = 0; k < 3; ++k) {
    f.clock.advance_ns(kPeriodNs);
    f.feed(planar_state(k, first + k * 10'000));
    f.loop->step();
  }
  CHECK(f.loop->skill_time_s() == Approx(0.02));
  // And one at the highest: a later utime can only be higher, or rejected.
  LoopFixture g;
  const std::int64_t last = std::numeric_limits<std::int64_t>::max() - 20'000;
  for (int k = 0; k < 3; ++k) {
    g.clock.advance_ns(kPeriodNs);
    g.feed(planar_state(k, last + k * 10'000));
    g.loop->step();
  }
  CHECK(g.loop->skill_time_s() == Approx(0.02));
  g.clock.advance_ns(kPeriodNs);
  g.feed(planar_state(3, std::numeric_limits<std::int64_t>::min()));
  CHECK(g.loop->validator().rejected(RejectCause::kTimeJump) == 1);
}

TEST_CASE("watchdog, clock trigger: a silent sender means safe hold within 3 periods, valid states resume the skill",
          "[daemon]") {
  LoopFixture f(LoopFixture::config(), clocked_options());
  for (int k = 0; k < 50; ++k) f.period_with_state(k);
  REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
  const double last_state_at = f.loop->skill_time_s();

  int steps_to_hold = 0;
  for (int k = 1; k <= 10 && f.loop->mode() != DaemonMode::kSafeHold; ++k) {
    f.clock.advance_ns(kPeriodNs);
    f.loop->step();
    steps_to_hold = k;
  }
  CHECK(steps_to_hold == 3);  // the state arrived at the last step: 3 periods old now
  // Real time: the two steps before the trip still ran on the newest state.
  const double stopped_at = f.loop->skill_time_s();
  CHECK(stopped_at == Approx(last_state_at + 0.02));
  const auto status = f.sink.status();
  CHECK(status.mode == controller_status_t::MODE_SAFE_HOLD);
  CHECK((status.flags & controller_status_t::FLAG_STATE_TIMEOUT) != 0);
  CHECK((status.flags & controller_status_t::FLAG_FALLBACK) != 0);
  CHECK(status.qp_status == controller_status_t::QP_NOT_SOLVED);
  const auto command = f.sink.command();
  CHECK(command.mode == controller_status_t::MODE_SAFE_HOLD);
  CHECK(command.state_seq == 49);
  // tau = g_model(q) − K_d q̇ of the last accepted state.
  Eigen::VectorXd q(2), qd(2), g(2);
  q << 1.05, 1.2;
  qd << 0.1, -0.2;
  f.loop->controller().model_gravity(q, g);
  CHECK(command.tau[0] == Approx(g(0) - 2.0 * qd(0)));
  CHECK(command.tau[1] == Approx(g(1) - 2.0 * qd(1)));
  CHECK(f.loop->skill_time_s() == stopped_at);
  CHECK(f.loop->counters().watchdog_trips == 1);

  // More hold steps; the skill clock stays where it stopped.
  for (int k = 0; k < 20; ++k) {
    f.clock.advance_ns(kPeriodNs);
    f.loop->step();
  }
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  CHECK(f.loop->skill_time_s() == stopped_at);

  SECTION("the same sender returns") {
    f.period_with_state(80);
    CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
    CHECK(f.loop->skill_time_s() == stopped_at);
    f.period_with_state(81);
    CHECK(f.loop->skill_time_s() == Approx(stopped_at + 0.01));
    CHECK(f.sink.status().flags == 0);
    // After a stale trip every sender starts a new session.
    CHECK(f.loop->counters().sessions == 2);
  }
  SECTION("a restarted sender (seq and utime from 0) is taken back") {
    f.period_with_state(0);
    CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
    CHECK(f.loop->counters().sessions == 2);
    CHECK(f.loop->validator().rejected()[controller_status_t::REJECT_SEQ_REPLAYED] == 0);
    CHECK(f.sink.command().state_seq == 0);
  }
}

TEST_CASE("watchdog: a bad state holds at once, a valid one resumes", "[daemon]") {
  LoopFixture f;
  for (int k = 0; k < 5; ++k) f.period_with_state(k);
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(5, 50'000, std::nan("")));
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  CHECK((f.sink.status().flags & controller_status_t::FLAG_STATE_TIMEOUT) == 0);
  CHECK(f.sink.command().state_seq == 4);
  f.period_with_state(6);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.sink.command().state_seq == 6);
}

TEST_CASE("resume after a safe hold: the controller is reset, its first step is a fresh controller's", "[daemon]") {
  SpyState spy;
  LoopFixture f(observer_config(), LoopOptions{}, &spy);
  for (int k = 0; k < 30; ++k) f.period_with_state(k);
  // Something to forget: the running steps' disturbance estimate.
  REQUIRE(spy.last != nullptr);
  REQUIRE_FALSE(spy.last->disturbance.isZero());

  SECTION("after a silent sender") {
    for (int k = 0; k < 5; ++k) {
      f.clock.advance_ns(kPeriodNs);
      f.loop->step();
    }
  }
  SECTION("after a bad state") {
    f.clock.advance_ns(kPeriodNs);
    f.feed(planar_state(30, 300'000, std::nan("")));
    f.loop->step();
  }
  REQUIRE(f.loop->mode() == DaemonMode::kSafeHold);
  const int resets = spy.resets;
  f.period_with_state(40);
  REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(spy.resets == resets + 1);
  CHECK(spy.last->disturbance.isZero());
  check_answers_like_a_fresh_controller(f, observer_config(), planar_state(40, 400'000));

  // Running again, the controller keeps its state from step to step.
  f.period_with_state(41);
  CHECK(spy.resets == resets + 1);
  CHECK_FALSE(spy.last->disturbance.isZero());
}

TEST_CASE("safe hold: the hold torque is clipped to the torque limits and flagged", "[daemon]") {
  using C = controller_status_t;
  // Within the built-in limits (±40 N m) the hold torque is not clipped.
  std::array<double, 2> hold{};
  {
    LoopFixture f;
    enter_safe_hold(f);
    const auto command = f.sink.command();
    CHECK((command.flags & C::FLAG_TORQUE_CLIPPED) == 0);
    CHECK((f.sink.status().flags & C::FLAG_TORQUE_CLIPPED) == 0);
    hold[0] = command.tau[0];
    hold[1] = command.tau[1];
  }
  SystemConfig config = LoopFixture::config();
  int limited = 0;
  double limit = 0.0;
  SECTION("above the upper limit") {
    limited = 0;
    limit = hold[0] - 1.0;
    config.skill.torque_max_nm[0] = limit;
    config.skill.torque_min_nm[0] = hold[0] - 10.0;
  }
  SECTION("below the lower limit") {
    limited = 1;
    limit = hold[1] + 1.0;
    config.skill.torque_min_nm[1] = limit;
    config.skill.torque_max_nm[1] = hold[1] + 10.0;
  }
  CAPTURE(limited);
  LoopFixture f(config, LoopOptions{});
  enter_safe_hold(f);
  const auto command = f.sink.command();
  CHECK(command.tau[limited] == limit);
  CHECK(command.tau[1 - limited] == Approx(hold[1 - limited]));  // within its limits: untouched
  CHECK((command.flags & C::FLAG_TORQUE_CLIPPED) != 0);
  CHECK((command.flags & C::FLAG_FALLBACK) != 0);
  const auto status = f.sink.status();
  CHECK(status.mode == C::MODE_SAFE_HOLD);
  CHECK((status.flags & C::FLAG_TORQUE_CLIPPED) != 0);
}

TEST_CASE("without a sender, the restarted-seq state is a replay", "[daemon]") {
  LoopFixture f;
  for (int k = 0; k < 200; k += 1) f.period_with_state(k);
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(0, 0));
  CHECK(f.loop->validator().rejected()[controller_status_t::REJECT_SEQ_REPLAYED] == 1);
  CHECK(f.loop->counters().sessions == 1);
}

TEST_CASE("lock-step: one step per new state, skill time from utime, re-publish answered again", "[daemon]") {
  LoopFixture f(true);
  f.clock.advance_ns(kPeriodNs);
  f.loop->step();  // nothing yet
  CHECK(f.sink.commands() == 0);

  f.feed(planar_state(0, 5'000'000));  // the sender's clock need not start at 0
  CHECK(f.loop->has_new_state());
  f.loop->step();
  CHECK(f.sink.commands() == 1);
  CHECK(f.loop->skill_time_s() == 0.0);
  // The sender waits and re-publishes; the command is sent again, unchanged.
  f.feed(planar_state(0, 5'000'000));
  CHECK(f.sink.commands() == 2);
  CHECK(f.sink.command().seq == 0);
  CHECK(f.loop->counters().controller_steps == 1);
  f.loop->step();  // no new state: status only
  CHECK(f.sink.commands() == 2);
  CHECK(f.loop->counters().controller_steps == 1);

  for (int k = 1; k <= 30; ++k) {
    f.feed(planar_state(k, 5'000'000 + k * 10'000));
    f.loop->step();
  }
  CHECK(f.loop->skill_time_s() == Approx(0.30));
  CHECK(f.sink.command().state_seq == 30);

  SECTION("past the duration: holding the final pose, still stepping the controller") {
    // State by state: one state 8 s ahead would be a time jump, however
    // far its seq skipped (no wall time passes in these steps).
    for (int k = 31; k <= 830; ++k) {
      f.feed(planar_state(k, 5'000'000 + k * 10'000));
      f.loop->step();
    }
    CHECK(f.loop->mode() == DaemonMode::kHoldingFinalPose);
    CHECK(f.sink.status().qp_status == controller_status_t::QP_OPTIMAL);
    CHECK(f.sink.command().mode == controller_status_t::MODE_HOLDING_FINAL_POSE);
  }
  SECTION("a restarted sender continues the skill clock") {
    f.clock.advance_ns(2'000'000'000);  // the lock-step limit, LoopOptions::lockstep_timeout_s
    f.loop->step();
    REQUIRE(f.loop->mode() == DaemonMode::kSafeHold);
    f.feed(planar_state(0, 0));
    f.loop->step();
    CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
    CHECK(f.loop->skill_time_s() == Approx(0.30));
    f.feed(planar_state(1, 10'000));
    f.loop->step();
    CHECK(f.loop->skill_time_s() == Approx(0.31));
  }
}

TEST_CASE("repeat: the skill starts again after its end plus the pause, on either trigger and in lock-step",
          "[daemon]") {
  const double duration = LoopFixture::config().skill.duration_s;
  SECTION("clock trigger") {
    LoopFixture f(LoopFixture::config(), loop_options(false, 0.5, Trigger::kClock));
    const auto cycle_steps = static_cast<std::int64_t>(std::llround((duration + 0.5) / 0.01));
    for (std::int64_t k = 0; k <= cycle_steps + 10; ++k) {
      f.period_with_state(k);
      CHECK(f.loop->skill_time_s() < duration + 0.5 + 1e-9);
    }
    CHECK(f.loop->counters().repetitions == 1);
    CHECK(f.loop->skill_time_s() == Approx(0.10).margin(0.011));
    CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  }
  SECTION("lock-step, skill time from utime") {
    LoopFixture f(true, 0.5);
    const auto cycle_steps = static_cast<std::int64_t>(std::llround((duration + 0.5) / 0.01));
    for (std::int64_t k = 0; k <= 2 * cycle_steps + 3; ++k) {
      f.feed(planar_state(k, k * 10'000));
      f.loop->step();
    }
    CHECK(f.loop->counters().repetitions == 2);
    CHECK(f.loop->skill_time_s() == Approx(0.03).margin(1e-9));
    CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  }
  SECTION("off by default: holding the final pose") {
    LoopFixture f(true);
    const auto steps = static_cast<std::int64_t>(std::llround((duration + 1.0) / 0.01));
    for (std::int64_t k = 0; k <= steps; ++k) {
      f.feed(planar_state(k, k * 10'000));
      f.loop->step();
    }
    CHECK(f.loop->counters().repetitions == 0);
    CHECK(f.loop->mode() == DaemonMode::kHoldingFinalPose);
  }
}

TEST_CASE("repeat: the controller is reset when the skill starts again, its first step is a fresh controller's",
          "[daemon]") {
  SpyState spy;
  LoopFixture f(observer_config(), loop_options(true, 0.5), &spy);
  const int resets = spy.resets;
  const auto cycle_steps = static_cast<std::int64_t>(std::llround((observer_config().skill.duration_s + 0.5) / 0.01));
  std::int64_t k = 0;
  bool estimate_before = false;  // the step before the repetition had a disturbance estimate
  for (; k <= cycle_steps + 10 && f.loop->counters().repetitions == 0; ++k) {
    estimate_before = spy.last != nullptr && !spy.last->disturbance.isZero();
    f.feed(planar_state(k, k * 10'000));
    f.loop->step();
  }
  REQUIRE(f.loop->counters().repetitions == 1);
  CHECK(estimate_before);
  CHECK(spy.resets == resets + 1);
  CHECK(spy.last->disturbance.isZero());
  check_answers_like_a_fresh_controller(f, observer_config(), planar_state(k - 1, (k - 1) * 10'000));
}

TEST_CASE("status decimation", "[daemon]") {
  LoopOptions options;
  options.status_every = 5;
  RecordingSink sink;
  ManualClock clock;
  ControlLoop loop(LoopFixture::config(), gpmpc::core::make_skill_controller(LoopFixture::config().skill), sink, clock,
                   options);
  for (int k = 0; k < 23; ++k) loop.step();
  CHECK(sink.statuses() == 5);
}

TEST_CASE("status: each QP status is published under its QP_* code and logged when not optimal", "[daemon]") {
  using gpmpc::core::QpStatus;
  using C = controller_status_t;
  struct Mapping {
    QpStatus status;
    std::int32_t code;
    std::int32_t value;  // the code's number in lcmtypes/README.md
  };
  // Every enumerator, in declaration order; consecutive ones differ, so
  // each non-optimal one is logged.
  const std::array<Mapping, 6> mappings{{
      {QpStatus::kOptimal, C::QP_OPTIMAL, 0},
      {QpStatus::kIterationLimit, C::QP_ITERATION_LIMIT, 1},
      {QpStatus::kTimeLimit, C::QP_TIME_LIMIT, 2},
      {QpStatus::kInfeasible, C::QP_INFEASIBLE, 3},
      {QpStatus::kNumericalFailure, C::QP_NUMERICAL_FAILURE, 4},
      {QpStatus::kNotSetUp, C::QP_NOT_SET_UP, 5},
  }};
  CHECK(static_cast<std::size_t>(QpStatus::kNotSetUp) + 1 == mappings.size());
  CHECK(C::QP_NOT_SOLVED == -1);
  SpyState spy;
  spy.edit = true;
  LoopFixture f(LoopFixture::config(), LoopOptions{}, &spy);
  LogRecord r;
  std::int64_t seq = 0;
  for (const Mapping& m : mappings) {
    CAPTURE(static_cast<int>(m.status));
    CHECK(m.code == m.value);
    while (f.ring.pop(r)) {
    }
    spy.qp_status = m.status;
    f.period_with_state(seq++);
    CHECK(f.sink.status().qp_status == m.code);
    int logged = 0;
    std::int64_t logged_code = -100;
    while (f.ring.pop(r)) {
      if (r.event != LogEvent::kQpNotOptimal) continue;
      ++logged;
      logged_code = r.a;
    }
    CHECK(logged == (m.status == QpStatus::kOptimal ? 0 : 1));
    if (m.status != QpStatus::kOptimal) CHECK(logged_code == m.code);
  }
  CHECK(f.loop->counters().qp_not_optimal == 5);
}

TEST_CASE("flags: FLAG_QP_RELAXED, FLAG_TORQUE_CLIPPED and FLAG_FALLBACK follow the controller's output", "[daemon]") {
  using gpmpc::core::MpcFallback;
  using C = controller_status_t;
  struct Case {
    bool relaxed;
    bool torque_clipped;
    MpcFallback fallback;
    std::int32_t flags;
  };
  // Each flag set alone and together, and cleared again after.
  const std::array<Case, 7> cases{{
      {false, false, MpcFallback::kNone, 0},
      {true, false, MpcFallback::kNone, C::FLAG_QP_RELAXED},
      {false, false, MpcFallback::kNone, 0},
      {false, true, MpcFallback::kNone, C::FLAG_TORQUE_CLIPPED},
      {true, true, MpcFallback::kNone, C::FLAG_QP_RELAXED | C::FLAG_TORQUE_CLIPPED},
      {false, false, MpcFallback::kShiftedPlan, C::FLAG_FALLBACK},
      {false, false, MpcFallback::kNone, 0},
  }};
  CHECK(static_cast<std::int32_t>(arm_command_t::FLAG_QP_RELAXED) == C::FLAG_QP_RELAXED);
  CHECK(static_cast<std::int32_t>(arm_command_t::FLAG_FALLBACK) == C::FLAG_FALLBACK);
  CHECK(static_cast<std::int32_t>(arm_command_t::FLAG_TORQUE_CLIPPED) == C::FLAG_TORQUE_CLIPPED);
  SpyState spy;
  spy.edit = true;
  LoopFixture f(LoopFixture::config(), LoopOptions{}, &spy);
  std::int64_t seq = 0;
  for (const Case& c : cases) {
    CAPTURE(seq, c.relaxed, c.torque_clipped, static_cast<int>(c.fallback));
    spy.relaxed = c.relaxed;
    spy.torque_clipped = c.torque_clipped;
    spy.fallback = c.fallback;
    f.period_with_state(seq++);
    REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
    CHECK(f.sink.command().flags == c.flags);
    CHECK(f.sink.status().flags == c.flags);
  }
}

TEST_CASE("state trigger: the newest state wins, and a stale state is never answered after a newer one", "[daemon]") {
  LoopFixture f;
  f.period_with_state(4);
  REQUIRE(f.sink.command().state_seq == 4);
  // Two states arrive before the loop steps (it was busy): only the newer is answered.
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(5, 50'000));
  f.feed(planar_state(6, 60'000));
  f.loop->step();
  CHECK(f.sink.commands() == 2);
  CHECK(f.sink.command().state_seq == 6);
  CHECK(f.loop->counters().superseded_states == 1);
  CHECK(f.loop->skill_time_s() == Approx(0.02));
  // The older one, arriving late, is rejected; nothing is answered for it.
  f.feed(planar_state(5, 50'000));
  CHECK_FALSE(f.loop->has_new_state());
  f.loop->step();
  CHECK(f.sink.commands() == 2);
  CHECK(f.loop->validator().rejected()[controller_status_t::REJECT_SEQ_STALE] == 1);
  f.period_with_state(7);
  CHECK(f.sink.command().state_seq == 7);
  CHECK(f.loop->counters().controller_steps == 3);
}

TEST_CASE("state trigger: one controller step per state, skill time from utime, statuses between", "[daemon]") {
  LoopFixture f;
  f.feed(planar_state(0, 2'000'000));
  f.loop->step();
  // A step without a new state (the watchdog's wake-up) publishes status only.
  f.clock.advance_ns(kPeriodNs / 2);
  f.loop->step();
  CHECK(f.sink.commands() == 1);
  CHECK(f.sink.statuses() == 2);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  // The skill follows the arm's clock, not the loop's: a state 20 ms of utime later.
  f.clock.advance_ns(kPeriodNs / 2);
  f.feed(planar_state(2, 2'020'000));
  f.loop->step();
  CHECK(f.loop->skill_time_s() == Approx(0.02));
  CHECK(f.loop->counters().controller_steps == 2);
}

TEST_CASE("state trigger: the watchdog's limit is 2.5 periods after the last state, the hold comes there", "[daemon]") {
  LoopFixture f;
  // Waiting: a status every period.
  f.loop->step();
  CHECK(f.loop->next_watchdog_ns() == f.clock.now_ns() + kPeriodNs);
  for (int k = 0; k < 20; ++k) f.period_with_state(k);
  const std::int64_t last_state_ns = f.clock.now_ns();
  REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
  const std::int64_t limit_ns = f.loop->next_watchdog_ns();
  CHECK(limit_ns - last_state_ns == 5 * kPeriodNs / 2);
  // The runner wakes at the limit (no state came): the hold, within 3 periods of the state.
  f.clock.set_ns(limit_ns - 1);
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  f.clock.set_ns(limit_ns);
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  CHECK(f.clock.now_ns() - last_state_ns <= 3 * kPeriodNs);
  CHECK(f.sink.command().mode == controller_status_t::MODE_SAFE_HOLD);
  CHECK(f.sink.command().state_seq == 19);
  // In the hold, a hold command every period.
  CHECK(f.loop->next_watchdog_ns() == limit_ns + kPeriodNs);
  const int commands = f.sink.commands();
  f.clock.set_ns(limit_ns + kPeriodNs);
  f.loop->step();
  CHECK(f.sink.commands() == commands + 1);
}

TEST_CASE("state trigger: an answer past the deadline is counted, the compute time runs from the state's arrival",
          "[daemon]") {
  SpyState spy;
  LoopFixture f(LoopFixture::config(), LoopOptions{}, &spy);
  CycleTimingLog timing(8);
  // A loop of its own, with the timing log, on the fixture's clock and sink.
  ControlLoop loop(
      LoopFixture::config(),
      std::make_unique<SpyController>(gpmpc::core::make_skill_controller(LoopFixture::config().skill), spy), f.sink,
      f.clock, LoopOptions{}, nullptr, &timing);
  loop.warm_up();
  spy.clock = &f.clock;  // from here on, each step takes step_cost_ns
  const auto feed_and_step = [&](std::int64_t seq) {
    f.clock.advance_ns(kPeriodNs);
    const StateBytes b = encode(planar_state(seq, seq * 10'000));
    loop.on_state_message(b.bytes.data(), b.size);
    f.clock.advance_ns(300'000);  // the state waited 0.3 ms for its step
    loop.step();
  };
  spy.step_cost_ns = 500'000;
  feed_and_step(0);
  CHECK(loop.counters().late_answers == 0);
  CHECK(loop.compute_histogram().max_us() == Approx(800.0));
  CHECK(loop.step_histogram().max_us() == Approx(500.0));
  spy.step_cost_ns = 2'000'000;
  feed_and_step(1);
  CHECK(loop.counters().late_answers == 1);
  CHECK(f.sink.status().deadline_misses == 1);
  REQUIRE(timing.rows().size() == 2);
  const CycleTiming& row = timing.rows()[1];
  CHECK(row.state_seq == 1);
  CHECK(row.step_start_ns - row.received_ns == 300'000);
  CHECK(row.stepped_ns - row.step_start_ns == 2'000'000);
  CHECK(row.published_ns >= row.encoded_ns);
  CHECK(row.encoded_ns >= row.stepped_ns);

  SECTION("lock-step has no answer deadline") {
    ControlLoop lockstep_loop(
        LoopFixture::config(),
        std::make_unique<SpyController>(gpmpc::core::make_skill_controller(LoopFixture::config().skill), spy), f.sink,
        f.clock, loop_options(true, -1.0));
    const StateBytes b = encode(planar_state(0, 0));
    lockstep_loop.on_state_message(b.bytes.data(), b.size);
    lockstep_loop.step();
    CHECK(lockstep_loop.counters().late_answers == 0);
    CHECK(lockstep_loop.counters().controller_steps == 1);
  }
}

TEST_CASE("lock-step: a sender slowed by a busy machine is waited for, one that has gone is held", "[daemon]") {
  LoopOptions options = loop_options(true, -1.0);
  options.lockstep_timeout_s = 0.5;
  LoopFixture f(LoopFixture::config(), options);
  f.feed(planar_state(0, 0));
  f.loop->step();
  const std::int64_t last_state_ns = f.clock.now_ns();
  CHECK(f.loop->next_watchdog_ns() - last_state_ns == 500'000'000);
  // Forty periods of wall time without a state: no arm time has passed, so
  // no hold, and the next state is stepped as the in-process run would.
  f.clock.advance_ns(40 * kPeriodNs);
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.loop->counters().watchdog_trips == 0);
  f.feed(planar_state(1, 10'000));
  f.loop->step();
  CHECK(f.loop->counters().controller_steps == 2);
  CHECK(f.loop->skill_time_s() == Approx(0.01));
  // Gone for the limit: the hold.
  f.clock.advance_ns(500'000'000);
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  CHECK(f.loop->counters().watchdog_trips == 1);
}

TEST_CASE("lock-step: the watchdog's limit must be a positive number of seconds", "[daemon]") {
  RecordingSink sink;
  ManualClock clock;
  const SystemConfig& c = LoopFixture::config();
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::infinity(), std::nan("")}) {
    LoopOptions options = loop_options(true, -1.0);
    options.lockstep_timeout_s = bad;
    CHECK_THROWS_AS(ControlLoop(c, gpmpc::core::make_skill_controller(c.skill), sink, clock, options),
                    std::invalid_argument);
  }
}

TEST_CASE("lock-step needs the state trigger", "[daemon]") {
  RecordingSink sink;
  ManualClock clock;
  const SystemConfig& c = LoopFixture::config();
  CHECK_THROWS_AS(ControlLoop(c, gpmpc::core::make_skill_controller(c.skill), sink, clock,
                              loop_options(true, -1.0, Trigger::kClock)),
                  std::invalid_argument);
}

TEST_CASE("deferred status: a commanded step's status waits for publish_deferred_status or the next step", "[daemon]") {
  LoopOptions options;
  options.defer_status = true;
  LoopFixture f(LoopFixture::config(), options);
  f.loop->step();  // waiting: nothing commanded, the status goes at once
  CHECK(f.sink.statuses() == 1);
  f.period_with_state(0);
  CHECK(f.sink.commands() == 1);
  CHECK(f.sink.statuses() == 1);
  REQUIRE(f.loop->has_deferred_status());
  f.loop->publish_deferred_status();
  CHECK(f.sink.statuses() == 2);
  CHECK(f.sink.status().state_seq == 0);
  CHECK_FALSE(f.loop->has_deferred_status());
  f.loop->publish_deferred_status();  // nothing waits: nothing sent
  CHECK(f.sink.statuses() == 2);
  // Not published by the runner: the next step sends it first, in order.
  f.period_with_state(1);
  f.period_with_state(2);
  CHECK(f.sink.statuses() == 3);
  CHECK(f.sink.status().state_seq == 1);
  CHECK(f.loop->counters().statuses == 4);
}

namespace {

gpmpc::protocol::MessageAuthenticator test_authenticator(std::uint8_t fill) {
  gpmpc::protocol::MessageKey key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<std::uint8_t>(fill * 3 + i);
  return gpmpc::protocol::MessageAuthenticator(key);
}

StateBytes signed_state(const arm_state_t& s, const gpmpc::protocol::MessageAuthenticator& auth) {
  StateBytes b = encode(s);
  auth.sign(b.bytes.data(), b.size);
  return b;
}

constexpr std::int64_t kLoopSession = 0x10c0;
constexpr std::int64_t kOtherController = 0x20c0;

}  // namespace

TEST_CASE("authentication: with a key, only signed states count, and forged ones never hold the arm",
          "[daemon][security]") {
  using C = controller_status_t;
  const auto key = test_authenticator(1), other_key = test_authenticator(2);
  LoopOptions options;
  options.authenticator = key;
  options.session_id = kLoopSession;
  LoopFixture f(LoopFixture::config(), options);
  const auto feed = [&f](const StateBytes& b) { f.loop->on_state_message(b.bytes.data(), b.size); };

  for (std::int64_t k = 0; k < 20; ++k) {
    f.clock.advance_ns(kPeriodNs);
    // Before each real state, what a forger without the key can send: a
    // state steering the arm 3 rad off (unsigned, or under another key),
    // a flipped bit, garbage, a NaN state.
    arm_state_t forged = planar_state(k, k * 10'000, 4.05, 4.2);
    feed(encode(forged));
    feed(signed_state(forged, other_key));
    StateBytes flipped = signed_state(planar_state(k, k * 10'000), key);
    flipped.bytes[static_cast<std::size_t>(20 + k)] ^= 0x10;
    feed(flipped);
    StateBytes garbage;
    garbage.size = flipped.size;
    feed(garbage);
    feed(encode(planar_state(k, k * 10'000, std::nan(""))));
    feed(signed_state(planar_state(k, k * 10'000), key));
    f.loop->step();
    REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
    REQUIRE(f.sink.command().state_seq == k);
    REQUIRE(f.sink.command_verifies(key));
    REQUIRE_FALSE(f.sink.command_verifies(other_key));
    REQUIRE(f.sink.status_verifies(key));
  }
  const auto& rejected = f.loop->validator().rejected();
  CHECK(rejected[C::REJECT_UNAUTHENTICATED] == 20 * 5);
  CHECK(f.loop->counters().watchdog_trips == 0);
  CHECK(f.loop->counters().hold_steps == 0);
  CHECK(f.loop->counters().sessions == 1);
  CHECK(f.sink.command().session_id == kLoopSession);
  CHECK(f.sink.status().session_id == kLoopSession);
  CHECK(f.sink.status().rejected[C::REJECT_UNAUTHENTICATED] == 100);
  for (int i = 0; i < 12; ++i)
    if (i != C::REJECT_UNAUTHENTICATED) CHECK(f.sink.status().rejected[i] == 0);
}

TEST_CASE("without a key, messages are not signed and states are not authenticated", "[daemon][security]") {
  LoopFixture f;
  f.period_with_state(0);
  const arm_command_t command = f.sink.command();
  for (const std::uint8_t byte : command.mac) CHECK(byte == 0);
  CHECK(f.sink.command_verifies(gpmpc::protocol::MessageAuthenticator{}));
  CHECK(f.loop->validator().rejected(RejectCause::kUnauthenticated) == 0);
}

TEST_CASE("a bad state holds the arm for the step even when a valid state follows it", "[daemon][security]") {
  LoopFixture f;
  for (int k = 0; k < 5; ++k) f.period_with_state(k);
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(5, 50'000, std::nan("")));
  f.feed(planar_state(6, 60'000));
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  CHECK(f.sink.command().state_seq == 6);  // the hold answers the newest valid state
  CHECK(f.loop->counters().watchdog_trips == 1);
  f.period_with_state(7);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.sink.command().state_seq == 7);
}

TEST_CASE("states of another arm session are rejected until the followed one is declared lost", "[daemon][security]") {
  LoopFixture f;
  for (int k = 0; k < 3; ++k) f.period_with_state(k);  // session 0
  f.clock.advance_ns(kPeriodNs);
  arm_state_t other = planar_state(3, 30'000, 2.0, 2.0);
  other.session_id = 99;
  f.feed(other);
  f.loop->step();
  CHECK(f.loop->validator().rejected(RejectCause::kOtherSession) == 1);
  CHECK(f.sink.command().state_seq == 2);
  // Silence: the watchdog declares the sender lost; the other session is then taken.
  for (int k = 0; k < 4; ++k) {
    f.clock.advance_ns(kPeriodNs);
    f.loop->step();
  }
  REQUIRE(f.loop->mode() == DaemonMode::kSafeHold);
  f.clock.advance_ns(kPeriodNs);
  other.seq = 4;
  other.utime = 40'000;
  f.feed(other);
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.loop->validator().session_id() == 99);
  CHECK(f.loop->counters().sessions == 2);
}

TEST_CASE("lease: a state naming another controller stops this loop commanding, without a fight",
          "[daemon][security]") {
  LoopOptions options;
  options.session_id = kLoopSession;
  LoopFixture f(LoopFixture::config(), options);
  const auto state = [](std::int64_t seq, std::int64_t lease) {
    arm_state_t s = planar_state(seq, seq * 10'000);
    s.lease_session_id = lease;
    return s;
  };
  const auto period = [&f](const arm_state_t& s) {
    f.clock.advance_ns(kPeriodNs);
    f.feed(s);
    f.loop->step();
  };
  period(state(0, 0));  // free: this loop answers, claiming it
  REQUIRE(f.sink.commands() == 1);
  for (std::int64_t k = 1; k < 5; ++k) period(state(k, kLoopSession));
  REQUIRE(f.sink.commands() == 5);
  const double skill_time = f.loop->skill_time_s();

  // Another controller took the arm (this loop stalled past the lease).
  for (std::int64_t k = 5; k < 40; ++k) period(state(k, kOtherController));
  CHECK(f.sink.commands() == 5);  // not one command: no fight, no hold
  CHECK(f.loop->mode() == DaemonMode::kNoLease);
  CHECK(f.sink.status().mode == controller_status_t::MODE_NO_LEASE);
  CHECK(f.loop->lease_holder_elsewhere() == kOtherController);
  CHECK(f.loop->counters().no_lease_steps == 35);
  CHECK(f.loop->counters().states_leased_elsewhere == 35);
  CHECK(f.loop->counters().watchdog_trips == 0);
  f.loop->release_lease();  // not ours to release
  CHECK(f.sink.commands() == 5);

  // Free again: the next state starts a new session; the skill goes on from where it stopped.
  period(state(40, 0));
  CHECK(f.sink.commands() == 6);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.loop->lease_holder_elsewhere() == 0);
  CHECK(f.loop->skill_time_s() == Approx(skill_time).margin(1e-12));
  CHECK(f.loop->counters().sessions == 2);

  SECTION("at shutdown the loop releases the lease with its last message") {
    const std::int64_t commands = f.loop->counters().commands;
    f.loop->release_lease();
    CHECK(f.sink.commands() == 7);
    const arm_command_t release = f.sink.command();
    CHECK((release.flags & arm_command_t::FLAG_RELEASE_LEASE) != 0);
    CHECK(release.state_seq == 40);
    CHECK(release.session_id == kLoopSession);
    CHECK(f.loop->counters().commands == commands);  // not a command the arm applies
    CHECK(f.loop->counters().lease_releases == 1);
  }
}

TEST_CASE("out of envelope: the newest state itself is answered with model-free damping, and the loop resumes",
          "[daemon][security]") {
  using C = controller_status_t;
  LoopFixture f;
  for (int k = 0; k < 5; ++k) f.period_with_state(k);
  const double skill_time = f.loop->skill_time_s();
  // A runaway: finite, but far past the envelope (|q| > 100 rad, |q̇| > 100 rad/s).
  for (std::int64_t k = 5; k < 15; ++k) {
    f.clock.advance_ns(kPeriodNs);
    arm_state_t runaway = planar_state(k, k * 10'000, 150.0 + static_cast<double>(k), 1.2);
    runaway.qd[0] = 972.0;
    runaway.qd[1] = -3.0;
    runaway.session_id = 0;
    f.feed(runaway);
    REQUIRE(f.loop->has_new_state());  // answered at once, not at the watchdog's next wake-up
    f.loop->step();
    REQUIRE(f.loop->mode() == DaemonMode::kSafeHold);
    const arm_command_t command = f.sink.command();
    CHECK(command.state_seq == k);  // the simulator obeys only answers to its recent states
    CHECK(command.state_utime == k * 10'000);
    // −K_d q̇ (K_d = 2 N m s/rad), clipped to ±40 N m: no model term on a q that cannot be trusted.
    CHECK(command.tau[0] == -40.0);
    CHECK(command.tau[1] == Approx(6.0));
    CHECK((command.flags & arm_command_t::FLAG_TORQUE_CLIPPED) != 0);
    CHECK((f.sink.status().flags & C::FLAG_OUT_OF_ENVELOPE) != 0);
  }
  CHECK(f.loop->validator().rejected(RejectCause::kOutOfEnvelope) == 10);
  CHECK(f.loop->validator().rejected(RejectCause::kNonFinite) == 0);  // the cause named as it is
  CHECK(f.loop->counters().watchdog_trips == 1);
  CHECK(f.loop->counters().envelope_hold_steps == 10);
  CHECK(f.loop->skill_time_s() == skill_time);  // the hold does not consume skill time

  // Back inside: the skill resumes where its clock stopped.
  f.period_with_state(15);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.sink.command().state_seq == 15);
  CHECK((f.sink.status().flags & C::FLAG_OUT_OF_ENVELOPE) == 0);

  // Outside and back inside within one period: one hold (any bad state
  // holds its step), answering the valid state, then the skill.
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(16, 160'000, 500.0));
  f.feed(planar_state(17, 170'000));
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  CHECK(f.sink.command().state_seq == 17);
  CHECK((f.sink.status().flags & C::FLAG_OUT_OF_ENVELOPE) == 0);
  f.period_with_state(18);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
}

TEST_CASE("out of envelope from the first state: answered, though no state was ever accepted", "[daemon][security]") {
  LoopFixture f;
  f.clock.advance_ns(kPeriodNs);
  arm_state_t runaway = planar_state(0, 0, 1.05, 1.2);
  runaway.qd[1] = 1e4;
  f.feed(runaway);
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kSafeHold);
  REQUIRE(f.sink.commands() == 1);
  CHECK(f.sink.command().state_seq == 0);
  CHECK(f.sink.command().tau[1] == -40.0);
}

TEST_CASE("continuous joints: the angle is taken modulo 2 pi around the skill's start before it is checked or used",
          "[daemon]") {
  CHECK(wrap_angle(1.05, 1.05) == 1.05);
  CHECK(wrap_angle(1.05 + 16 * 2 * M_PI, 1.05) == Approx(1.05).margin(1e-12));
  CHECK(wrap_angle(1.05 - 3 * 2 * M_PI, 1.05) == Approx(1.05).margin(1e-12));
  CHECK(wrap_angle(1.05 + M_PI, 1.05) == Approx(1.05 + M_PI));  // the upper end is in the turn
  CHECK(wrap_angle(1.05 - M_PI, 1.05) == Approx(1.05 + M_PI));  // the lower end is not
  CHECK(wrap_angle(-0.5, 3.0) == Approx(-0.5 + 2 * M_PI));

  SystemConfig config = LoopFixture::config();
  config.run.continuous_joints = {true, false};
  LoopFixture f(config, LoopOptions{});
  LoopFixture reference;
  for (std::int64_t k = 0; k < 10; ++k) {
    // Joint 1 has turned 20 times: the same pose, and the same answer.
    const arm_state_t turned = planar_state(k, k * 10'000, 1.05 + 20 * 2 * M_PI + 0.01 * static_cast<double>(k));
    const arm_state_t plain = planar_state(k, k * 10'000, 1.05 + 0.01 * static_cast<double>(k));
    for (LoopFixture* fixture : {&f, &reference}) fixture->clock.advance_ns(kPeriodNs);
    f.feed(turned);
    reference.feed(plain);
    f.loop->step();
    reference.loop->step();
    REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
    CHECK(f.sink.command().tau[0] == Approx(reference.sink.command().tau[0]).margin(1e-9));
    CHECK(f.sink.command().tau[1] == Approx(reference.sink.command().tau[1]).margin(1e-9));
  }
  // Joint 2 is not continuous: the same turns there are out of the envelope.
  f.clock.advance_ns(kPeriodNs);
  f.feed(planar_state(10, 100'000, 1.15, 1.2 + 20 * 2 * M_PI));
  f.loop->step();
  CHECK(f.loop->validator().rejected(RejectCause::kOutOfEnvelope) == 1);
}

TEST_CASE("a pause of the loop: queued states are stale, and the skill clock does not jump over it",
          "[daemon][security]") {
  LoopFixture f;
  const auto feed_at = [&f](const arm_state_t& s, std::int64_t arrived_ns) {
    const StateBytes b = encode(s);
    f.loop->on_state_message(b.bytes.data(), b.size, arrived_ns);
  };
  for (std::int64_t k = 0; k < 10; ++k) {
    f.clock.advance_ns(kPeriodNs);
    feed_at(planar_state(k, k * 10'000), f.clock.now_ns());
    f.loop->step();
  }
  const double skill_time = f.loop->skill_time_s();
  REQUIRE(skill_time == Approx(0.09));
  // The loop is paused for 1 s while the arm goes on at 100 Hz; then it
  // reads what the kernel queued: 100 states, the oldest 1 s old.
  const std::int64_t pause_start_ns = f.clock.now_ns();
  f.clock.advance_ns(100 * kPeriodNs);
  for (std::int64_t k = 10; k < 110; ++k) feed_at(planar_state(k, k * 10'000), pause_start_ns + (k - 9) * kPeriodNs);
  // Those within the watchdog's limit of now (2.5 periods: 107 to 109) are
  // fresh; the rest were stale when handled and were never controlled from.
  CHECK(f.loop->counters().stale_on_arrival == 97);
  f.loop->step();
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.sink.command().state_seq == 109);
  CHECK(f.loop->counters().watchdog_trips == 1);  // the gap, seen when the first fresh state came
  // The skill goes on from where it stopped at the first fresh state (107),
  // not 1 s later.
  CHECK(f.loop->skill_time_s() == Approx(skill_time + 0.02).margin(1e-9));

  SECTION("the next states run on as usual") {
    for (std::int64_t k = 110; k < 115; ++k) {
      f.clock.advance_ns(kPeriodNs);
      feed_at(planar_state(k, k * 10'000), f.clock.now_ns());
      f.loop->step();
    }
    CHECK(f.loop->skill_time_s() == Approx(skill_time + 0.07).margin(1e-9));
    CHECK(f.loop->counters().watchdog_trips == 1);
  }
  SECTION("only stale states: the watchdog holds, answering the newest") {
    LoopFixture g;
    for (std::int64_t k = 0; k < 3; ++k) {
      g.clock.advance_ns(kPeriodNs);
      const StateBytes b = encode(planar_state(k, k * 10'000));
      g.loop->on_state_message(b.bytes.data(), b.size, g.clock.now_ns());
      g.loop->step();
    }
    const std::int64_t paused_ns = g.clock.now_ns();
    g.clock.advance_ns(50 * kPeriodNs);
    const StateBytes late = encode(planar_state(3, 30'000));
    g.loop->on_state_message(late.bytes.data(), late.size, paused_ns + kPeriodNs);
    g.loop->step();
    CHECK(g.loop->mode() == DaemonMode::kSafeHold);
    CHECK(g.sink.command().state_seq == 3);
  }
}

TEST_CASE("no lease: a state outside the envelope is not this loop's to answer, and is not left waiting",
          "[daemon][security]") {
  LoopOptions options;
  options.session_id = kLoopSession;
  LoopFixture f(LoopFixture::config(), options);
  f.clock.advance_ns(kPeriodNs);
  arm_state_t leased = planar_state(0, 0);
  leased.lease_session_id = kOtherController;
  f.feed(leased);
  f.loop->step();
  REQUIRE(f.loop->mode() == DaemonMode::kNoLease);
  f.clock.advance_ns(kPeriodNs);
  arm_state_t runaway = planar_state(1, 10'000, 500.0);
  runaway.lease_session_id = kOtherController;
  f.feed(runaway);
  f.loop->step();
  CHECK(f.sink.commands() == 0);
  // Nothing is left for a step to answer: the loop sleeps until the next state or period.
  CHECK_FALSE(f.loop->has_new_state());
  CHECK(f.loop->next_watchdog_ns() > f.clock.now_ns());
}

TEST_CASE("the status carries the adaptive model's counters and flags", "[daemon]") {
  SECTION("a skill with the adaptive model") {
    SystemConfig c = builtin_config("planar-joint");
    c.skill.adaptive_model = true;
    LoopFixture f(c, loop_options(false, -1.0));
    for (int k = 0; k < 30; ++k) f.period_with_state(k);
    const controller_status_t s = f.sink.status();
    CHECK((s.flags & controller_status_t::FLAG_ADAPTIVE_MODEL) != 0);
    CHECK((s.flags & controller_status_t::FLAG_ADAPTIVE_FALLBACK) == 0);
    const auto* counters = f.loop->controller().adaptive_model().counters;
    REQUIRE(counters != nullptr);
    // Every state after the first gives one period's equation (|qd| = 0.2 rad/s, above the threshold).
    CHECK(s.adaptive[controller_status_t::ADAPTIVE_UPDATES] == counters->updates);
    CHECK(counters->updates >= 20);
    CHECK(s.adaptive[controller_status_t::ADAPTIVE_SKIPPED_NO_EXCITATION] == counters->skipped_no_excitation);
    CHECK(s.adaptive[controller_status_t::ADAPTIVE_RESETS] == 0);
    CHECK(s.adaptive[6] == 0);
    CHECK(s.adaptive[7] == 0);
  }
  SECTION("a skill without one") {
    LoopFixture f;
    for (int k = 0; k < 5; ++k) f.period_with_state(k);
    const controller_status_t s = f.sink.status();
    CHECK((s.flags & (controller_status_t::FLAG_ADAPTIVE_MODEL | controller_status_t::FLAG_ADAPTIVE_FALLBACK)) == 0);
    for (std::int64_t v : s.adaptive) CHECK(v == 0);
  }
}
