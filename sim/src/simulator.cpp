#include "gpmpc/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::sim {

const char* to_string(SimMode mode) noexcept {
  switch (mode) {
    case SimMode::kRealtime: return "realtime";
    case SimMode::kLockstep: return "lockstep";
  }
  return "unknown";
}

const char* to_string(CommandVerdict verdict) noexcept {
  switch (verdict) {
    case CommandVerdict::kAccepted: return "accepted";
    case CommandVerdict::kUnauthenticated: return "unauthenticated";
    case CommandVerdict::kDecodeFailure: return "decode_failure";
    case CommandVerdict::kWrongJointCount: return "wrong_joint_count";
    case CommandVerdict::kNonFiniteTorque: return "non_finite_torque";
    case CommandVerdict::kOtherArmSession: return "other_arm_session";
    case CommandVerdict::kNoLease: return "no_lease";
    case CommandVerdict::kDuplicate: return "duplicate";
    case CommandVerdict::kStale: return "stale";
    case CommandVerdict::kLeaseReleased: return "lease_released";
  }
  return "unknown";
}

std::int64_t SimulatorCounters::ignored(CommandVerdict cause) const noexcept {
  const int index = static_cast<int>(cause) - 1;
  return index >= 0 && index < kIgnoreCauseCount ? commands_ignored[index] : 0;
}

std::int64_t SimulatorCounters::ignored_total() const noexcept {
  std::int64_t total = 0;
  for (const auto n : commands_ignored) total += n;
  return total;
}

void DelaySubstepCounts::record(std::int64_t delay_substeps) noexcept {
  const std::int64_t bin = std::clamp<std::int64_t>(delay_substeps, 0, kMaxCounted);
  ++counts[static_cast<std::size_t>(bin)];
  ++total;
  max = std::max(max, delay_substeps);
}

std::int64_t DelaySubstepCounts::percentile(double p) const noexcept {
  if (total == 0) return -1;
  const double clamped = std::clamp(p, 0.0, 100.0);
  const auto rank =
      std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(clamped / 100.0 * static_cast<double>(total))));
  std::int64_t seen = 0;
  for (int bin = 0; bin <= kMaxCounted; ++bin) {
    seen += counts[static_cast<std::size_t>(bin)];
    if (seen >= rank) return std::min<std::int64_t>(bin, max);
  }
  return max;
}

namespace {

[[noreturn]] void fail(const std::string& what) { throw core::SetupError("Simulator: " + what); }

}  // namespace

Simulator::Simulator(const core::World& world, const core::SkillSpec& spec, const SimulatorSettings& settings,
                     StatePublisher& publisher)
    : settings_(settings),
      publisher_(publisher),
      session_id_(settings.session_id != 0 ? settings.session_id : protocol::new_session_id()) {
  const double period_us = settings.control_period_s * 1e6;
  if (!(std::isfinite(period_us) && period_us >= 1.0))
    fail("control_period_s must be finite and >= 1 us, got " + std::to_string(settings.control_period_s));
  period_us_ = std::llround(period_us);
  if (std::abs(period_us - static_cast<double>(period_us_)) > 1e-6)
    fail("control_period_s must be a whole number of microseconds, got " + std::to_string(settings.control_period_s));
  if (!(std::isfinite(settings.command_timeout_s) && settings.command_timeout_s > 0.0))
    fail("command_timeout_s must be finite and > 0, got " + std::to_string(settings.command_timeout_s));
  if (!(std::isfinite(settings.hold_damping_nms) && settings.hold_damping_nms >= 0.0))
    fail("hold_damping_nms must be finite and >= 0, got " + std::to_string(settings.hold_damping_nms));
  if (!(std::isfinite(settings.lease_timeout_s) && settings.lease_timeout_s > 0.0))
    fail("lease_timeout_s must be finite and > 0, got " + std::to_string(settings.lease_timeout_s));
  if (settings.recent_states < 1 || settings.recent_states > kPublishTimeRing)
    fail("recent_states must be in [1, " + std::to_string(kPublishTimeRing) + "], got " +
         std::to_string(settings.recent_states));

  JointArray q0{}, qd0{};
  try {
    core::validate(world, spec);
    arm_ = make_simulated_arm(world, settings.control_period_s);
    num_joints_ = arm_->num_joints();
    substeps_per_period_ = arm_->substeps_per_period();
    substep_s_ = settings.control_period_s / substeps_per_period_;
    limits_ = sim::torque_limits(spec);
    q0 = joint_array(spec.q0_rad, num_joints_, 0.0, "q0_rad");
    qd0 = joint_array(spec.qd0_radps, num_joints_, 0.0, "qd0_radps");
  } catch (const core::SetupError& e) {
    fail(e.what());
  }
  for (int i = 0; i < num_joints_; ++i)
    if (!(std::isfinite(q0[i]) && std::isfinite(qd0[i]))) fail("q0_rad and qd0_radps must be finite");
  arm_->reset(q0, qd0);

  state_.num_joints = static_cast<std::int8_t>(num_joints_);
  state_.session_id = session_id_;
  state_size_ = state_.getEncodedSize();
  if (state_size_ > kStateBufferBytes) fail("arm_state_t does not fit the encode buffer");
  command_size_ = command_.getEncodedSize();
}

