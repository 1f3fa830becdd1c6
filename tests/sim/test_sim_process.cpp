// The simulator process's logic without sockets: command acceptance and
// rejection per cause, lock-step advance, the realtime damped hold on an
// injected clock, torque saturation, determinism and allocation-free steps.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>

#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/sim/arm_integrator.hpp"
#include "gpmpc/lcm/message_auth.hpp"
#include "gpmpc/sim/simulator.hpp"
#include "support/allocation_counter.hpp"

namespace {

using gpmpc::arm_command_t;
using gpmpc::arm_state_t;
using gpmpc::core::planar_joint_skill;
using gpmpc::core::planar_paper_world;
using gpmpc::sim::CommandVerdict;
using gpmpc::sim::SimMode;
using gpmpc::sim::Simulator;
using gpmpc::sim::SimulatorSettings;

constexpr std::int32_t kHoldFlag = arm_state_t::FLAG_DAMPED_HOLD;
constexpr std::int32_t kSaturatedFlag = arm_state_t::FLAG_TORQUE_SATURATED;
constexpr std::int32_t kLockStepFlag = arm_state_t::FLAG_LOCK_STEP;

// Keeps every published state (decoded) and the raw bytes, in storage
// reserved up front so that publishing inside an allocation guard is clean.
class RecordingPublisher final : public gpmpc::sim::StatePublisher {
 public:
  static constexpr int kMaxBytes = 512;
  static constexpr std::size_t kCapacity = 4096;

  RecordingPublisher() {
    states.reserve(kCapacity);
    bytes.reserve(kCapacity);
  }

  void publish_state(const std::uint8_t* data, int size) noexcept override {
    arm_state_t state;
    if (size > kMaxBytes || state.decode(data, 0, size) < 0 || states.size() == kCapacity) {
      ++failures;
      return;
    }
    states.push_back(state);
    std::array<std::uint8_t, kMaxBytes> copy{};
    std::memcpy(copy.data(), data, static_cast<std::size_t>(size));
    bytes.push_back(copy);
    sizes_match = sizes_match && (last_size < 0 || last_size == size);
    last_size = size;
  }

  const arm_state_t& last() const { return states.back(); }

  std::vector<arm_state_t> states;
  std::vector<std::array<std::uint8_t, kMaxBytes>> bytes;
  int last_size = -1;
  bool sizes_match = true;
  int failures = 0;
};

struct Payload {
  std::array<std::uint8_t, 512> data{};
  int size = 0;
};

// The simulator's arm session and the controller sessions of the tests.
constexpr std::int64_t kArmSession = 0x0a4d5e55;
constexpr std::int64_t kController = 0x0c0a;
constexpr std::int64_t kOtherController = 0x0c0b;

struct CommandSession {
  std::int64_t controller = kController;
  std::int64_t arm = kArmSession;  // the session the command answers
  std::int32_t flags = 0;
};

Payload encode_command(std::int64_t state_seq, std::array<double, 8> tau_nm = {}, int num_joints = 2,
                       const CommandSession& session = {}) {
  arm_command_t command{};
  command.session_id = session.controller;
  command.state_session_id = session.arm;
  command.flags = session.flags;
  command.utime = 1000;
  command.seq = state_seq + 7;
  command.state_seq = state_seq;
  command.state_utime = state_seq * 10000;
  command.num_joints = static_cast<std::int8_t>(num_joints);
  for (int i = 0; i < 8; ++i) command.tau[i] = tau_nm[i];
  command.mode = 2;
  Payload p;
  p.size = command.encode(p.data.data(), 0, static_cast<int>(p.data.size()));
  REQUIRE(p.size > 0);
  return p;
}

CommandVerdict send(Simulator& sim, const Payload& p, double now_s) {
  return sim.on_command(p.data.data(), p.size, now_s);
}

SimulatorSettings settings_for(SimMode mode) {
  SimulatorSettings s;
  s.mode = mode;
  s.session_id = kArmSession;
  return s;
}

gpmpc::core::SkillSpec wam4_spec() {
  gpmpc::core::SkillSpec spec;
  spec.model.kind = gpmpc::core::ArmKind::kWam4;
  spec.q0_rad = {0.0, 0.6, 0.0, 1.2};
  spec.qd0_radps = {0.0, 0.0, 0.0, 0.0};
  spec.torque_min_nm = {-25.0, -20.0, -15.0, -15.0};
  spec.torque_max_nm = {25.0, 20.0, 15.0, 15.0};
  return spec;
}

// The world of a skill's arm kind with the true default parameters: the
// paper's planar world, or the WAM's.
gpmpc::core::World world_for(const gpmpc::core::SkillSpec& spec) {
  gpmpc::core::World world;
  world.arm = spec.model.kind;
  return world;
}

// The injected clock of a realtime run: each substep ends kSubstep_s after
// the previous one.
constexpr double kSubstep_s = 0.001;
constexpr int kSubsteps = 10;  // per 10 ms period

struct RealtimeClock {
  double now_s = 0.0;

