// Run-time skill control: the skill service's checks, the control loop's
// switch at a step boundary, its torque rate limit, and what the status
// reports. The loop runs on a manual clock in this thread; the service
// runs on another, as in the daemon, and hands each request over through
// the mailbox.
#include <catch2/catch.hpp>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <thread>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>
#include <gpmpc/skill_command_t.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/daemon/control_loop.hpp"
#include "gpmpc/daemon/skill_requests.hpp"
#include "gpmpc/daemon/skill_service.hpp"
#include "gpmpc/lcm/checked_decode.hpp"
#include "gpmpc/lcm/message_auth.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_catalogue.hpp"
#include "gpmpc/setup/skill_file.hpp"
#include "support/allocation_counter.hpp"

using namespace gpmpc::daemon;
using gpmpc::arm_command_t;
using gpmpc::arm_state_t;
using gpmpc::controller_status_t;
using gpmpc::skill_command_t;
using gpmpc::setup::builtin_config;
using gpmpc::setup::SystemConfig;

namespace {

constexpr std::int64_t kStepNs = 10'000'000;  // the planar skills' 10 ms
constexpr double kTorqueStepNm = 1.5;

// The newest command and status, decoded; nothing else kept.
class LatestMessages final : public MessageSink {
 public:
  void publish(const std::string& channel, const void* data, int size) noexcept override {
    if (channel == "ARM_COMMAND") {
      command_ok_ = command_.decode(data, 0, size) == size;
      ++commands_;
    } else {
      status_size_ = size;
      std::memcpy(status_bytes_.data(), data, static_cast<std::size_t>(size));
    }
  }
  const arm_command_t& command() const {
    REQUIRE(command_ok_);
    return command_;
  }
  controller_status_t status() const {
    controller_status_t s;
    REQUIRE(s.decode(status_bytes_.data(), 0, status_size_) == status_size_);
    return s;
  }
  int commands() const { return commands_; }

