// The simulator process's logic, without sockets or clocks: the true arm
// (SimulatedArm), the ARM_COMMAND acceptance rules, the damped hold and the
// ARM_STATE encoding. gpmpc-sim (sim/main.cpp) feeds it received payloads
// and the monotonic time; tests inject both and a publisher.
//
// Protocol (sim/README.md):
//   - ARM_STATE: utime = simulated time since start, µs (both modes); seq
//     from 0, +1 per newly integrated state; q, qd; tau_measured = the torque
//     of the period's last integration substep (after saturation); flags
//     DAMPED_HOLD, TORQUE_SATURATED (any substep of the period clipped),
//     LOCK_STEP.
//   - ARM_COMMAND is accepted only if its MAC is right (with a bus key), it
//     decodes, num_joints matches, the used tau entries are finite, it
//     answers this arm session (state_session_id), its controller session
//     holds the lease or the lease is free, its state_seq is one of the
//     last K published seqs (and, during a hold, of a state published
//     since the hold began), and newer than the state_seq of the last
//     accepted command. Each ignored command is counted under the first
//     rule it breaks, in CommandVerdict order.
//   - Lease: the first accepted command of a controller session while the
//     lease is free grants it that session, and each accepted command
//     renews it. It ends when no command of the holder was accepted for
//     lease_timeout_s, or when the holder sends FLAG_RELEASE_LEASE (not
//     applied; the arm holds). Every state carries the holder
//     (lease_session_id, 0: free), so a second controller sees it has none.
//   - Lockstep: state k is published; the first accepted command (it can
//     only answer k) is held for exactly one control period, then state k+1
//     is published. Nothing else advances the arm, so a run is a function of
//     the commands alone.
//   - Realtime: each realtime_substep(now) integrates the substep (sim_step_s)
//     that ends at now with the torque fixed at its start: the newest command
//     accepted before that, so a command accepted during substep i (between
//     calls i - 1 and i) acts from substep i + 1. Every substeps_per_period()
//     substeps the state is published. If no command was accepted for longer
//     than command_timeout_s (or none yet), checked at each substep start,
//     the substeps are integrated in damped hold instead, until a command
//     answering a state published since the hold began is accepted; the run
//     starts in the hold, begun with state 0.
//
// Every call after construction is noexcept and allocates nothing.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>

#include "gpmpc/lcm/message_auth.hpp"

#include "gpmpc/core/model/damped_hold.hpp"
#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/sim/simulated_arm.hpp"

namespace gpmpc::sim {

enum class SimMode { kRealtime, kLockstep };
const char* to_string(SimMode mode) noexcept;

// Outcome of one received ARM_COMMAND; every value but kAccepted is a cause
// for ignoring it, checked in this order.
enum class CommandVerdict {
  kAccepted,
  kUnauthenticated,  // a bus key is set and the size or the MAC is wrong
  kDecodeFailure,    // payload did not decode (size, fingerprint)
  kWrongJointCount,  // num_joints is not the arm's
  kNonFiniteTorque,  // NaN or Inf in tau[0, num_joints)
  kOtherArmSession,  // answers a state of another arm session (an old recording)
  kNoLease,          // another controller session holds the lease (or the command has none)
  kDuplicate,        // state_seq already answered by an accepted command (duplicate, replay)
  kStale,            // state_seq not among the last K published (too old, from before
                     // the hold, never published)
  kLeaseReleased,    // not ignored: the holder gave up the lease (tau not applied)
};
inline constexpr int kIgnoreCauseCount = 8;  // kUnauthenticated to kStale
const char* to_string(CommandVerdict verdict) noexcept;

struct SimulatorSettings {
  SimMode mode = SimMode::kRealtime;
  double control_period_s = 0.01;   // one state per period; a whole number of µs and of sim steps
  double command_timeout_s = 0.05;  // realtime: no accepted command for longer → damped hold
  double hold_damping_nms = core::kDefaultHoldDampingNms;  // K_d of the hold (core/model/damped_hold.hpp)
  int recent_states = 3;                                   // K: a command must answer one of the last K states
  // A lease lapses when its holder has had no command accepted for this
  // long, s: longer than a loaded machine's hiccup, so that a second
  // controller does not take over a working one.
  double lease_timeout_s = 0.5;
  protocol::MessageAuthenticator authenticator;  // no key: a trusted bus
  std::int64_t session_id = 0;                   // this arm session's id; 0: a fresh random one
};

struct SimulatorCounters {
  std::int64_t states_published = 0;    // distinct states (seq values)
  std::int64_t states_republished = 0;  // lockstep re-sends of the current state
  std::int64_t commands_accepted = 0;
  // Accepted commands answering a state older than the newest published: in
  // realtime, a command that missed the release point after its state and
  // is applied a period later than the one it answers.
  std::int64_t late_commands = 0;
  std::array<std::int64_t, kIgnoreCauseCount> commands_ignored{};  // by cause, see ignored()
  std::int64_t lease_grants = 0;                                   // a controller session took the free lease
  std::int64_t lease_expiries = 0;                                 // the holder's commands stopped for lease_timeout_s
  std::int64_t lease_releases = 0;                                 // the holder released it
  std::int64_t hold_engagements = 0;
  std::int64_t hold_substeps = 0;      // integration substeps in damped hold
  std::int64_t saturated_periods = 0;  // periods with a clipped substep
  // Realtime: the longest time from the last accepted command (or start) to
  // a hold engaging, on the injected clock, s. At most the timeout plus one
  // substep when substeps run on time.
  double max_hold_delay_s = 0.0;
  // State publication to command acceptance, on the injected clock, s.
  double command_latency_sum_s = 0.0;
  double command_latency_max_s = 0.0;