  bool substep(Simulator& sim) { return sim.realtime_substep(now_s += kSubstep_s); }
  // The substeps up to the next publication (a whole period from a
  // publication).
  void period(Simulator& sim) {
    for (int i = 0; i < kSubsteps; ++i)
      if (substep(sim)) return;
    FAIL("no state published after a period of substeps");
  }
};

gpmpc::core::JointVector<2> joint_vector(const std::array<double, 8>& tau) {
  return gpmpc::core::JointVector<2>(tau[0], tau[1]);
}

// The planar arm's integrator stepped by hand, started like the simulator.
gpmpc::sim::ArmIntegrator<gpmpc::core::PlanarTwoLinkArm> reference_arm(const gpmpc::core::SkillSpec& spec) {
  gpmpc::sim::IntegratorSettings<2> settings;
  settings.step_s = world_for(spec).sim_step_s;
  settings.control_period_s = spec.period_s;
  gpmpc::sim::ArmIntegrator<gpmpc::core::PlanarTwoLinkArm> arm(gpmpc::core::PlanarTwoLinkArm(world_for(spec).planar),
                                                               settings);
  const gpmpc::core::JointVector<2> qd0 = spec.qd0_radps.empty()
                                              ? gpmpc::core::JointVector<2>::Zero()
                                              : gpmpc::core::JointVector<2>(spec.qd0_radps[0], spec.qd0_radps[1]);
  arm.reset(gpmpc::core::JointVector<2>(spec.q0_rad[0], spec.q0_rad[1]), qd0);
  return arm;
}

double planar_kinetic_energy(const gpmpc::core::SkillSpec& spec, const arm_state_t& s) {
  const gpmpc::core::PlanarTwoLinkArm arm(world_for(spec).planar);
  return arm.kinetic_energy(gpmpc::core::JointVector<2>(s.q[0], s.q[1]), gpmpc::core::JointVector<2>(s.qd[0], s.qd[1]));
}

}  // namespace

TEST_CASE("The initial state is published as seq 0 at simulated time 0", "[sim]") {
  RecordingPublisher out;
  const auto spec = gpmpc::core::planar_joint_skill();
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kLockstep), out);
  CHECK(out.states.empty());
  sim.start(5.0);
  REQUIRE(out.states.size() == 1);
  const arm_state_t& s0 = out.last();
  CHECK(s0.seq == 0);
  CHECK(s0.utime == 0);
  CHECK(s0.num_joints == 2);
  CHECK(s0.q[0] == spec.q0_rad[0]);
  CHECK(s0.q[1] == spec.q0_rad[1]);
  CHECK(s0.qd[0] == 0.0);
  CHECK(s0.tau_measured[0] == 0.0);
  CHECK(s0.flags == kLockStepFlag);
  for (int i = 2; i < 8; ++i) CHECK(s0.q[i] == 0.0);
}

TEST_CASE("Commands are accepted or ignored by cause", "[sim]") {
  RecordingPublisher out;
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings_for(SimMode::kLockstep), out);
  sim.start(0.0);
  const auto& counters = sim.counters();
  double now = 0.001;

  // Each section sends one bad command and then checks that exactly its
  // cause was counted and that the state did not move.
  CommandVerdict expected = CommandVerdict::kAccepted;
  CommandVerdict got = CommandVerdict::kAccepted;

  SECTION("a payload that does not decode") {
    expected = CommandVerdict::kDecodeFailure;
    Payload garbage;
    garbage.size = 40;
    for (int i = 0; i < garbage.size; ++i) garbage.data[i] = static_cast<std::uint8_t>(i * 13);
    got = send(sim, garbage, now);
  }
  SECTION("a truncated command") {
    expected = CommandVerdict::kDecodeFailure;
    Payload p = encode_command(0);
    p.size -= 5;
    got = send(sim, p, now);
  }
  SECTION("a valid command with a trailing byte (an oversized buffer)") {
    expected = CommandVerdict::kDecodeFailure;
    Payload p = encode_command(0);
    p.data[static_cast<std::size_t>(p.size)] = 0;
    p.size += 1;
    got = send(sim, p, now);
  }
  SECTION("a state message on the command channel (other fingerprint)") {
    expected = CommandVerdict::kDecodeFailure;
    Payload p;
    p.size = out.last_size;
    std::memcpy(p.data.data(), out.bytes.back().data(), static_cast<std::size_t>(p.size));
    got = send(sim, p, now);
  }
  SECTION("the WAM's joint count on the planar arm") {
    expected = CommandVerdict::kWrongJointCount;
    got = send(sim, encode_command(0, {}, 4), now);
  }
  SECTION("no joints") {
    expected = CommandVerdict::kWrongJointCount;
    got = send(sim, encode_command(0, {}, 0), now);
  }
  SECTION("a NaN torque") {
    expected = CommandVerdict::kNonFiniteTorque;
    got = send(sim, encode_command(0, {1.0, std::numeric_limits<double>::quiet_NaN()}), now);
  }
  SECTION("an infinite torque") {
    expected = CommandVerdict::kNonFiniteTorque;
    got = send(sim, encode_command(0, {-std::numeric_limits<double>::infinity(), 0.0}), now);
  }
  SECTION("a state never published") {
    expected = CommandVerdict::kStale;
    got = send(sim, encode_command(1), now);
  }
  SECTION("no state answered yet (-1)") {
    expected = CommandVerdict::kStale;
    got = send(sim, encode_command(-1), now);
  }

  CAPTURE(gpmpc::sim::to_string(expected), gpmpc::sim::to_string(got));
  CHECK(got == expected);
  CHECK(counters.ignored(expected) == 1);
  CHECK(counters.ignored_total() == 1);
  CHECK(counters.commands_accepted == 0);
  CHECK_FALSE(sim.command_pending());
  CHECK_FALSE(sim.lockstep_step(now));
  CHECK(out.states.size() == 1);
}

TEST_CASE("Torque beyond num_joints is not looked at", "[sim]") {
  RecordingPublisher out;
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings_for(SimMode::kLockstep), out);
  sim.start(0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(send(sim, encode_command(0, {0.5, 0.5, nan, nan}), 0.0) == CommandVerdict::kAccepted);
}