 private:
  arm_command_t command_{};
  bool command_ok_ = false;
  int commands_ = 0;
  std::array<unsigned char, 4096> status_bytes_{};
  int status_size_ = 0;
};

std::unique_ptr<gpmpc::core::SkillController> trained(const std::string& builtin) {
  return gpmpc::core::make_skill_controller(builtin_config(builtin).skill);
}

// "slow" loads wait for this (bounded), as a long training does.
std::atomic<bool> slow_load_released{false};

// The loader of the tests: a built-in skill's name as the "path"; "wam" is
// a skill for another arm, "slow" planar-task once released, anything else
// a file that fails to load.
LoadedSkill load_builtin(const std::string& path) {
  if (path == "slow") {
    for (int k = 0; k < 20000 && !slow_load_released.load(); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return load_builtin("planar-task");
  }
  if (path == "wam") {
    LoadedSkill other{trained("planar-task"), "wam4, 4 joints"};
    return other;
  }
  if (gpmpc::setup::find_builtin_skill(path) == nullptr)
    throw SkillLoadError(RequestResult::kLoadFailed, path + ": no such skill file");
  LoadedSkill loaded{trained(path), gpmpc::setup::arm_identity(builtin_config(path).skill.model)};
  loaded.controller->warm_up();
  return loaded;
}

struct Encoded {
  std::array<unsigned char, 8192> bytes{};
  int size = 0;
};

Encoded encode_request(std::int64_t id, std::int32_t action, const std::string& skill = "",
                       const std::string& path = "", const gpmpc::protocol::MessageAuthenticator* key = nullptr) {
  skill_command_t c{};
  c.utime = id;
  c.seq = id;
  c.request_id = id;
  c.action = action;
  c.skill = skill;
  c.path = path;
  Encoded e;
  e.size = c.encode(e.bytes.data(), 0, static_cast<int>(e.bytes.size()));
  REQUIRE(e.size > 0);
  if (key != nullptr) key->sign(e.bytes.data(), e.size);
  return e;
}

// The planar-joint skill on a loop with a skill service; states come every
// period along a slow motion, as from an arm.
struct SwitchFixture {
  explicit SwitchFixture(const gpmpc::protocol::MessageAuthenticator& key = {}) {
    LoopOptions options;
    options.skill_requests = &mailbox;
    options.switch_torque_step_nm = kTorqueStepNm;
    options.authenticator = key;
    loop = std::make_unique<ControlLoop>(config(), trained("planar-joint"), sink, clock, options);
    loop->warm_up();
    SkillServiceOptions service_options;
    service_options.authenticator = key;
    service_options.arm = gpmpc::setup::arm_identity(config().skill.model);
    service_options.joints = 2;
    service_options.period_s = config().skill.period_s;
    service = std::make_unique<SkillService>(mailbox, &load_builtin, service_options);
  }
  static const SystemConfig& config() {
    static const SystemConfig c = builtin_config("planar-joint");
    return c;
  }
  void period() {
    clock.advance_ns(kStepNs);
    feed_state();
    const double before[2] = {sink.commands() > 0 ? sink.command().tau[0] : 0.0,
                              sink.commands() > 0 ? sink.command().tau[1] : 0.0};
    const bool had_command = sink.commands() > 0;
    loop->step();
    if (had_command) {
      const double change =
          std::max(std::abs(sink.command().tau[0] - before[0]), std::abs(sink.command().tau[1] - before[1]));
      if (loop->switching() || just_switched)
        largest_change_in_transition = std::max(largest_change_in_transition, change);
    }
    just_switched = loop->switching();
  }
  // The next state of the motion arrives (not yet stepped on).
  void feed_state() {
    arm_state_t s{};
    s.seq = seq;
    s.utime = seq * 10'000;
    s.num_joints = 2;
    s.q[0] = 1.05 + 0.002 * static_cast<double>(seq);
    s.q[1] = 1.2 - 0.001 * static_cast<double>(seq);
    s.qd[0] = 0.2;
    s.qd[1] = -0.1;
    std::array<unsigned char, 512> bytes{};
    const int size = s.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    REQUIRE(size > 0);
    if (signer.has_key()) signer.sign(bytes.data(), size);
    loop->on_state_message(bytes.data(), size);
    ++seq;
  }
  // The service handles the request on its own thread while the loop
  // steps; returns once the service is done with it (bounded in steps).
  void request(const Encoded& e, bool wait_for_loads = true) {
    std::atomic<bool> handled{false};
    std::thread service_thread([&] {
      service->handle(e.bytes.data(), e.size);
      if (wait_for_loads) service->finish_loads();
      handled.store(true);
    });
    for (int k = 0; k < 200000 && !handled.load(); ++k) {
      period();
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    service_thread.join();
    REQUIRE(handled.load());
  }
  void run(int periods) {
    for (int k = 0; k < periods; ++k) period();
  }

  gpmpc::protocol::MessageAuthenticator signer;  // signs the states when keyed
  ManualClock clock{1'000'000'000};
  LatestMessages sink;
  SkillMailbox mailbox;
  std::unique_ptr<ControlLoop> loop;
  std::unique_ptr<SkillService> service;
  std::int64_t seq = 0;
  bool just_switched = false;
  double largest_change_in_transition = 0.0;
};

}  // namespace

TEST_CASE("skill requests: a loaded skill starts at a step boundary, from its beginning, rate limited",
          "[daemon][skill]") {
  SwitchFixture f;
  f.run(100);
  REQUIRE(f.loop->mode() == DaemonMode::kRunningSkill);
  controller_status_t s = f.sink.status();
  CHECK(s.active_skill == "planar-joint");
  CHECK(s.loaded_skills == 1);
  CHECK(s.request_id == -1);
  CHECK(s.request_result == controller_status_t::REQUEST_NONE);
  CHECK(s.skill_progress == Approx(f.loop->skill_time_s() / 8.0));

  f.request(encode_request(10, skill_command_t::ACTION_LOAD, "", "planar-task"));
  s = f.sink.status();
  CHECK(s.request_id == 10);
  CHECK(s.request_result == controller_status_t::REQUEST_DONE);
  CHECK(s.loaded_skills == 2);
  CHECK(s.active_skill == "planar-joint");  // loaded, not started: the skill went on meanwhile
  CHECK((f.loop->mode() == DaemonMode::kRunningSkill || f.loop->mode() == DaemonMode::kHoldingFinalPose));

  const double before_switch_s = f.loop->skill_time_s();
  REQUIRE(before_switch_s > 1.0);
  f.largest_change_in_transition = 0.0;
  std::int64_t seq_before = f.seq;
  f.request(encode_request(11, skill_command_t::ACTION_START, "planar-task"));
  s = f.sink.status();
  CHECK(s.request_id == 11);
  CHECK(s.request_result == controller_status_t::REQUEST_DONE);
  CHECK(s.active_skill == "planar-task");
  CHECK(s.skill_switches == 1);
  // The new skill's clock started at the switch: it is no older than the
  // periods that have passed since.
  CHECK(f.loop->skill_time_s() <= 0.01 * static_cast<double>(f.seq - seq_before) + 1e-9);
  CHECK(f.loop->controller().spec().name == "planar-task");
  f.run(300);
  CHECK_FALSE(f.loop->switching());
  const LoopCounters& c = f.loop->counters();
  CHECK(c.switch_limited_steps > 0);  // the task skill wants other torques than the joint skill left
  const TorqueStepStatistics& t = f.loop->torque_steps();
  CHECK(t.max_at_switch_nm <= kTorqueStepNm + 1e-12);
  CHECK(f.largest_change_in_transition <= kTorqueStepNm + 1e-12);
  CHECK(t.switch_steps >= c.switch_limited_steps);
  CHECK(t.ordinary_steps > 300);
  CHECK(t.max_ordinary_nm > 0.0);
  CHECK(c.skill_requests == 3);  // the load's pending and done, the start
  CHECK(c.skill_requests_refused == 0);
}

TEST_CASE("skill requests: bad requests are refused and counted while the skill runs on unchanged", "[daemon][skill]") {
  SwitchFixture f;
  SwitchFixture reference;  // the same states, no requests
  const auto both = [&](int periods) {
    for (int k = 0; k < periods; ++k) {
      f.period();
      reference.period();
      REQUIRE(f.sink.command().tau[0] == reference.sink.command().tau[0]);
      REQUIRE(f.sink.command().tau[1] == reference.sink.command().tau[1]);
    }
  };
  both(50);
  struct Case {
    Encoded request;
    std::int32_t result;
  };
  const Case cases[] = {
      {encode_request(20, skill_command_t::ACTION_START, "no-such-skill"), controller_status_t::REQUEST_UNKNOWN_SKILL},
      {encode_request(21, skill_command_t::ACTION_SELECT, "no-such-skill"), controller_status_t::REQUEST_UNKNOWN_SKILL},
      {encode_request(22, skill_command_t::ACTION_LOAD, "", "wam"), controller_status_t::REQUEST_WRONG_ARM},
      {encode_request(23, skill_command_t::ACTION_LOAD, "", "missing.gpskill"),
       controller_status_t::REQUEST_LOAD_FAILED},
      {encode_request(24, 99), controller_status_t::REQUEST_INVALID},
      {encode_request(25, skill_command_t::ACTION_LOAD), controller_status_t::REQUEST_INVALID},
      {encode_request(26, skill_command_t::ACTION_START, std::string(64, 'n')), controller_status_t::REQUEST_INVALID},
      {encode_request(26, skill_command_t::ACTION_STOP), controller_status_t::REQUEST_REPLAYED},
      {encode_request(3, skill_command_t::ACTION_STOP), controller_status_t::REQUEST_REPLAYED},
  };
  // The service handles a request on a thread of its own while the loop
  // and the reference take the same states.
  const auto handle_while_stepping = [&](const Encoded& request) {
    std::atomic<bool> handled{false};
    std::thread service_thread([&] {
      f.service->handle(request.bytes.data(), request.size);
      f.service->finish_loads();
      handled.store(true);
    });
    for (int k = 0; k < 200000 && !handled.load(); ++k) {
      both(1);
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    service_thread.join();
    both(1);
  };
  std::int64_t refused = 0;
  for (const Case& c : cases) {
    handle_while_stepping(c.request);
    ++refused;
    const controller_status_t s = f.sink.status();
    INFO("request " << s.request_id);
    CHECK(s.request_result == c.result);
    CHECK(s.requests_refused == refused);
    CHECK(s.active_skill == "planar-joint");
    CHECK(s.loaded_skills == 1);
    // The skill goes on (a slow load can let it reach its final pose).
    CHECK((f.loop->mode() == DaemonMode::kRunningSkill || f.loop->mode() == DaemonMode::kHoldingFinalPose));
    CHECK(f.loop->mode() == reference.loop->mode());
  }
  // Malformed string lengths (lcm-gen's decoder throws on 0 and below, and
  // overflows on the most negative): refused, no crash.
  std::int64_t malformed_id = 40;
  for (const std::uint32_t length : {0x00000000U, 0xffffffffU, 0x80000000U, 0x7fffffffU}) {
    INFO("name length 0x" << std::hex << length);
    Encoded malformed = encode_request(malformed_id++, skill_command_t::ACTION_START, "planar-joint");
    // The name's length, big-endian.
    const int at = gpmpc::protocol::kSkillCommandFirstStringOffset;
    for (int i = 0; i < 4; ++i)
      malformed.bytes[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>(length >> (8 * (3 - i)));
    handle_while_stepping(malformed);
    CHECK(f.sink.status().request_result == controller_status_t::REQUEST_INVALID);
    CHECK(f.sink.status().requests_refused == ++refused);
  }
  CHECK(f.loop->counters().skill_switches == 0);
  CHECK(f.service->counters().refused == refused - 2);  // the loop refused the unknown names
  both(20);
}

TEST_CASE("skill requests: with a bus key an unsigned request is dropped without a result, a signed one carried out",
          "[daemon][skill][security]") {
  const gpmpc::protocol::MessageAuthenticator key(gpmpc::protocol::new_message_key());
  SwitchFixture f(key);
  f.signer = key;
  f.run(20);
  f.request(encode_request(30, skill_command_t::ACTION_STOP));  // not signed
  f.run(1);
  controller_status_t s = f.sink.status();
  CHECK(s.request_id == -1);
  CHECK(s.requests_refused == 1);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  f.request(encode_request(31, skill_command_t::ACTION_STOP, "", "", &key));
  f.run(2);
  s = f.sink.status();
  CHECK(s.request_id == 31);
  CHECK(s.request_result == controller_status_t::REQUEST_DONE);
  CHECK(f.loop->mode() == DaemonMode::kStopped);
}

TEST_CASE("skill requests: stop holds where the arm is with the skill clock still, start runs it from its beginning",
          "[daemon][skill]") {
  SwitchFixture f;
  f.run(150);
  f.request(encode_request(40, skill_command_t::ACTION_STOP));
  f.run(200);
  REQUIRE(f.loop->mode() == DaemonMode::kStopped);
  CHECK_FALSE(f.loop->switching());
  const double stopped_at_s = f.loop->skill_time_s();
  f.run(10);
  CHECK(f.loop->skill_time_s() == stopped_at_s);
  controller_status_t s = f.sink.status();
  CHECK(s.mode == controller_status_t::MODE_STOPPED);
  CHECK(s.skill_progress == Approx(stopped_at_s / 8.0));
  // Stopped, the arm is held at the pose of a state it passed (the first
  // stopped step's), whatever states come since, with the model's gravity.
  const Eigen::VectorXd stop_pose = f.loop->stop_pose();
  const double stop_seq = (stop_pose(0) - 1.05) / 0.002;
  CHECK(stop_seq == Approx(std::round(stop_seq)).margin(1e-6));
  CHECK(stop_pose(1) == Approx(1.2 - 0.001 * std::round(stop_seq)).margin(1e-12));
  Eigen::VectorXd q(2), qd(2), gravity(2), hold(2);
  q << 1.05 + 0.002 * static_cast<double>(f.seq - 1), 1.2 - 0.001 * static_cast<double>(f.seq - 1);  // the newest
  qd << 0.2, -0.1;
  f.loop->controller().model_gravity(q, gravity);
  gpmpc::core::damped_hold_torque(gravity, qd, SwitchFixture::config().run.hold_damping_nms, hold);
  hold += 50.0 * (stop_pose - q);  // LoopOptions' default stiffness
  for (int j = 0; j < 2; ++j) hold(j) = std::clamp(hold(j), -40.0, 40.0);
  CHECK(f.sink.command().tau[0] == Approx(hold(0)).margin(1e-12));
  CHECK(f.sink.command().tau[1] == Approx(hold(1)).margin(1e-12));
  f.run(10);
  CHECK(f.loop->stop_pose() == stop_pose);
  CHECK(f.loop->counters().stopped_steps >= 200);

  const std::int64_t seq_before = f.seq;
  f.request(encode_request(41, skill_command_t::ACTION_START));
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.loop->skill_time_s() <= 0.01 * static_cast<double>(f.seq - seq_before) + 1e-9);
  CHECK(f.sink.status().active_skill == "planar-joint");
  CHECK(f.loop->counters().skill_switches == 2);
  CHECK(f.loop->torque_steps().max_at_switch_nm <= kTorqueStepNm + 1e-12);
}

TEST_CASE("skill requests: select switches a running skill at once, and a running skill cannot be replaced",
          "[daemon][skill]") {
  SwitchFixture f;
  f.run(30);
  f.request(encode_request(50, skill_command_t::ACTION_LOAD, "task", "planar-task"));
  const std::int64_t seq_before = f.seq;
  f.request(encode_request(51, skill_command_t::ACTION_SELECT, "task"));
  CHECK(f.sink.status().active_skill == "task");
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  CHECK(f.loop->skill_time_s() <= 0.01 * static_cast<double>(f.seq - seq_before) + 1e-9);
  // Loading over the running skill's name is refused; over another's it replaces it.
  f.request(encode_request(52, skill_command_t::ACTION_LOAD, "task", "planar-task-vel100"));
  CHECK(f.sink.status().request_result == controller_status_t::REQUEST_INVALID);
  f.request(encode_request(53, skill_command_t::ACTION_LOAD, "planar-joint", "planar-task-vel100"));
  CHECK(f.sink.status().request_result == controller_status_t::REQUEST_DONE);
  CHECK(f.sink.status().loaded_skills == 2);
  f.request(encode_request(54, skill_command_t::ACTION_SELECT, "planar-joint"));
  CHECK(f.loop->controller().spec().name == "planar-task-vel100");
  CHECK(f.loop->torque_steps().max_at_switch_nm <= kTorqueStepNm + 1e-12);
}

TEST_CASE("skill requests: the loop carries a switch out without allocating", "[daemon][skill][alloc]") {
  SwitchFixture f;
  f.request(encode_request(60, skill_command_t::ACTION_LOAD, "", "planar-task"));
  f.run(20);
  std::int64_t allocations = 0;
  using Step = std::pair<std::int32_t, const char*>;
  const Step steps[] = {{skill_command_t::ACTION_START, "planar-task"},
                        {skill_command_t::ACTION_STOP, ""},
                        {skill_command_t::ACTION_SELECT, "planar-joint"},
                        {skill_command_t::ACTION_START, ""}};
  for (const auto& [action, name] : steps) {
    PreparedRequest& r = f.mailbox.slot();
    r.request_id = 61 + action;
    r.action = static_cast<SkillAction>(action);
    REQUIRE(r.skill.assign(name));
    f.mailbox.post();
    f.clock.advance_ns(kStepNs);
    f.feed_state();  // the switch's first step answers it
    {
      gpmpc::test::NoAllocationGuard guard;
      f.loop->step();
      allocations += guard.stop();
    }
    REQUIRE(f.mailbox.done());
    CHECK(f.mailbox.slot().result == RequestResult::kDone);
    f.mailbox.clear();
    f.run(5);
  }
  CHECK(allocations == 0);
  CHECK(f.loop->counters().skill_switches == 4);  // the select while stopped changes the hold: ramped too
}

TEST_CASE("skill requests: a loop that starts stopped holds the arm until a start, then runs from the beginning",
          "[daemon][skill]") {
  SwitchFixture f;
  LoopOptions options;
  options.skill_requests = &f.mailbox;
  options.switch_torque_step_nm = kTorqueStepNm;
  options.start_stopped = true;
  f.loop = std::make_unique<ControlLoop>(SwitchFixture::config(), trained("planar-joint"), f.sink, f.clock, options);
  f.loop->warm_up();
  f.run(50);
  CHECK(f.loop->mode() == DaemonMode::kStopped);
  CHECK(f.sink.commands() == 50);  // every state answered, with the hold
  CHECK(f.loop->skill_time_s() == 0.0);
  CHECK(f.sink.status().skill_progress == 0.0);
  CHECK(f.loop->counters().controller_steps == 0);
  const std::int64_t seq_before = f.seq;
  f.request(encode_request(70, skill_command_t::ACTION_START));
  const double started_s = f.loop->skill_time_s();
  CHECK(started_s <= 0.01 * static_cast<double>(f.seq - seq_before) + 1e-9);
  f.run(100);
  CHECK(f.loop->mode() == DaemonMode::kRunningSkill);
  // The skill clock runs from the start request's state on: 100 periods later, 1 s on.
  CHECK(f.loop->skill_time_s() == Approx(started_s + 1.0).margin(1e-9));
}

TEST_CASE("skill requests: a stop is carried out while a load is under way, and a second load is busy",
          "[daemon][skill]") {
  SwitchFixture f;
  f.run(20);
  slow_load_released = false;
  f.request(encode_request(80, skill_command_t::ACTION_LOAD, "slow-task", "slow"), false);
  f.run(1);
  CHECK(f.sink.status().request_id == 80);
  CHECK(f.sink.status().request_result == controller_status_t::REQUEST_PENDING);
  f.request(encode_request(81, skill_command_t::ACTION_STOP), false);  // not kept waiting behind the load
  f.run(1);
  CHECK(f.sink.status().request_id == 81);
  CHECK(f.sink.status().request_result == controller_status_t::REQUEST_DONE);
  CHECK(f.loop->mode() == DaemonMode::kStopped);
  f.request(encode_request(82, skill_command_t::ACTION_LOAD, "", "planar-task"), false);
  f.run(1);
  CHECK(f.sink.status().request_result == controller_status_t::REQUEST_BUSY);
  slow_load_released = true;
  std::atomic<bool> loaded{false};
  std::thread finisher([&] {
    f.service->finish_loads();
    loaded.store(true);
  });
  for (int k = 0; k < 200000 && !loaded.load(); ++k) {
    f.period();
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  finisher.join();
  f.run(1);
  CHECK(f.sink.status().request_id == 80);
  CHECK(f.sink.status().request_result == controller_status_t::REQUEST_DONE);
  CHECK(f.sink.status().loaded_skills == 2);
  CHECK(f.sink.status().requests_refused == 1);  // the busy one
}