  std::int64_t ignored(CommandVerdict cause) const noexcept;
  std::int64_t ignored_total() const noexcept;
};

// For each accepted command that was applied: how many integration
// substeps after the publication of the state it answers it first acted
// (0: from the first substep after that publication, as in lockstep; a
// realtime command that arrives d s after its state acts from substep
// ceil(d / sim_step_s), or later if the sim woke late). A command replaced
// by a newer one before the next substep never acts and is not counted.
struct DelaySubstepCounts {
  static constexpr int kMaxCounted = 63;  // delays above it share the last bin
  std::array<std::int64_t, kMaxCounted + 1> counts{};
  std::int64_t total = 0;
  std::int64_t max = -1;  // exact; -1 before the first

  void record(std::int64_t delay_substeps) noexcept;
  // The smallest delay with at least p % of the counts at or below it
  // (kMaxCounted for the last bin); -1 when empty.
  std::int64_t percentile(double p) const noexcept;
};

// The command most recently applied for the first time.
struct AppliedCommand {
  std::int64_t state_seq = -1;       // the state it answers; -1: none yet
  std::int64_t delay_substeps = -1;  // substeps from that state's publication to its first one
};

// Where encoded ARM_STATE messages go (LCM in the process, a recorder in
// tests). Called from the step; must not allocate or throw.
class StatePublisher {
 public:
  virtual ~StatePublisher() = default;
  virtual void publish_state(const std::uint8_t* data, int size) noexcept = 0;
};

class Simulator {
 public:
  // Simulates the world's true arm (make_simulated_arm), started at the
  // skill's q0_rad, qd0_radps (empty: zero) and saturated at its
  // torque_min_nm/torque_max_nm (empty: unlimited). Throws
  // core::SetupError naming the first problem.
  Simulator(const core::World& world, const core::SkillSpec& spec, const SimulatorSettings& settings,
            StatePublisher& publisher);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  // Publishes the initial state (seq 0, utime 0). now_s is the injected
  // monotonic clock (s); commands are ignored as stale before this.
  void start(double now_s) noexcept;

  // Decodes and checks one ARM_COMMAND payload received at now_s. An
  // accepted command becomes the held one (realtime) or the pending one
  // (lockstep).
  CommandVerdict on_command(const void* data, int size, double now_s) noexcept;

  // Realtime: integrates one integration substep (sim_step_s), ending at
  // now_s, with the torque fixed when the previous one ended (the damped
  // hold or the command accepted before that), and, when that completes a
  // control period, publishes the new state and returns true. Then fixes
  // the next substep's torque from what was accepted by now_s. Returns
  // false otherwise, and does nothing in lockstep.
  bool realtime_substep(double now_s) noexcept;