TEST_CASE("Replayed, duplicate and stale commands are ignored", "[sim]") {
  RecordingPublisher out;
  SimulatorSettings settings = settings_for(SimMode::kRealtime);
  settings.recent_states = 3;
  settings.command_timeout_s = 1.0;  // no hold here: it would make older answers stale
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings, out);
  RealtimeClock clock;
  sim.start(clock.now_s);
  const double now = clock.now_s;

  // Five states published without answers (the daemon fell behind): seqs 0..5.
  REQUIRE(send(sim, encode_command(0), now) == CommandVerdict::kAccepted);
  for (int k = 0; k < 5; ++k) clock.period(sim);
  REQUIRE(sim.seq() == 5);
  const auto& c = sim.counters();

  SECTION("the same command twice") {
    CHECK(send(sim, encode_command(4), now) == CommandVerdict::kAccepted);
    CHECK(send(sim, encode_command(4), now) == CommandVerdict::kDuplicate);
    CHECK(c.ignored(CommandVerdict::kDuplicate) == 1);
  }
  SECTION("an older state after a newer one") {
    CHECK(send(sim, encode_command(5), now) == CommandVerdict::kAccepted);
    CHECK(send(sim, encode_command(4), now) == CommandVerdict::kDuplicate);
    CHECK(send(sim, encode_command(3), now) == CommandVerdict::kDuplicate);
    CHECK(c.ignored(CommandVerdict::kDuplicate) == 2);
  }
  SECTION("a replay of the very first command") {
    CHECK(send(sim, encode_command(0), now) == CommandVerdict::kDuplicate);
  }
  SECTION("the last K states are answerable, older ones are stale") {
    CHECK(send(sim, encode_command(2), now) == CommandVerdict::kStale);  // 5 - 3 + 1 = 3 is the oldest
    CHECK(send(sim, encode_command(3), now) == CommandVerdict::kAccepted);
    CHECK(send(sim, encode_command(6), now) == CommandVerdict::kStale);  // not yet published
    CHECK(send(sim, encode_command(5), now) == CommandVerdict::kAccepted);
    CHECK(c.ignored(CommandVerdict::kStale) == 2);
  }
  CHECK(c.ignored(CommandVerdict::kDecodeFailure) == 0);
  CHECK(c.ignored(CommandVerdict::kWrongJointCount) == 0);
  CHECK(c.ignored(CommandVerdict::kNonFiniteTorque) == 0);
}

TEST_CASE("K = 1 accepts only answers to the newest state", "[sim]") {
  RecordingPublisher out;
  SimulatorSettings settings = settings_for(SimMode::kRealtime);
  settings.recent_states = 1;
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings, out);
  RealtimeClock clock;
  sim.start(clock.now_s);
  clock.period(sim);
  clock.period(sim);
  CHECK(send(sim, encode_command(1), clock.now_s) == CommandVerdict::kStale);
  CHECK(send(sim, encode_command(2), clock.now_s) == CommandVerdict::kAccepted);
}

TEST_CASE("Lockstep advances exactly one control period per accepted command", "[sim]") {
  RecordingPublisher out;
  const auto spec = gpmpc::core::planar_joint_skill();
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kLockstep), out);
  sim.start(0.0);

  // The reference: the same integrator stepped by hand with the same torques.
  gpmpc::sim::IntegratorSettings<2> reference_settings;
  reference_settings.step_s = world_for(spec).sim_step_s;
  reference_settings.control_period_s = spec.period_s;
  gpmpc::sim::ArmIntegrator<gpmpc::core::PlanarTwoLinkArm> reference(
      gpmpc::core::PlanarTwoLinkArm(world_for(spec).planar), reference_settings);
  reference.reset(gpmpc::core::JointVector<2>(spec.q0_rad[0], spec.q0_rad[1]), gpmpc::core::JointVector<2>::Zero());

  CHECK_FALSE(sim.lockstep_step(0.0));  // no command: nothing
  sim.republish();
  REQUIRE(out.states.size() == 2);
  CHECK(std::memcmp(out.bytes[0].data(), out.bytes[1].data(), 512) == 0);
  CHECK(sim.counters().states_published == 1);
  CHECK(sim.counters().states_republished == 1);

  for (int k = 0; k < 25; ++k) {
    const std::array<double, 8> tau = {3.0 * std::sin(0.3 * k), -2.0 + 0.1 * k};
    CHECK(send(sim, encode_command(k - 1), 0.0) != CommandVerdict::kAccepted);  // already answered
    CHECK_FALSE(sim.lockstep_step(0.0));
    REQUIRE(send(sim, encode_command(k, tau), 0.0) == CommandVerdict::kAccepted);
    CHECK(sim.command_pending());
    CHECK(send(sim, encode_command(k, tau), 0.0) == CommandVerdict::kDuplicate);
    REQUIRE(sim.lockstep_step(0.0));
    CHECK(sim.last_accepted_state_seq() == k);
    CHECK_FALSE(sim.lockstep_step(0.0));  // one period per command, not more
    reference.step(gpmpc::core::JointVector<2>(tau[0], tau[1]));

    const arm_state_t& s = out.last();
    CHECK(s.seq == k + 1);
    CHECK(s.utime == (k + 1) * 10000);
    CHECK(s.flags == kLockStepFlag);
    CHECK(s.q[0] == reference.q()(0));
    CHECK(s.q[1] == reference.q()(1));
    CHECK(s.qd[0] == reference.qd()(0));
    CHECK(s.qd[1] == reference.qd()(1));
    CHECK(s.tau_measured[0] == tau[0]);
    CHECK(s.tau_measured[1] == tau[1]);
  }
  CHECK(sim.counters().states_published == 26);
  CHECK(sim.counters().commands_accepted == 25);
  CHECK(sim.counters().hold_substeps == 0);
  CHECK(sim.time_s() == Approx(0.25));
  // Every command acted from the first substep after its state.
  CHECK(sim.command_delay_substeps().total == 25);
  CHECK(sim.command_delay_substeps().counts[0] == 25);
  CHECK(sim.command_delay_substeps().max == 0);
  // Lockstep ignores realtime substeps altogether.
  CHECK_FALSE(sim.realtime_substep(100.0));
  CHECK(sim.seq() == 25);
}