Simulator::~Simulator() = default;

double Simulator::time_s() const noexcept { return static_cast<double>(state_.utime) * 1e-6; }

double Simulator::hold_time_s() const noexcept { return static_cast<double>(counters_.hold_substeps) * substep_s_; }

void Simulator::start(double now_s) noexcept {
  start_s_ = now_s;
  started_ = true;
  state_.seq = -1;  // publish_new_state() makes it 0
  JointArray zero{};
  publish_new_state(zero, false, now_s);
  if (settings_.mode == SimMode::kRealtime) {
    // No command yet: the run begins in the hold, at the instant state 0 is
    // published, so an answer to state 0 already releases it.
    holding_ = true;
    hold_first_seq_ = 0;
    ++counters_.hold_engagements;
  }
}

CommandVerdict Simulator::on_command(const void* data, int size, double now_s) noexcept {
  const auto ignore = [this](CommandVerdict cause) {
    ++counters_.commands_ignored[static_cast<int>(cause) - 1];
    return cause;
  };
  // With a key, the MAC before anything else: a forged command costs one
  // MAC and is never decoded.
  const protocol::MessageAuthenticator& auth = settings_.authenticator;
  if (auth.has_key() && (size != command_size_ || !auth.verify(data, size)))
    return ignore(CommandVerdict::kUnauthenticated);
  // A payload with trailing bytes is as suspect as a short one.
  if (size < 0 || command_.decode(data, 0, size) != size) return ignore(CommandVerdict::kDecodeFailure);
  if (command_.num_joints != num_joints_) return ignore(CommandVerdict::kWrongJointCount);
  for (int i = 0; i < num_joints_; ++i)
    if (!std::isfinite(command_.tau[i])) return ignore(CommandVerdict::kNonFiniteTorque);
  if (command_.state_session_id != session_id_) return ignore(CommandVerdict::kOtherArmSession);
  expire_lease(now_s);
  const std::int64_t controller = command_.session_id;
  if (controller == 0 || (lease_holder_ != 0 && controller != lease_holder_)) return ignore(CommandVerdict::kNoLease);
  if ((command_.flags & gpmpc::arm_command_t::FLAG_RELEASE_LEASE) != 0) {
    if (lease_holder_ == controller) {
      lease_holder_ = 0;
      ++counters_.lease_releases;
      // Nothing to apply any more: realtime holds from the next substep,
      // lockstep waits for the next controller.
      has_command_ = false;
      command_pending_ = false;
      command_unapplied_ = false;
    }
    return CommandVerdict::kLeaseReleased;
  }

  const std::int64_t answered = command_.state_seq;
  if (answered >= 0 && answered <= last_accepted_state_seq_) return ignore(CommandVerdict::kDuplicate);
  const std::int64_t latest = state_.seq;
  const std::int64_t oldest_recent = latest - settings_.recent_states + 1;
  const bool recent = started_ && answered >= 0 && answered <= latest && answered >= oldest_recent &&
                      (!holding_ || answered >= hold_first_seq_);
  if (!recent) return ignore(CommandVerdict::kStale);

  if (lease_holder_ != controller) {
    lease_holder_ = controller;
    ++counters_.lease_grants;
  }
  lease_renewed_s_ = now_s;
  for (int i = 0; i < kMaxJoints; ++i) command_tau_nm_[i] = i < num_joints_ ? command_.tau[i] : 0.0;
  has_command_ = true;
  command_pending_ = settings_.mode == SimMode::kLockstep;
  command_unapplied_ = true;
  last_accepted_state_seq_ = answered;
  last_accept_s_ = now_s;
  ++counters_.commands_accepted;
  if (answered < latest) ++counters_.late_commands;
  const double latency_s = now_s - publish_time_s_[answered % kPublishTimeRing];
  counters_.command_latency_sum_s += latency_s;
  if (latency_s > counters_.command_latency_max_s) counters_.command_latency_max_s = latency_s;
  command_latency_.record(latency_s * 1e6);
  return CommandVerdict::kAccepted;
}