  // Lockstep: if a command answering the current state was accepted,
  // integrates one period with it, publishes the new state and returns
  // true; otherwise changes nothing and returns false. now_s only feeds the
  // latency statistics.
  bool lockstep_step(double now_s) noexcept;
  bool command_pending() const noexcept { return command_pending_; }

  // Sends the current state again, unchanged (same seq and bytes).
  void republish() noexcept;

  const gpmpc::arm_state_t& state() const noexcept { return state_; }  // the last published
  const SimulatorCounters& counters() const noexcept { return counters_; }
  // Per accepted command: its state's publication to its arrival (the
  // on_command time), µs.
  const core::LatencyHistogram& command_latency() const noexcept { return command_latency_; }
  const DelaySubstepCounts& command_delay_substeps() const noexcept { return delay_substeps_; }
  const AppliedCommand& last_applied_command() const noexcept { return last_applied_; }
  int substeps_per_period() const noexcept { return substeps_per_period_; }
  double substep_s() const noexcept { return substep_s_; }
  const SimulatorSettings& settings() const noexcept { return settings_; }
  bool holding() const noexcept { return holding_; }
  std::int64_t seq() const noexcept { return state_.seq; }
  std::int64_t session_id() const noexcept { return session_id_; }
  // The controller session holding the lease as of now_s; 0: free.
  std::int64_t lease_holder(double now_s) const noexcept;
  // state_seq of the last accepted command; -1 before the first.
  std::int64_t last_accepted_state_seq() const noexcept { return last_accepted_state_seq_; }
  double time_s() const noexcept;  // simulated time of the current state
  double hold_time_s() const noexcept;
  int num_joints() const noexcept { return num_joints_; }
  const TorqueLimits& torque_limits() const noexcept { return limits_; }

 private:
  static constexpr int kStateBufferBytes = 512;
  static constexpr int kPublishTimeRing = 64;  // >= the largest K accepted

  void publish_new_state(const JointArray& applied_nm, bool saturated, double now_s) noexcept;
  // Ends a lease whose holder has been silent for lease_timeout_s.
  void expire_lease(double now_s) noexcept;
  void update_hold(double now_s) noexcept;
  // Records the delay of the newest accepted command when the next substep
  // (or lockstep period) is its first.
  void note_first_application() noexcept;

  SimulatorSettings settings_;
  StatePublisher& publisher_;
  std::int64_t session_id_ = 0;
  std::int64_t lease_holder_ = 0;  // 0: free
  double lease_renewed_s_ = 0.0;
  std::unique_ptr<SimulatedArm> arm_;
  int num_joints_ = 0;
  TorqueLimits limits_;
  std::int64_t period_us_ = 0;
  int substeps_per_period_ = 1;
  double substep_s_ = 0.0;

  gpmpc::arm_state_t state_{};
  gpmpc::arm_command_t command_{};  // decode target
  std::array<std::uint8_t, kStateBufferBytes> state_buffer_{};
  int state_size_ = 0;
  int command_size_ = 0;                                   // of every arm_command_t (fixed arrays)
  std::array<double, kPublishTimeRing> publish_time_s_{};  // by seq % ring

  bool started_ = false;
  JointArray command_tau_nm_{};  // the accepted command, unclipped
  JointArray active_tau_nm_{};   // realtime: the command the next substep integrates, unclipped
  bool has_command_ = false;
  bool command_pending_ = false;    // lockstep
  bool command_unapplied_ = false;  // accepted, not yet integrated
  std::int64_t last_accepted_state_seq_ = -1;
  double last_accept_s_ = 0.0;
  double start_s_ = 0.0;
  bool holding_ = false;
  std::int64_t hold_first_seq_ = 0;  // first state published in the current hold
  int substep_in_period_ = 0;        // realtime: substeps integrated since the last publication
  bool period_saturated_ = false;    // realtime: a substep of this period was clipped

  SimulatorCounters counters_;
  core::LatencyHistogram command_latency_;
  DelaySubstepCounts delay_substeps_;
  AppliedCommand last_applied_;
};

}  // namespace gpmpc::sim