TEST_CASE("Realtime holds after the command timeout and releases on fresh commands", "[sim]") {
  RecordingPublisher out;
  auto spec = gpmpc::core::planar_joint_skill();
  spec.qd0_radps = {1.5, -2.0};  // moving: the hold must brake it
  SimulatorSettings settings = settings_for(SimMode::kRealtime);
  settings.command_timeout_s = 0.05;
  settings.hold_damping_nms = 2.0;
  Simulator sim(world_for(spec), spec, settings, out);
  const auto& c = sim.counters();
  RealtimeClock clock{100.0};
  sim.start(clock.now_s);
  CHECK(sim.holding());  // no command yet
  CHECK(c.hold_engagements == 1);

  // Commands answering every state (the first releases the start's hold),
  // each arriving 0.2 ms after its state: no hold from the second substep on.
  double last_accept = 0.0;
  for (int k = 0; k < 5; ++k) {
    last_accept = clock.now_s + 0.0002;
    REQUIRE(send(sim, encode_command(sim.seq(), {1.0, 1.0}), last_accept) == CommandVerdict::kAccepted);
    clock.period(sim);
    CHECK((out.last().flags & kHoldFlag) == 0);
    CHECK(out.last().tau_measured[0] == 1.0);
  }
  CHECK(c.hold_engagements == 1);
  const std::int64_t hold_substeps_at_start = c.hold_substeps;
  CHECK(hold_substeps_at_start == 1);  // the first substep, fixed before any command

  // The commands stop: the hold engages at the first substep start more
  // than the timeout after the last acceptance, not before.
  while (!sim.holding()) {
    REQUIRE(clock.now_s - last_accept < 0.1);
    const bool published = clock.substep(sim);
    if (published) CHECK(out.last().tau_measured[0] == 1.0);  // the command still held
  }
  CHECK(clock.now_s - last_accept > 0.05);
  CHECK(clock.now_s - kSubstep_s - last_accept <= 0.05);
  CHECK(c.hold_engagements == 2);
  CHECK(c.max_hold_delay_s == Approx(clock.now_s - last_accept));
  CHECK(c.max_hold_delay_s <= settings.command_timeout_s + kSubstep_s);
  // The state published next is the first of the hold; a late answer to
  // the one before it (still among the last K) does not release it.
  const std::int64_t before_hold_seq = sim.seq();
  const std::int64_t hold_substeps_at_engagement = c.hold_substeps;
  int held_substeps = 1;
  while (!clock.substep(sim)) ++held_substeps;
  CHECK((out.last().flags & kHoldFlag) != 0);
  CHECK(send(sim, encode_command(before_hold_seq), clock.now_s) == CommandVerdict::kStale);
  CHECK(c.ignored(CommandVerdict::kStale) == 1);

  // The hold brakes the arm: kinetic energy falls every period.
  double energy = planar_kinetic_energy(spec, out.last());
  for (int k = 0; k < 20; ++k) {
    clock.period(sim);
    CHECK((out.last().flags & kHoldFlag) != 0);
    const double e = planar_kinetic_energy(spec, out.last());
    CHECK(e < energy);
    energy = e;
  }
  held_substeps += 20 * kSubsteps;
  CHECK(c.hold_substeps - hold_substeps_at_engagement == held_substeps);
  CHECK(sim.hold_time_s() == Approx(kSubstep_s * static_cast<double>(c.hold_substeps)));

  // An answer to a state of the hold, arriving 3.5 ms into the period,
  // releases it from the next substep start on: four substeps of hold (the
  // three before it, the one during which it arrived), six of the command.
  for (int i = 0; i < 3; ++i) clock.substep(sim);
  REQUIRE(send(sim, encode_command(sim.seq(), {0.25, -0.5}), clock.now_s + 0.0005) == CommandVerdict::kAccepted);
  const std::int64_t hold_substeps_before = c.hold_substeps;
  clock.period(sim);
  CHECK(c.hold_substeps - hold_substeps_before == 1);
  CHECK((out.last().flags & kHoldFlag) == 0);
  CHECK_FALSE(sim.holding());
  CHECK(out.last().tau_measured[0] == 0.25);
  CHECK(out.last().tau_measured[1] == -0.5);
  CHECK(sim.last_applied_command().delay_substeps == 4);
  CHECK(c.hold_engagements == 2);
}

