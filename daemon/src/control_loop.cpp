#include "gpmpc/daemon/control_loop.hpp"

#include <algorithm>
#include <iterator>
#include <cmath>
#include <stdexcept>

#include "gpmpc/core/model/damped_hold.hpp"

namespace gpmpc::daemon {
namespace {

std::int32_t qp_status_code(core::QpStatus status) noexcept {
  switch (status) {
    case core::QpStatus::kOptimal: return controller_status_t::QP_OPTIMAL;
    case core::QpStatus::kIterationLimit: return controller_status_t::QP_ITERATION_LIMIT;
    case core::QpStatus::kTimeLimit: return controller_status_t::QP_TIME_LIMIT;
    case core::QpStatus::kInfeasible: return controller_status_t::QP_INFEASIBLE;
    case core::QpStatus::kNumericalFailure: return controller_status_t::QP_NUMERICAL_FAILURE;
    case core::QpStatus::kNotSetUp: return controller_status_t::QP_NOT_SET_UP;
  }
  return controller_status_t::QP_NOT_SET_UP;
}

}  // namespace

const char* to_string(Trigger trigger) noexcept {
  switch (trigger) {
    case Trigger::kState: return "state";
    case Trigger::kClock: return "clock";
  }
  return "unknown";
}

const char* to_string(DaemonMode mode) noexcept {
  switch (mode) {
    case DaemonMode::kWaitingForState: return "waiting for state";
    case DaemonMode::kRunningSkill: return "running skill";
    case DaemonMode::kHoldingFinalPose: return "holding final pose";
    case DaemonMode::kSafeHold: return "safe hold";
    case DaemonMode::kNoLease: return "no lease";
    case DaemonMode::kStopped: return "stopped";
  }
  return "unknown";
}

ControlLoop::ControlLoop(const setup::SystemConfig& config, std::unique_ptr<core::SkillController> controller,
                         MessageSink& sink, const Clock& clock, const LoopOptions& options, LogRing* log,
                         CycleTimingLog* timing)
    : sink_(sink),
      clock_(clock),
      options_(options),
      log_(log),
      timing_(timing),
      run_(config.run),
      command_channel_(config.run.command_channel),
      status_channel_(config.run.status_channel),
      nq_(0),
      ny_(0),
      period_s_(0.0),
      period_ns_(0),
      timeout_ns_(0),
      answer_deadline_ns_(0),
      validator_(StateLimits{}),
      session_id_(options.session_id != 0 ? options.session_id : protocol::new_session_id()) {
  if (!controller) throw std::invalid_argument("control loop: no controller");
  if (!(options_.switch_torque_step_nm > 0.0) || !std::isfinite(options_.switch_torque_step_nm))
    throw std::invalid_argument("control loop: switch_torque_step_nm must be finite and > 0");
  // The start-up skill; a name too long for the status is cut there.
  skills_[0].name.assign(std::string_view(controller->spec().name).substr(0, protocol::kMaxSkillNameBytes));
  skills_[0].controller = std::move(controller);
  controller_ = skills_[0].controller.get();
  if (options_.status_every < 1) throw std::invalid_argument("control loop: status_every must be >= 1");
  if (options_.lockstep && options_.trigger != Trigger::kState)
    throw std::invalid_argument("control loop: lock-step needs the state trigger");
  if (!(options_.answer_deadline_s > 0.0)) throw std::invalid_argument("control loop: answer_deadline_s must be > 0");
  if (!(options_.lockstep_timeout_s > 0.0) || !std::isfinite(options_.lockstep_timeout_s))
    throw std::invalid_argument("control loop: lockstep_timeout_s must be finite and > 0");
  nq_ = controller_->num_joints();
  ny_ = controller_->num_outputs();
  if (nq_ > kMessageJoints || ny_ > kMessageTracked)
    throw std::invalid_argument("control loop: the messages carry at most 8 joints and 8 tracked outputs");
  const core::SkillSpec& spec = controller_->spec();
  period_s_ = spec.period_s;
  period_ns_ = static_cast<std::int64_t>(std::llround(period_s_ * 1e9));
  // Stale once (N - 1/2) periods old. Clock trigger: the watchdog runs once
  // per step and a state is time-stamped while the step before it drains
  // LCM, so an exact N would trip at step N or N + 1 by wake-up jitter; this
  // trips at step N. State trigger: the loop wakes at that limit, so the
  // hold comes N - 1/2 periods after the last state, within N whatever the
  // wake-up jitter below half a period.
  const double timeout_s =
      options_.lockstep ? options_.lockstep_timeout_s : (run_.state_timeout_periods - 0.5) * period_s_;
  timeout_ns_ = static_cast<std::int64_t>(std::llround(timeout_s * 1e9));
  answer_deadline_ns_ = static_cast<std::int64_t>(std::llround(options_.answer_deadline_s * 1e9));
  tau_min_ = Eigen::Map<const Eigen::VectorXd>(spec.torque_min_nm.data(), nq_);
  tau_max_ = Eigen::Map<const Eigen::VectorXd>(spec.torque_max_nm.data(), nq_);

  StateLimits limits;
  limits.num_joints = nq_;
  limits.max_abs_position_rad = run_.max_abs_position_rad;
  limits.max_abs_velocity_radps = run_.max_abs_velocity_radps;
  limits.max_time_jump_s = run_.max_time_jump_s;
  limits.period_s = period_s_;
  for (std::size_t j = 0; j < run_.continuous_joints.size() && j < limits.continuous.size(); ++j) {
    limits.continuous[j] = run_.continuous_joints[j];
    limits.wrap_centre_rad[j] = j < spec.q0_rad.size() ? spec.q0_rad[j] : 0.0;
  }
  validator_ = StateValidator(limits, options_.authenticator);

  tau_.setZero(nq_);
  gravity_.setZero(nq_);
  previous_tau_.setZero(nq_);
  stop_pose_.setZero(nq_);
  stopped_ = options_.start_stopped;
  if (!(options_.stop_stiffness_nm_per_rad >= 0.0) || !std::isfinite(options_.stop_stiffness_nm_per_rad))
    throw std::invalid_argument("control loop: stop_stiffness_nm_per_rad must be finite and >= 0");
  for (arm_state_t& s : states_) {
    s.seq = -1;
    s.utime = -1;
  }
  last_step_ns_ = clock_.now_ns();  // the first wait for a state is a period long
  command_buffer_.resize(static_cast<std::size_t>(command_.getEncodedSize()));
  // Room for the longest skill name, which the status then copies without allocating.
  status_.active_skill.assign(protocol::kMaxSkillNameBytes, 'x');
  status_buffer_.resize(static_cast<std::size_t>(status_.getEncodedSize()));
  status_.active_skill.clear();
}

void ControlLoop::warm_up() {
  const core::SkillSpec& spec = controller_->spec();
  Eigen::VectorXd q0(nq_);
  for (int j = 0; j < nq_; ++j) q0(j) = spec.q0_rad[static_cast<std::size_t>(j)];
  // Every path of the step once (cold code and first-touched memory would
  // otherwise make the first real step the slowest), then a fresh start.
  controller_->warm_up();
  controller_->model_gravity(q0, gravity_);
  command_.encode(command_buffer_.data(), 0, static_cast<int>(command_buffer_.size()));
  status_.encode(status_buffer_.data(), 0, static_cast<int>(status_buffer_.size()));
  (void)arm_state_t::getHash();  // its function-local static, before the loop
  compute_.window();
  command_ = arm_command_t{};
  status_ = controller_status_t{};
  status_.active_skill.reserve(protocol::kMaxSkillNameBytes);
  last_step_ns_ = clock_.now_ns();
}

void ControlLoop::log(LogEvent event, std::int64_t a, std::int64_t b, double x) noexcept {
  if (log_ == nullptr) return;
  LogRecord r;
  r.time_ns = clock_.now_ns();
  r.event = event;
  r.a = a;
  r.b = b;
  r.x = x;
  log_->push(r);
}

void ControlLoop::on_state_message(const void* data, int size, std::int64_t kernel_receive_ns) noexcept {
  const std::int64_t now = clock_.now_ns();
  // When the transport received it, if it says (the time-jump allowance
  // runs on the time that really passed between arrivals).
  const std::int64_t arrival = kernel_receive_ns > 0 && kernel_receive_ns <= now ? kernel_receive_ns : now;
  const std::int64_t previous_seq = state().seq;
  arm_state_t& decoded = incoming();
  const StateVerdict verdict = validator_.check(data, size, decoded, arrival);
  switch (verdict) {
    case StateVerdict::kAccepted:
      if (decoded.lease_session_id != 0 && decoded.lease_session_id != session_id_) {
        // Another controller holds the arm: not ours to answer. The session
        // this loop may follow starts when the lease is free.
        ++counters_.states_leased_elsewhere;
        if (!leased_elsewhere_ || lease_holder_ != decoded.lease_session_id)
          log(LogEvent::kLeaseHeldElsewhere, decoded.lease_session_id, decoded.seq, 0.0);
        leased_elsewhere_ = true;
        lease_holder_ = decoded.lease_session_id;
        new_state_ = false;
        validator_.rearm();
        break;
      }
      if (leased_elsewhere_) log(LogEvent::kLeaseFree, lease_holder_, decoded.seq, 0.0);
      leased_elsewhere_ = false;
      if (outside_pending_) {
        // Back inside, but the state before this one was not: one hold, as
        // for any bad state, then the skill.
        outside_pending_ = false;
        bad_state_pending_ = true;
      }
      if (now - arrival >= timeout_ns_) {
        // Queued for longer than the watchdog allows (the loop itself was
        // paused): the newest state for a hold to answer, never one to
        // control from; the watchdog judges it by when it came.
        accepted_slot_ = 1 - accepted_slot_;
        ++counters_.stale_on_arrival;
        if (counters_.stale_on_arrival <= 10 || counters_.stale_on_arrival % 1000 == 0)
          log(LogEvent::kStaleOnArrival, decoded.seq, counters_.stale_on_arrival,
              static_cast<double>(now - arrival) * 1e-9);
        if (validator_.last_started_session()) {
          ++counters_.sessions;
          restart_skill_clock(decoded.utime);
        }
        have_state_ = true;
        break;
      }
      if (new_state_) ++counters_.superseded_states;  // the newest wins
      if (have_state_ && !validator_.last_started_session() && arrival - state_arrival_ns_ >= timeout_ns_) {
        // No usable state for longer than the watchdog allows, though no
        // step saw it (the loop was paused): as after a trip, the skill
        // clock goes on from where it stopped, the controller starts afresh.
        ++counters_.watchdog_trips;
        log(LogEvent::kWatchdogTrip, static_cast<std::int64_t>(WatchdogCause::kStale), state().seq,
            static_cast<double>(arrival - state_arrival_ns_) * 1e-9);
        restart_skill_clock(decoded.utime);
        clock_running_ = false;
        reset_on_resume_ = true;
      }
      accepted_slot_ = 1 - accepted_slot_;
      state_receive_ns_ = now;
      state_arrival_ns_ = arrival;
      state_kernel_receive_ns_ = kernel_receive_ns;
      state_decoded_ns_ = clock_.now_ns();
      new_state_ = true;
      if (validator_.last_started_session()) {
        ++counters_.sessions;
        if (have_state_) log(LogEvent::kSenderRestart, previous_seq, decoded.seq, 0.0);
        restart_skill_clock(decoded.utime);
      }
      have_state_ = true;
      break;
    case StateVerdict::kRepublished:
      // Lock-step: the sender is still waiting for the answer to this state
      // (the command may have been lost): send it again, do not step again.
      if (options_.lockstep && !leased_elsewhere_ && command_size_ > 0 && command_.state_seq == decoded.seq) {
        sink_.publish(command_channel_, command_buffer_.data(), command_size_);
        ++counters_.republished_answers;
      }
      break;
    case StateVerdict::kRejected: {
      const RejectCause cause = validator_.last_cause();
      if (cause == RejectCause::kOutOfEnvelope) {
        // The arm's own state, however implausible: answered with damping.
        outside_pending_ = true;
        outside_ = {decoded.seq, decoded.utime, decoded.session_id};
        for (int j = 0; j < kMessageJoints; ++j) outside_qd_[static_cast<std::size_t>(j)] = decoded.qd[j];
      } else if (is_content_rejection(cause)) {
        bad_state_pending_ = true;
      }
      // The first few of each cause, then one in a thousand: a flood must
      // not become a flood of log lines.
      const std::int64_t count = validator_.rejected(cause);
      if (count <= 10 || count % 1000 == 0) {
        const bool decoded_seq = cause != RejectCause::kDecodeFailure && cause != RejectCause::kUnauthenticated;
        log(LogEvent::kStateRejected, static_cast<std::int64_t>(cause), decoded_seq ? decoded.seq : -1,
            static_cast<double>(count));
      }
      break;
    }
  }
}

// The skill clock goes on from its current time, counted from this utime.
void ControlLoop::restart_skill_clock(std::int64_t first_utime) noexcept {
  session_start_skill_s_ = skill_time_s_;
  session_first_utime_ = first_utime;
}

void ControlLoop::release_lease() noexcept {
  if (counters_.commands == 0 || leased_elsewhere_ || !have_state_) return;
  hold_torque();
  output_ = nullptr;
  publish_command(clock_.now_ns(), arm_command_t::FLAG_RELEASE_LEASE);
}

void ControlLoop::add_missed_release_points(std::int64_t n) noexcept {
  if (n <= 0) return;
  counters_.missed_release_points += n;
  log(LogEvent::kMissedRelease, n, counters_.missed_release_points, 0.0);
}

std::int64_t ControlLoop::next_watchdog_ns() const noexcept {
  const bool fresh = have_state_ && !bad_state_pending_ && !leased_elsewhere_ && mode_ != DaemonMode::kSafeHold &&
                     mode_ != DaemonMode::kWaitingForState && mode_ != DaemonMode::kNoLease;
  if (fresh) return state_arrival_ns_ + timeout_ns_;
  return last_step_ns_ + period_ns_;
}

WatchdogCause ControlLoop::watchdog(std::int64_t now_ns) const noexcept {
  if (outside_pending_) return WatchdogCause::kOutOfEnvelope;
  if (!have_state_) return WatchdogCause::kNoState;
  if (now_ns - state_arrival_ns_ >= timeout_ns_) return WatchdogCause::kStale;
  if (bad_state_pending_) return WatchdogCause::kBadState;
  return WatchdogCause::kNone;
}

void ControlLoop::set_mode(DaemonMode mode, std::int64_t) noexcept {
  if (mode == mode_) return;
  log(LogEvent::kModeChange, static_cast<std::int64_t>(mode_), static_cast<std::int64_t>(mode), skill_time_s_);
  mode_ = mode;
}

void ControlLoop::hold_torque() noexcept {
  const Eigen::Map<const Eigen::VectorXd> q(state().q, nq_), qd(state().qd, nq_);
  controller_->model_gravity(q, gravity_);
  core::damped_hold_torque(gravity_, qd, run_.hold_damping_nms, tau_);
  torque_clipped_ = false;
  for (int j = 0; j < nq_; ++j) {
    const double clipped = std::clamp(tau_(j), tau_min_(j), tau_max_(j));
    if (clipped != tau_(j)) torque_clipped_ = true;
    tau_(j) = clipped;
  }
}

void ControlLoop::run_controller() noexcept {
  // Views of the decoded message: the controller reads it in place.
  const Eigen::Map<const Eigen::VectorXd> q(state().q, nq_), qd(state().qd, nq_);
  output_ = &controller_->step(skill_time_s_, q, qd);
  ++counters_.controller_steps;
  tau_ = output_->torque_nm;
  torque_clipped_ = output_->torque_clipped;
  const core::QpStatus status = output_->qp_status;
  if (status != core::QpStatus::kOptimal) {
    ++counters_.qp_not_optimal;
    if (status != last_qp_status_)
      log(LogEvent::kQpNotOptimal, qp_status_code(status), static_cast<std::int64_t>(output_->fallback), skill_time_s_);
  }
  last_qp_status_ = status;
  // Never send a non-finite torque, whatever happened inside.
  if (!tau_.allFinite()) {
    output_ = nullptr;
    hold_torque();
  }
}

void ControlLoop::publish_command(std::int64_t now_ns, std::int32_t extra_flags,
                                  const AnsweredState* answered) noexcept {
  cycle_.stepped_ns = clock_.now_ns();
  const AnsweredState own{state().seq, state().utime, state().session_id};
  const AnsweredState& answer = answered != nullptr ? *answered : own;
  command_.utime = now_ns / 1000;
  command_.seq = counters_.commands;
  command_.state_seq = answer.seq;
  command_.state_utime = answer.utime;
  command_.num_joints = static_cast<std::int8_t>(nq_);
  for (int j = 0; j < kMessageJoints; ++j) command_.tau[j] = j < nq_ ? tau_(j) : 0.0;
  command_.mode = static_cast<std::int32_t>(mode_);
  std::int32_t flags = 0;
  if (output_ != nullptr) {
    if (output_->relaxed) flags |= arm_command_t::FLAG_QP_RELAXED;
    if (output_->fallback != core::MpcFallback::kNone) flags |= arm_command_t::FLAG_FALLBACK;
  } else {
    flags |= arm_command_t::FLAG_FALLBACK;  // the hold torque
  }
  if (torque_clipped_) flags |= arm_command_t::FLAG_TORQUE_CLIPPED;
  command_.flags = flags | extra_flags;
  command_.session_id = session_id_;
  command_.state_session_id = answer.session_id;
  command_size_ = command_.encode(command_buffer_.data(), 0, static_cast<int>(command_buffer_.size()));
  if (command_size_ > 0) options_.authenticator.sign(command_buffer_.data(), command_size_);
  cycle_.encoded_ns = clock_.now_ns();
  if (command_size_ > 0) sink_.publish(command_channel_, command_buffer_.data(), command_size_);
  cycle_.published_ns = clock_.now_ns();
  previous_tau_ = tau_;
  have_previous_tau_ = true;
  // The release is the last message, not a command the arm applies.
  if ((extra_flags & arm_command_t::FLAG_RELEASE_LEASE) != 0)
    ++counters_.lease_releases;
  else
    ++counters_.commands;
}

void ControlLoop::fill_status(std::int64_t now_ns, double compute_us, bool commanded) noexcept {
  controller_status_t& s = status_;
  s.utime = now_ns / 1000;
  s.seq = counters_.statuses;
  s.state_seq = have_state_ ? state().seq : -1;
  s.state_utime = have_state_ ? state().utime : -1;
  s.mode = static_cast<std::int32_t>(mode_);
  s.qp_status = output_ ? qp_status_code(output_->qp_status) : controller_status_t::QP_NOT_SOLVED;
  s.qp_iterations = output_ ? output_->qp_iterations : 0;
  s.active_set_size = output_ ? output_->active_set_size : 0;
  std::int32_t flags = commanded ? command_.flags : 0;
  if (watchdog_cause_ == WatchdogCause::kNoState || watchdog_cause_ == WatchdogCause::kStale)
    flags |= controller_status_t::FLAG_STATE_TIMEOUT;
  if (options_.realtime) flags |= controller_status_t::FLAG_REALTIME;
  if (watchdog_cause_ == WatchdogCause::kOutOfEnvelope) flags |= controller_status_t::FLAG_OUT_OF_ENVELOPE;
  const core::AdaptiveModelView adaptive =
      controller_ != nullptr ? controller_->adaptive_model() : core::AdaptiveModelView{};
  std::fill(std::begin(s.adaptive), std::end(s.adaptive), 0);
  if (adaptive.counters != nullptr) {
    flags |= controller_status_t::FLAG_ADAPTIVE_MODEL;
    if (adaptive.fallen_back) flags |= controller_status_t::FLAG_ADAPTIVE_FALLBACK;
    const core::ParameterEstimatorCounters& c = *adaptive.counters;
    s.adaptive[controller_status_t::ADAPTIVE_UPDATES] = c.updates;
    s.adaptive[controller_status_t::ADAPTIVE_SKIPPED_NO_EXCITATION] = c.skipped_no_excitation;
    s.adaptive[controller_status_t::ADAPTIVE_STEPS_BOUNDED] = c.steps_bounded;
    s.adaptive[controller_status_t::ADAPTIVE_PROJECTIONS] = c.projections;
    s.adaptive[controller_status_t::ADAPTIVE_FALLBACKS] = c.fallbacks;
    s.adaptive[controller_status_t::ADAPTIVE_RESETS] = c.resets;
  }
  s.flags = flags;
  s.step_count = counters_.steps;
  s.step_time_us = compute_us;
  const ComputeStatistics::Window w = compute_.window();
  s.compute_window_steps = w.steps;
  s.step_time_p50_us = w.p50_us;
  s.step_time_p99_us = w.p99_us;
  s.step_time_max_us = w.max_us;
  s.deadline_misses = counters_.missed_release_points + counters_.late_answers;
  const auto& rejected = validator_.rejected();
  for (int i = 0; i < kRejectCounters; ++i) s.rejected[i] = rejected[static_cast<std::size_t>(i)];
  s.num_tracked = static_cast<std::int8_t>(output_ ? ny_ : 0);
  for (int i = 0; i < kMessageTracked; ++i) {
    const bool set = output_ != nullptr && i < ny_;
    s.tracking_error[i] = set ? output_->tracking_error(i) : 0.0;
    s.gp_mean[i] = set ? output_->gp_mean(i) : 0.0;
    s.gp_std[i] = set ? output_->gp_std(i) : 0.0;
  }
  s.skill_time_s = skill_time_s_;
  s.session_id = session_id_;
  const std::string_view name = active_skill();
  s.active_skill.assign(name.data(), name.size());  // within the reserved capacity
  const double duration = duration_s();
  s.skill_progress = skill_started_ && duration > 0.0 ? std::clamp(skill_time_s_ / duration, 0.0, 1.0) : 0.0;
  s.loaded_skills = loaded_;
  s.request_id = request_id_;
  s.request_result = static_cast<std::int32_t>(request_result_);
  s.requests_refused = counters_.skill_requests_refused +
                       (options_.skill_requests != nullptr
                            ? options_.skill_requests->dropped_unauthenticated.load(std::memory_order_relaxed)
                            : 0);
  s.skill_switches = counters_.skill_switches;
}

// The watchdog fired on a stale or bad state: safe hold, commanded.
void ControlLoop::safe_hold_step(WatchdogCause cause, std::int64_t start_ns) noexcept {
  if (mode_ != DaemonMode::kSafeHold || watchdog_cause_ != cause) {
    if (mode_ != DaemonMode::kSafeHold) ++counters_.watchdog_trips;
    log(LogEvent::kWatchdogTrip, static_cast<std::int64_t>(cause), state().seq,
        static_cast<double>(start_ns - state_arrival_ns_) * 1e-9);
  }
  watchdog_cause_ = cause;
  set_mode(DaemonMode::kSafeHold, start_ns);
  switching_ = false;  // safety first: a hold is never rate limited
  // The sender is gone: whatever comes next starts a new session.
  if (cause == WatchdogCause::kStale) validator_.rearm();
  new_state_ = false;          // the hold answers it (after a bad message: the last good state)
  bad_state_pending_ = false;  // one hold per bad message; a valid state then resumes
  hold_torque();
  publish_command(start_ns);
  ++counters_.hold_steps;
  clock_running_ = false;
}

// The newest state is outside the envelope: its q cannot be trusted, so
// no model is evaluated on it; damping its velocity, answering it, is the
// one command that helps whatever the pose.
void ControlLoop::envelope_hold_step(std::int64_t start_ns) noexcept {
  if (mode_ != DaemonMode::kSafeHold || watchdog_cause_ != WatchdogCause::kOutOfEnvelope) {
    if (mode_ != DaemonMode::kSafeHold) ++counters_.watchdog_trips;
    log(LogEvent::kWatchdogTrip, static_cast<std::int64_t>(WatchdogCause::kOutOfEnvelope), outside_.seq, 0.0);
  }
  watchdog_cause_ = WatchdogCause::kOutOfEnvelope;
  set_mode(DaemonMode::kSafeHold, start_ns);
  switching_ = false;
  outside_pending_ = false;
  new_state_ = false;
  torque_clipped_ = false;
  for (int j = 0; j < nq_; ++j) {
    const double damping = -run_.hold_damping_nms * outside_qd_[static_cast<std::size_t>(j)];
    tau_(j) = std::clamp(damping, tau_min_(j), tau_max_(j));
    if (tau_(j) != damping) torque_clipped_ = true;
  }
  publish_command(start_ns, 0, &outside_);
  ++counters_.hold_steps;
  ++counters_.envelope_hold_steps;
  clock_running_ = false;
}

// Skill time of this step: 0 at the first, then the state's utime (state
// trigger) or the elapsed clock (clock trigger); wrapped for repeats.
void ControlLoop::advance_skill_time(std::int64_t start_ns) noexcept {
  if (restart_skill_) {
    // A start request: the skill from its beginning, its clock from this state.
    skill_started_ = true;
    skill_time_s_ = 0.0;
    session_start_skill_s_ = 0.0;
    session_first_utime_ = state().utime;
  } else if (!skill_started_) {
    skill_started_ = true;
    skill_time_s_ = 0.0;
  } else if (state_triggered()) {
    // Saturated: the difference of two sender-chosen int64 values can overflow.
    skill_time_s_ =
        session_start_skill_s_ + static_cast<double>(saturating_difference(state().utime, session_first_utime_)) * 1e-6;
  } else if (clock_running_) {
    skill_time_s_ += static_cast<double>(start_ns - last_step_ns_) * 1e-9;
  }
  if (options_.repeat_after_s >= 0.0 && skill_time_s_ >= duration_s() + options_.repeat_after_s) {
    // The skill again from its start; skill time from utime moves its
    // origin by the same cycle.
    const double cycle = duration_s() + options_.repeat_after_s;
    skill_time_s_ -= cycle;
    session_start_skill_s_ -= cycle;
    controller_->reset();
    ++counters_.repetitions;
  }
  restart_skill_ = false;
  clock_running_ = true;
}

// A usable state: the skill (or its final pose), commanded. Returns false
// when the state trigger has no new state to answer (nothing is sent).
bool ControlLoop::skill_step(std::int64_t start_ns) noexcept {
  watchdog_cause_ = WatchdogCause::kNone;
  if (state_triggered() && !new_state_) return false;
  // The warm start and estimate are stale.
  if (mode_ == DaemonMode::kSafeHold || mode_ == DaemonMode::kNoLease || mode_ == DaemonMode::kStopped ||
      reset_on_resume_ || restart_skill_)
    controller_->reset();
  reset_on_resume_ = false;
  const bool continuing = mode_ == DaemonMode::kRunningSkill || mode_ == DaemonMode::kHoldingFinalPose;
  advance_skill_time(start_ns);
  set_mode(skill_time_s_ > duration_s() ? DaemonMode::kHoldingFinalPose : DaemonMode::kRunningSkill, start_ns);
  run_controller();
  limit_switch_torque(continuing);
  publish_command(start_ns);
  new_state_ = false;
  return true;
}

// Stopped on request: the arm held at the pose of the first stopped step,
// τ = g(q) − K_d q̇ + K_p (q_stop − q), clipped; commanded. The damped hold
// alone lets the arm drift by its model's gravity error.
void ControlLoop::stopped_step(std::int64_t start_ns) noexcept {
  watchdog_cause_ = WatchdogCause::kNone;
  if (mode_ != DaemonMode::kStopped)
    for (int j = 0; j < nq_; ++j) stop_pose_(j) = state().q[j];
  set_mode(DaemonMode::kStopped, start_ns);
  const Eigen::Map<const Eigen::VectorXd> q(state().q, nq_), qd(state().qd, nq_);
  controller_->model_gravity(q, gravity_);
  core::damped_hold_torque(gravity_, qd, run_.hold_damping_nms, tau_);
  torque_clipped_ = false;
  for (int j = 0; j < nq_; ++j) {
    const double wanted = tau_(j) + options_.stop_stiffness_nm_per_rad * (stop_pose_(j) - q(j));
    tau_(j) = std::clamp(wanted, tau_min_(j), tau_max_(j));
    if (tau_(j) != wanted) torque_clipped_ = true;
  }
  limit_switch_torque(false);
  publish_command(start_ns);
  ++counters_.stopped_steps;
  new_state_ = false;
  clock_running_ = false;
}

void ControlLoop::limit_switch_torque(bool ordinary) noexcept {
  if (!have_previous_tau_) return;
  double largest = 0.0;
  bool settled = true;
  for (int j = 0; j < nq_; ++j) {
    double change = tau_(j) - previous_tau_(j);
    if (switching_ && std::abs(change) > options_.switch_torque_step_nm) {
      // The limits win over the rate bound: the new skill's may be tighter
      // than the old one's.
      const double limited = previous_tau_(j) + std::copysign(options_.switch_torque_step_nm, change);
      tau_(j) = std::clamp(limited, tau_min_(j), tau_max_(j));
      if (tau_(j) != limited) torque_clipped_ = true;
      change = tau_(j) - previous_tau_(j);
      settled = false;
    }
    largest = std::max(largest, std::abs(change));
  }
  if (switching_) {
    ++torque_steps_.switch_steps;
    torque_steps_.max_at_switch_nm = std::max(torque_steps_.max_at_switch_nm, largest);
    if (!settled) {
      ++counters_.switch_limited_steps;
      ++transition_limited_steps_;
      transition_largest_nm_ = std::max(transition_largest_nm_, largest);
      output_ = nullptr;  // not the controller's own torque: reported as a fallback
    } else {
      switching_ = false;
      log(LogEvent::kSwitchSettled, transition_limited_steps_, 0, std::max(transition_largest_nm_, largest));
    }
  } else if (ordinary) {
    ++torque_steps_.ordinary_steps;
    torque_steps_.max_ordinary_nm = std::max(torque_steps_.max_ordinary_nm, largest);
  }
}

int ControlLoop::find_skill(const SkillName& name) const noexcept {
  for (int i = 0; i < loaded_; ++i)
    if (skills_[static_cast<std::size_t>(i)].name == name) return i;
  return -1;
}

void ControlLoop::activate(int index) noexcept {
  active_ = index;
  controller_ = skills_[static_cast<std::size_t>(index)].controller.get();
  const core::SkillSpec& spec = controller_->spec();
  ny_ = controller_->num_outputs();
  for (int j = 0; j < nq_; ++j) {
    tau_min_(j) = spec.torque_min_nm[static_cast<std::size_t>(j)];
    tau_max_(j) = spec.torque_max_nm[static_cast<std::size_t>(j)];
  }
  controller_->reset();
}

// What commands the arm changes: rate limited from the last command on.
void ControlLoop::begin_transition() noexcept {
  switching_ = have_previous_tau_;
  transition_limited_steps_ = 0;
  transition_largest_nm_ = 0.0;
  ++counters_.skill_switches;
}

RequestResult ControlLoop::carry_out(PreparedRequest& r) noexcept {
  const bool running = !stopped_ && (mode_ == DaemonMode::kRunningSkill || mode_ == DaemonMode::kHoldingFinalPose);
  switch (r.action) {
    case SkillAction::kReport: return r.result;
    case SkillAction::kLoad: {
      if (!r.controller || r.controller->num_joints() != nq_ || r.controller->num_outputs() > kMessageTracked)
        return RequestResult::kInvalid;
      const int index = find_skill(r.skill);
      if (index == active_) return RequestResult::kInvalid;  // select or stop it first: it is running
      if (index >= 0) {
        r.released = std::move(skills_[static_cast<std::size_t>(index)].controller);
        skills_[static_cast<std::size_t>(index)].controller = std::move(r.controller);
        return RequestResult::kDone;
      }
      if (loaded_ >= kMaxLoadedSkills) return RequestResult::kInvalid;
      SkillSlot& slot = skills_[static_cast<std::size_t>(loaded_)];
      slot.name = r.skill;
      slot.controller = std::move(r.controller);
      ++loaded_;
      return RequestResult::kDone;
    }
    case SkillAction::kStart: {
      const int index = r.skill.size == 0 ? active_ : find_skill(r.skill);
      if (index < 0) return RequestResult::kUnknownSkill;
      activate(index);
      stopped_ = false;
      restart_skill_ = true;
      begin_transition();
      return RequestResult::kDone;
    }
    case SkillAction::kStop:
      if (!stopped_) {
        stopped_ = true;
        begin_transition();
      }
      return RequestResult::kDone;
    case SkillAction::kSelect: {
      const int index = find_skill(r.skill);
      if (index < 0) return RequestResult::kUnknownSkill;
      if (index == active_) return RequestResult::kDone;
      activate(index);
      if (running) {
        restart_skill_ = true;
        begin_transition();
      } else if (stopped_) {
        begin_transition();  // the hold now uses the selected skill's model and limits
      } else {
        restart_skill_ = true;  // the selected skill starts afresh when states come back
      }
      return RequestResult::kDone;
    }
  }
  return RequestResult::kInvalid;
}

void ControlLoop::handle_skill_request() noexcept {
  if (options_.skill_requests == nullptr) return;
  PreparedRequest* request = options_.skill_requests->take();
  if (request == nullptr) return;
  ++counters_.skill_requests;
  const RequestResult result = carry_out(*request);
  const bool refused = request->action == SkillAction::kReport
                           ? request->refusal
                           : result != RequestResult::kDone && result != RequestResult::kPending;
  if (refused) ++counters_.skill_requests_refused;
  request_id_ = request->request_id;
  request_result_ = result;
  request->result = result;
  log(LogEvent::kSkillRequest, request->request_id,
      static_cast<std::int64_t>(request->action) * 16 + static_cast<std::int64_t>(result), skill_time_s_);
  options_.skill_requests->finish();
}

// answered_state: a controller step on a state received for it (not a
// hold, not the clock trigger's reuse of an older state).
void ControlLoop::record_compute_time(std::int64_t start_ns, bool answered_state) noexcept {
  const auto us = [](std::int64_t from, std::int64_t to) { return static_cast<double>(to - from) * 1e-3; };
  const bool from_arrival = answered_state && state_triggered();
  compute_us_ = us(from_arrival ? state_receive_ns_ : start_ns, cycle_.published_ns);
  compute_.add(compute_us_);
  compute_histogram_.record(compute_us_);
  if (answered_state) decode_histogram_.record(us(state_receive_ns_, state_decoded_ns_));
  step_histogram_.record(us(start_ns, cycle_.stepped_ns));
  encode_histogram_.record(us(cycle_.stepped_ns, cycle_.encoded_ns));
  publish_histogram_.record(us(cycle_.encoded_ns, cycle_.published_ns));
  if (compute_us_ > period_s_ * 1e6) {
    ++counters_.overruns;
    log(LogEvent::kOverrun, counters_.steps, 0, compute_us_);
  }
  if (from_arrival && !options_.lockstep && cycle_.published_ns - state_receive_ns_ > answer_deadline_ns_) {
    ++counters_.late_answers;
    log(LogEvent::kLateAnswer, state().seq, counters_.late_answers, compute_us_);
  }
  if (timing_ != nullptr) {
    cycle_.state_seq = answered_state ? state().seq : -1;
    cycle_.kernel_received_ns = answered_state ? state_kernel_receive_ns_ : 0;
    cycle_.received_ns = answered_state ? state_receive_ns_ : start_ns;
    cycle_.decoded_ns = answered_state ? state_decoded_ns_ : start_ns;
    cycle_.step_start_ns = start_ns;
    timing_->record(cycle_);
  }
}

void ControlLoop::publish_status(std::int64_t start_ns, bool commanded) noexcept {
  if (--status_countdown_ > 0) return;
  status_countdown_ = options_.status_every;
  fill_status(start_ns, commanded ? compute_us_ : 0.0, commanded);
  const int size = status_.encode(status_buffer_.data(), 0, static_cast<int>(status_buffer_.size()));
  ++counters_.statuses;
  if (size <= 0) return;
  options_.authenticator.sign(status_buffer_.data(), size);
  if (options_.defer_status && commanded) {
    deferred_status_size_ = size;
    return;
  }
  sink_.publish(status_channel_, status_buffer_.data(), size);
}

void ControlLoop::publish_deferred_status() noexcept {
  if (deferred_status_size_ == 0) return;
  sink_.publish(status_channel_, status_buffer_.data(), deferred_status_size_);
  deferred_status_size_ = 0;
}

void ControlLoop::step() noexcept {
  publish_deferred_status();  // never two statuses for one, never out of order
  const std::int64_t start_ns = clock_.now_ns();
  ++counters_.steps;
  output_ = nullptr;
  torque_clipped_ = false;
  bool commanded = false;

  handle_skill_request();
  const bool fresh_state = new_state_;
  const WatchdogCause cause = watchdog(start_ns);
  bool answered_state = false;
  if (leased_elsewhere_) {
    // Another controller drives the arm: neither a command nor a hold.
    watchdog_cause_ = WatchdogCause::kNone;
    set_mode(DaemonMode::kNoLease, start_ns);
    ++counters_.no_lease_steps;
    // What this loop last sent is not what the arm gets now: no ramp from it.
    have_previous_tau_ = false;
    switching_ = false;
    bad_state_pending_ = false;
    outside_pending_ = false;  // not this loop's to answer
  } else if (cause == WatchdogCause::kOutOfEnvelope) {
    envelope_hold_step(start_ns);
    commanded = true;
  } else if (cause == WatchdogCause::kNoState) {
    watchdog_cause_ = cause;
    set_mode(DaemonMode::kWaitingForState, start_ns);
    // Nothing to answer: keep the first real step's code and data warm, as
    // a running loop keeps them (warm_up() ran once, long before).
    controller_->rehearse_first_step();
  } else if (cause != WatchdogCause::kNone) {
    safe_hold_step(cause, start_ns);
    commanded = true;
  } else if (stopped_) {
    if (!state_triggered() || new_state_) {
      stopped_step(start_ns);
      commanded = true;
      answered_state = fresh_state;
    }
  } else {
    commanded = skill_step(start_ns);
    answered_state = commanded && fresh_state;
  }
  if (commanded) record_compute_time(start_ns, answered_state);
  publish_status(start_ns, commanded);
  last_step_ns_ = start_ns;
}

}  // namespace gpmpc::daemon