void Simulator::expire_lease(double now_s) noexcept {
  if (lease_holder_ != 0 && now_s - lease_renewed_s_ > settings_.lease_timeout_s) {
    lease_holder_ = 0;
    ++counters_.lease_expiries;
  }
}

std::int64_t Simulator::lease_holder(double now_s) const noexcept {
  return lease_holder_ != 0 && now_s - lease_renewed_s_ <= settings_.lease_timeout_s ? lease_holder_ : 0;
}

void Simulator::update_hold(double now_s) noexcept {
  const double since_command_s = now_s - (has_command_ ? last_accept_s_ : start_s_);
  const bool timed_out = !has_command_ || since_command_s > settings_.command_timeout_s;
  if (timed_out && !holding_) {
    holding_ = true;
    hold_first_seq_ = state_.seq + 1;
    ++counters_.hold_engagements;
    if (since_command_s > counters_.max_hold_delay_s) counters_.max_hold_delay_s = since_command_s;
  } else if (!timed_out && holding_) {
    holding_ = false;  // a command answering a state of the hold was accepted
  }
}

void Simulator::note_first_application() noexcept {
  if (!command_unapplied_) return;
  command_unapplied_ = false;
  // State s is published after s whole periods, in both modes.
  const std::int64_t published_at = last_accepted_state_seq_ * substeps_per_period_;
  last_applied_.state_seq = last_accepted_state_seq_;
  last_applied_.delay_substeps = arm_->substeps() - published_at;
  delay_substeps_.record(last_applied_.delay_substeps);
}

bool Simulator::realtime_substep(double now_s) noexcept {
  if (settings_.mode != SimMode::kRealtime || !started_) return false;
  // This substep's torque was fixed at its start (the previous call):
  // what arrived since acts from the next one.
  JointArray applied{};
  bool clipped = false;
  if (holding_) {
    clipped = arm_->hold_substep(settings_.hold_damping_nms, limits_, applied);
    ++counters_.hold_substeps;
  } else {
    clipped = clip_torque(active_tau_nm_, limits_, num_joints_, applied);
    arm_->substep(applied);
  }
  period_saturated_ = period_saturated_ || clipped;
  const bool period_done = ++substep_in_period_ == substeps_per_period_;
  if (period_done) {
    publish_new_state(applied, period_saturated_, now_s);
    substep_in_period_ = 0;
    period_saturated_ = false;
  }
  // Fix the next substep's torque: the hold, or the newest accepted command.
  update_hold(now_s);
  if (!holding_) {
    note_first_application();
    active_tau_nm_ = command_tau_nm_;
  }
  return period_done;
}

bool Simulator::lockstep_step(double now_s) noexcept {
  if (settings_.mode != SimMode::kLockstep || !command_pending_) return false;
  command_pending_ = false;
  note_first_application();
  JointArray applied{};
  const bool saturated = clip_torque(command_tau_nm_, limits_, num_joints_, applied);
  arm_->step(applied);
  publish_new_state(applied, saturated, now_s);
  return true;
}

void Simulator::republish() noexcept {
  if (!started_) return;
  publisher_.publish_state(state_buffer_.data(), state_size_);
  ++counters_.states_republished;
}

void Simulator::publish_new_state(const JointArray& applied_nm, bool saturated, double now_s) noexcept {
  if (saturated) ++counters_.saturated_periods;
  ++state_.seq;
  // Simulated time from the substep count: exact, and the same in both modes.
  state_.utime = state_.seq * period_us_;
  const JointArray& q = arm_->q_rad();
  const JointArray& qd = arm_->qd_radps();
  for (int i = 0; i < kMaxJoints; ++i) {
    state_.q[i] = q[i];
    state_.qd[i] = qd[i];
    state_.tau_measured[i] = applied_nm[i];
  }
  std::int32_t flags = 0;
  if (holding_) flags |= gpmpc::arm_state_t::FLAG_DAMPED_HOLD;
  if (saturated) flags |= gpmpc::arm_state_t::FLAG_TORQUE_SATURATED;
  if (settings_.mode == SimMode::kLockstep) flags |= gpmpc::arm_state_t::FLAG_LOCK_STEP;
  state_.flags = flags;
  expire_lease(now_s);
  state_.lease_session_id = lease_holder_;
  state_size_ = state_.encode(state_buffer_.data(), 0, kStateBufferBytes);
  settings_.authenticator.sign(state_buffer_.data(), state_size_);
  publish_time_s_[state_.seq % kPublishTimeRing] = now_s;
  publisher_.publish_state(state_buffer_.data(), state_size_);
  ++counters_.states_published;
}

}  // namespace gpmpc::sim