TEST_CASE("A realtime command acts from the substep after the one it arrives in", "[sim]") {
  RecordingPublisher out;
  const auto spec = gpmpc::core::planar_joint_skill();
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kRealtime), out);
  REQUIRE(sim.substeps_per_period() == kSubsteps);
  REQUIRE(sim.substep_s() == kSubstep_s);
  auto reference = reference_arm(spec);
  const int arrival_substep = GENERATE(0, 1, 4, 8, 9);
  CAPTURE(arrival_substep);
  const std::array<double, 8> first = {2.0, -1.0};
  const std::array<double, 8> second = {-3.0, 1.5};

  RealtimeClock clock;
  sim.start(clock.now_s);
  // State 0 is answered 0.3 ms after it: its first substep holds (from
  // rest, with the true gravity), the command acts from the second.
  REQUIRE(send(sim, encode_command(0, first), clock.now_s + 0.0003) == CommandVerdict::kAccepted);
  clock.period(sim);
  const gpmpc::core::PlanarTwoLinkArm truth(world_for(spec).planar);
  reference.integrate(truth.gravity_torques(reference.q()), 1);  // at rest: no damping term
  reference.integrate(joint_vector(first), kSubsteps - 1);
  const double published_s = clock.now_s;

  // State 1 is answered during substep arrival_substep of the next period.
  for (int i = 0; i < arrival_substep; ++i) CHECK_FALSE(clock.substep(sim));
  const double arrival_s = clock.now_s + 0.0004;
  REQUIRE(send(sim, encode_command(1, second), arrival_s) == CommandVerdict::kAccepted);
  for (int i = arrival_substep; i < kSubsteps; ++i) CHECK(clock.substep(sim) == (i == kSubsteps - 1));
  reference.integrate(joint_vector(first), arrival_substep + 1);
  reference.integrate(joint_vector(second), kSubsteps - arrival_substep - 1);

  const arm_state_t& s = out.last();
  CHECK(s.seq == 2);
  CHECK(s.q[0] == reference.q()(0));
  CHECK(s.q[1] == reference.q()(1));
  CHECK(s.qd[0] == reference.qd()(0));
  CHECK(s.qd[1] == reference.qd()(1));
  // tau_measured: the torque of the period's last substep.
  const std::array<double, 8>& last = arrival_substep == kSubsteps - 1 ? first : second;
  CHECK(s.tau_measured[0] == last[0]);
  CHECK(s.tau_measured[1] == last[1]);

  // Delays: 1 substep for the first command, arrival_substep + 1 for the
  // second (1 ms substeps: ceil(latency / 1 ms)); latencies on the injected clock.
  const auto& delays = sim.command_delay_substeps();
  CHECK(delays.total == 2);  // for the last arrival substep: about to act, from the next period's first
  CHECK(delays.counts[1] == (arrival_substep == 0 ? 2 : 1));
  CHECK(delays.counts[static_cast<std::size_t>(arrival_substep + 1)] >= 1);
  CHECK(delays.max == arrival_substep + 1);
  CHECK(sim.last_applied_command().state_seq == 1);
  CHECK(sim.last_applied_command().delay_substeps == std::ceil((arrival_s - published_s) / kSubstep_s));
  const auto& latency = sim.command_latency();
  CHECK(latency.count() == 2);
  CHECK(latency.max_us() == Approx(1e6 * (arrival_s - published_s)));
  CHECK(sim.counters().late_commands == 0);
}

TEST_CASE("Realtime counts a command that misses its release point as late", "[sim]") {
  RecordingPublisher out;
  const auto spec = gpmpc::core::planar_joint_skill();
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kRealtime), out);
  const auto& c = sim.counters();
  RealtimeClock clock;
  sim.start(clock.now_s);
  // Answers within their period: on time.
  for (int k = 0; k < 3; ++k) {
    REQUIRE(send(sim, encode_command(sim.seq(), {0.5, 0.5}), clock.now_s + 0.0003) == CommandVerdict::kAccepted);
    clock.period(sim);
  }
  CHECK(c.late_commands == 0);
  // The answer to seq s arrives after state s + 1 was published: accepted
  // (still recent), counted late, and acting from the second substep after
  // s + 1: 11 substeps after its own state.
  const std::int64_t answered = sim.seq();
  clock.period(sim);
  REQUIRE(send(sim, encode_command(answered, {-0.75, 0.25}), clock.now_s + 0.0003) == CommandVerdict::kAccepted);
  CHECK(c.late_commands == 1);
  CHECK(out.last().tau_measured[0] == 0.5);
  clock.period(sim);
  CHECK(out.last().tau_measured[0] == -0.75);
  CHECK(sim.last_applied_command().state_seq == answered);
  CHECK(sim.last_applied_command().delay_substeps == kSubsteps + 1);
  CHECK(sim.command_delay_substeps().max == kSubsteps + 1);
  // Back on time: the count stays.
  REQUIRE(send(sim, encode_command(sim.seq(), {0.5, 0.5}), clock.now_s + 0.0003) == CommandVerdict::kAccepted);
  CHECK(c.late_commands == 1);
  CHECK(c.commands_accepted == 5);
}

TEST_CASE("Realtime starts in the hold until a command arrives", "[sim]") {
  RecordingPublisher out;
  const auto spec = gpmpc::core::planar_joint_skill();
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kRealtime), out);
  RealtimeClock clock;
  sim.start(clock.now_s);
  for (int k = 1; k <= 30; ++k) clock.period(sim);
  CHECK(sim.counters().hold_engagements == 1);
  CHECK(sim.counters().hold_substeps == 300);
  CHECK(sim.hold_time_s() == Approx(0.3));
  CHECK(sim.command_delay_substeps().total == 0);
  CHECK(sim.command_delay_substeps().percentile(50.0) == -1);
  // From rest, the hold with the true gravity keeps the arm exactly still.
  const arm_state_t& s = out.last();
  CHECK((s.flags & kHoldFlag) != 0);
  CHECK(s.q[0] == Approx(spec.q0_rad[0]).margin(1e-12));
  CHECK(s.q[1] == Approx(spec.q0_rad[1]).margin(1e-12));
  CHECK(std::abs(s.qd[0]) < 1e-10);
  const gpmpc::core::PlanarTwoLinkArm truth(world_for(spec).planar);
  const auto g = truth.gravity_torques(gpmpc::core::JointVector<2>(s.q[0], s.q[1]));
  CHECK(s.tau_measured[0] == Approx(g(0)).margin(1e-9));
  CHECK(s.tau_measured[1] == Approx(g(1)).margin(1e-9));
}

TEST_CASE("Torque is saturated at the configured limits and flagged", "[sim]") {
  RecordingPublisher out;
  auto spec = gpmpc::core::planar_joint_skill();
  spec.torque_min_nm = {-10.0, -3.0};
  spec.torque_max_nm = {20.0, 3.0};
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kLockstep), out);
  sim.start(0.0);

  REQUIRE(send(sim, encode_command(0, {35.0, -2.0}), 0.0) == CommandVerdict::kAccepted);
  REQUIRE(sim.lockstep_step(0.0));
  CHECK(out.last().tau_measured[0] == 20.0);
  CHECK(out.last().tau_measured[1] == -2.0);
  CHECK(out.last().flags == (kLockStepFlag | kSaturatedFlag));

  REQUIRE(send(sim, encode_command(1, {-35.0, 7.0}), 0.0) == CommandVerdict::kAccepted);
  REQUIRE(sim.lockstep_step(0.0));
  CHECK(out.last().tau_measured[0] == -10.0);
  CHECK(out.last().tau_measured[1] == 3.0);
  CHECK((out.last().flags & kSaturatedFlag) != 0);

  REQUIRE(send(sim, encode_command(2, {20.0, -3.0}), 0.0) == CommandVerdict::kAccepted);
  REQUIRE(sim.lockstep_step(0.0));
  CHECK(out.last().flags == kLockStepFlag);  // at the limit is not beyond it
  CHECK(sim.counters().saturated_periods == 2);
}

TEST_CASE("Realtime flags a period as saturated when any of its substeps was clipped", "[sim]") {
  RecordingPublisher out;
  auto spec = gpmpc::core::planar_joint_skill();
  spec.torque_min_nm = {-10.0, -10.0};
  spec.torque_max_nm = {10.0, 10.0};
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kRealtime), out);
  RealtimeClock clock;
  sim.start(clock.now_s);
  REQUIRE(send(sim, encode_command(0, {30.0, 0.0}), clock.now_s) == CommandVerdict::kAccepted);
  clock.period(sim);
  CHECK((out.last().flags & kSaturatedFlag) != 0);
  CHECK(out.last().tau_measured[0] == 10.0);
  // Within the limits from the sixth substep on: the period is still flagged,
  // tau_measured is the last substep's.
  for (int i = 0; i < 4; ++i) clock.substep(sim);
  REQUIRE(send(sim, encode_command(1, {5.0, 0.0}), clock.now_s) == CommandVerdict::kAccepted);
  clock.period(sim);
  CHECK((out.last().flags & kSaturatedFlag) != 0);
  CHECK(out.last().tau_measured[0] == 5.0);
  clock.period(sim);
  CHECK((out.last().flags & kSaturatedFlag) == 0);
  CHECK(sim.counters().saturated_periods == 2);
}

TEST_CASE("The hold torque is saturated too", "[sim]") {
  RecordingPublisher out;
  auto spec = gpmpc::core::planar_joint_skill();
  spec.q0_rad = {0.0, 0.0};  // arm horizontal: the largest gravity load
  spec.torque_min_nm = {-1.0, -1.0};
  spec.torque_max_nm = {1.0, 1.0};
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kRealtime), out);
  RealtimeClock clock;
  sim.start(clock.now_s);
  clock.period(sim);
  const arm_state_t& s = out.last();
  CHECK(s.flags == (kHoldFlag | kSaturatedFlag));
  CHECK(std::abs(s.tau_measured[0]) == 1.0);
  CHECK(std::abs(s.tau_measured[1]) == 1.0);
  CHECK(s.q[0] < 0.0);  // too weak to hold: it sags
}

namespace {

// One lock-step run answered by a deterministic PD responder, with the
// injected clock at clock_offset_s + clock_scale * (0.001 s per step);
// returns the encoded states.
std::vector<std::array<std::uint8_t, 512>> lockstep_run(int steps, double clock_offset_s, double clock_scale) {
  RecordingPublisher out;
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings_for(SimMode::kLockstep), out);
  const auto clock = [&](double t_s) { return clock_offset_s + clock_scale * t_s; };
  sim.start(clock(0.0));
  for (int k = 0; k < steps; ++k) {
    const arm_state_t& s = out.last();
    std::array<double, 8> tau{};
    for (int i = 0; i < 2; ++i) tau[i] = 30.0 * (0.4 * (i + 1) - s.q[i]) - 4.0 * s.qd[i];
    if (k % 7 == 3) sim.republish();  // re-sends change nothing
    REQUIRE(send(sim, encode_command(s.seq, tau), clock(0.001 * k)) == CommandVerdict::kAccepted);
    REQUIRE(sim.lockstep_step(clock(0.001 * k + 0.0005)));
  }
  REQUIRE(out.failures == 0);
  REQUIRE(out.sizes_match);
  return out.bytes;
}

}  // namespace

TEST_CASE("A lockstep run repeated gives bit-identical states", "[sim]") {
  // The second run sees other (slower, later) clock readings: what is
  // integrated must not depend on them.
  const auto first = lockstep_run(300, 0.0, 1.0);
  const auto second = lockstep_run(300, 1234.5, 7.0);
  REQUIRE(first.size() == second.size());
  REQUIRE(first.size() > 300);
  for (std::size_t k = 0; k < first.size(); ++k) {
    CAPTURE(k);
    REQUIRE(std::memcmp(first[k].data(), second[k].data(), first[k].size()) == 0);
  }
  // And the arm moved: the comparison is not between identical rest states.
  CHECK(std::memcmp(first[1].data(), first.back().data(), first[1].size()) != 0);
}

TEST_CASE("The step path allocates nothing", "[sim][alloc]") {
  RecordingPublisher out;

  SECTION("lockstep: decode, check, integrate, encode, publish") {
    Simulator sim(planar_paper_world(), planar_joint_skill(), settings_for(SimMode::kLockstep), out);
    sim.start(0.0);
    const Payload accepted = encode_command(0, {1.0, -1.0});
    const Payload duplicate = encode_command(0, {1.0, -1.0});
    Payload garbage;
    garbage.size = 17;
    gpmpc::test::NoAllocationGuard guard;
    const CommandVerdict v1 = send(sim, accepted, 0.0);
    const bool stepped = sim.lockstep_step(0.0);
    const CommandVerdict v2 = send(sim, duplicate, 0.0);
    const CommandVerdict v3 = send(sim, garbage, 0.0);
    sim.republish();
    const auto n = guard.stop();
    REQUIRE(n == 0);
    CHECK(v1 == CommandVerdict::kAccepted);
    CHECK(stepped);
    CHECK(v2 == CommandVerdict::kDuplicate);
    CHECK(v3 == CommandVerdict::kDecodeFailure);
  }
  SECTION("realtime substeps: the start's hold, a command mid-period, publication, the timeout's hold") {
    Simulator sim(world_for(wam4_spec()), wam4_spec(), settings_for(SimMode::kRealtime), out);
    sim.start(0.0);
    const Payload command = encode_command(0, {1.0, 2.0, 0.5, 0.1}, 4);
    const Payload next = encode_command(1, {1.5, 2.0, 0.5, 0.1}, 4);
    int published = 0;
    gpmpc::test::NoAllocationGuard guard;
    for (int i = 1; i <= 3; ++i) published += sim.realtime_substep(0.001 * i) ? 1 : 0;
    const CommandVerdict v1 = send(sim, command, 0.0035);
    for (int i = 4; i <= 14; ++i) published += sim.realtime_substep(0.001 * i) ? 1 : 0;
    const CommandVerdict v2 = send(sim, next, 0.0145);
    for (int i = 15; i <= 20; ++i) published += sim.realtime_substep(0.001 * i) ? 1 : 0;
    for (int i = 1; i <= 10; ++i) published += sim.realtime_substep(0.2 + 0.001 * i) ? 1 : 0;  // timed out: hold
    const auto n = guard.stop();
    REQUIRE(n == 0);
    CHECK(v1 == CommandVerdict::kAccepted);
    CHECK(v2 == CommandVerdict::kAccepted);
    CHECK(published == 3);
    CHECK(sim.holding());
    CHECK(sim.command_delay_substeps().total == 2);
    CHECK(sim.command_latency().count() == 2);
  }
  CHECK(out.failures == 0);
}

TEST_CASE("The WAM is simulated with four joints", "[sim]") {
  RecordingPublisher out;
  const auto spec = wam4_spec();
  Simulator sim(world_for(spec), spec, settings_for(SimMode::kLockstep), out);
  CHECK(sim.num_joints() == 4);
  sim.start(0.0);
  CHECK(out.last().num_joints == 4);
  CHECK(send(sim, encode_command(0, {}, 2), 0.0) == CommandVerdict::kWrongJointCount);

  // Commanding the true gravity torque keeps it at rest.
  const gpmpc::core::SerialArm<4> truth(gpmpc::core::wam4_parameters(world_for(spec).wam4));
  gpmpc::core::JointVector<4> q0;
  for (int i = 0; i < 4; ++i) q0(i) = spec.q0_rad[i];
  const auto g = truth.gravity_torques(q0);
  REQUIRE(send(sim, encode_command(0, {g(0), g(1), g(2), g(3)}, 4), 0.0) == CommandVerdict::kAccepted);
  REQUIRE(sim.lockstep_step(0.0));
  for (int i = 0; i < 4; ++i) {
    CHECK(out.last().q[i] == Approx(spec.q0_rad[i]).margin(1e-9));
    CHECK(out.last().tau_measured[i] == g(i));
  }
  // Zero torque: it falls.
  REQUIRE(send(sim, encode_command(1, {}, 4), 0.0) == CommandVerdict::kAccepted);
  REQUIRE(sim.lockstep_step(0.0));
  CHECK(std::abs(out.last().qd[1]) > 1e-3);
}

TEST_CASE("Unusable simulator settings are refused at construction", "[sim]") {
  RecordingPublisher out;
  auto spec = gpmpc::core::planar_joint_skill();
  auto world = world_for(spec);
  SimulatorSettings settings;
  SECTION("a period that is not a whole number of integration steps") { settings.control_period_s = 0.0105; }
  SECTION("a period that is not a whole number of microseconds") {
    settings.control_period_s = 0.0100004;
    world.sim_step_s = 0.0100004;
  }
  SECTION("K = 0") { settings.recent_states = 0; }
  SECTION("a non-positive timeout") { settings.command_timeout_s = 0.0; }
  SECTION("negative hold damping") { settings.hold_damping_nms = -1.0; }
  SECTION("torque limits of the wrong size") { spec.torque_max_nm = {1.0, 2.0, 3.0}; }
  SECTION("torque limits out of order") { spec.torque_min_nm = {0.0, 50.0}; }
  SECTION("a start state of the wrong size") { spec.q0_rad = {0.0}; }
  SECTION("a non-finite start state") { spec.qd0_radps = {0.0, std::nan("")}; }
  SECTION("a non-positive integrator step") { world.sim_step_s = 0.0; }
  SECTION("friction of the wrong size") { world.viscous_friction_nms = {0.1}; }
  SECTION("negative friction") { world.viscous_friction_nms = {0.1, -0.1}; }
  SECTION("a skill made for another arm") { world.arm = gpmpc::core::ArmKind::kWam4; }
  CHECK_THROWS_AS(Simulator(world, spec, settings, out), gpmpc::core::SetupError);
}

namespace {

gpmpc::protocol::MessageKey test_key(std::uint8_t fill) {
  gpmpc::protocol::MessageKey key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<std::uint8_t>(fill + i);
  return key;
}

Payload signed_with(Payload p, const gpmpc::protocol::MessageAuthenticator& auth) {
  auth.sign(p.data.data(), p.size);
  return p;
}

}  // namespace

TEST_CASE("Lease: one controller session at a time, lapsing after lease_timeout_s or on release", "[sim][security]") {
  RecordingPublisher out;
  SimulatorSettings settings = settings_for(SimMode::kLockstep);
  settings.lease_timeout_s = 0.5;
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings, out);
  sim.start(0.0);
  const auto& c = sim.counters();
  CHECK(out.last().session_id == kArmSession);
  CHECK(out.last().lease_session_id == 0);  // free at start

  const CommandSession other{kOtherController};
  REQUIRE(send(sim, encode_command(0), 0.00) == CommandVerdict::kAccepted);
  CHECK(c.lease_grants == 1);
  CHECK(send(sim, encode_command(0, {}, 2, other), 0.001) == CommandVerdict::kNoLease);
  REQUIRE(sim.lockstep_step(0.002));
  CHECK(out.last().lease_session_id == kController);  // every state names the holder

  // The other controller is refused while the holder keeps commanding...
  for (int k = 1; k <= 5; ++k) {
    const double now = 0.1 * k;
    CHECK(send(sim, encode_command(k, {}, 2, other), now) == CommandVerdict::kNoLease);
    REQUIRE(send(sim, encode_command(k), now) == CommandVerdict::kAccepted);
    REQUIRE(sim.lockstep_step(now));
  }
  CHECK(c.ignored(CommandVerdict::kNoLease) == 6);
  // ... and gets the arm once the holder has been silent for longer than the timeout.
  CHECK(send(sim, encode_command(6, {}, 2, other), 0.5 + 0.49) == CommandVerdict::kNoLease);
  CHECK(sim.lease_holder(0.5 + 0.49) == kController);
  CHECK(sim.lease_holder(0.5 + 0.51) == 0);
  REQUIRE(send(sim, encode_command(6, {}, 2, other), 0.5 + 0.51) == CommandVerdict::kAccepted);
  CHECK(c.lease_expiries == 1);
  CHECK(c.lease_grants == 2);
  REQUIRE(sim.lockstep_step(1.02));
  CHECK(out.last().lease_session_id == kOtherController);
  CHECK(send(sim, encode_command(7), 1.03) == CommandVerdict::kNoLease);

  SECTION("a release frees the lease at once and is not applied") {
    const std::int64_t states = c.states_published;
    CommandSession release = other;
    release.flags = arm_command_t::FLAG_RELEASE_LEASE;
    CHECK(send(sim, encode_command(7, {30.0, 30.0}, 2, release), 1.04) == CommandVerdict::kLeaseReleased);
    CHECK(c.lease_releases == 1);
    CHECK(sim.lease_holder(1.04) == 0);
    CHECK_FALSE(sim.command_pending());
    CHECK_FALSE(sim.lockstep_step(1.05));
    CHECK(c.states_published == states);
    CHECK(send(sim, encode_command(7), 1.06) == CommandVerdict::kAccepted);  // the first controller again
  }
  SECTION("a release from a session that does not hold the lease changes nothing") {
    CommandSession release{kController};
    release.flags = arm_command_t::FLAG_RELEASE_LEASE;
    CHECK(send(sim, encode_command(7, {}, 2, release), 1.04) == CommandVerdict::kNoLease);
    CHECK(sim.lease_holder(1.04) == kOtherController);
  }
  SECTION("a command without a session cannot hold the lease") {
    CHECK(send(sim, encode_command(7, {}, 2, CommandSession{0}), 2.0) == CommandVerdict::kNoLease);
  }
}

TEST_CASE("A command answering another arm session is ignored (an old recording played back)", "[sim][security]") {
  RecordingPublisher out;
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings_for(SimMode::kLockstep), out);
  sim.start(0.0);
  CommandSession old_run;
  old_run.arm = kArmSession + 1;
  CHECK(send(sim, encode_command(0, {}, 2, old_run), 0.0) == CommandVerdict::kOtherArmSession);
  CHECK(sim.counters().ignored(CommandVerdict::kOtherArmSession) == 1);
  CHECK(sim.counters().lease_grants == 0);
  CHECK(send(sim, encode_command(0), 0.0) == CommandVerdict::kAccepted);
}

TEST_CASE("With a bus key, only commands with the right MAC count, and states are signed", "[sim][security]") {
  const gpmpc::protocol::MessageAuthenticator key(test_key(1)), other_key(test_key(2));
  RecordingPublisher out;
  SimulatorSettings settings = settings_for(SimMode::kLockstep);
  settings.authenticator = key;
  Simulator sim(planar_paper_world(), planar_joint_skill(), settings, out);
  sim.start(0.0);
  REQUIRE(key.verify(out.bytes.back().data(), out.last_size));
  CHECK_FALSE(other_key.verify(out.bytes.back().data(), out.last_size));
  const auto& c = sim.counters();

  const Payload good = encode_command(0, {1.0, 2.0});
  CHECK(send(sim, good, 0.0) == CommandVerdict::kUnauthenticated);                          // unsigned
  CHECK(send(sim, signed_with(good, other_key), 0.0) == CommandVerdict::kUnauthenticated);  // another key
  Payload flipped = signed_with(good, key);
  for (int i = 0; i < flipped.size; i += 7) {
    Payload p = flipped;
    p.data[static_cast<std::size_t>(i)] ^= 0x01;  // any byte, MAC or content
    CHECK(send(sim, p, 0.0) == CommandVerdict::kUnauthenticated);
  }
  Payload longer = flipped;
  ++longer.size;
  CHECK(send(sim, longer, 0.0) == CommandVerdict::kUnauthenticated);
  Payload garbage;
  garbage.size = 161;
  CHECK(send(sim, garbage, 0.0) == CommandVerdict::kUnauthenticated);
  CHECK(c.commands_accepted == 0);
  CHECK(c.lease_grants == 0);

  REQUIRE(send(sim, signed_with(good, key), 0.0) == CommandVerdict::kAccepted);
  REQUIRE(sim.lockstep_step(0.0));
  CHECK(key.verify(out.bytes.back().data(), out.last_size));
  CHECK(c.ignored(CommandVerdict::kUnauthenticated) == c.ignored_total());
}
