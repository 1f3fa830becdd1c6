// The daemon's control loop logic, without sockets or clocks of its own:
// raw state payloads in (on_state_message), one control step per call
// (step), encoded command and status payloads out through a MessageSink.
// run_loop.hpp wires it to LCM and the monotonic clock; the tests drive it
// with fake payloads, a ManualClock and a recording sink.
//
// Modes (controller_status_t::MODE_*):
//   waiting for state   no state accepted yet: status only, no command
//   running skill       skill time from 0 at the first accepted state
//   holding final pose  skill time past duration_s: the controller keeps
//                       stepping; the GPs hold their end values
//   safe hold           the watchdog tripped: tau = g_model(q) − K_d q̇ from
//                       the last accepted state, clipped to the torque
//                       limits; FLAG_STATE_TIMEOUT when the state is stale
//                       or missing
//                       A state outside the plausibility envelope (finite,
//                       but |q| or |q̇| beyond the limits) is answered
//                       itself, with a model-free damping τ = −K_d q̇ clipped
//                       to the torque limits (FLAG_OUT_OF_ENVELOPE): the arm
//                       applies it, and the loop resumes when states come
//                       back inside
//   no lease            the arm's states name another controller session as
//                       its lease holder: status only, no command (a second
//                       daemon does not fight the first); when the lease is
//                       free again the next state starts a new session
//   stopped             a skill request stopped the skill: tau = g_model(q)
//                       − K_d q̇ + K_p (q_stop − q) from each state, q_stop
//                       the pose at the first stopped step; the skill clock
//                       still; a start request runs a skill again from its
//                       beginning
//
// Skills (LoopOptions::skill_requests, skill_requests.hpp). The loop holds
// up to kMaxLoadedSkills trained controllers, the start-up one first, and
// runs one: the active skill. At the start of a step it carries out the
// request the skill service has prepared, if any: adding a loaded skill,
// starting one (from its beginning, from the arm's current state), stopping,
// selecting another. A change of what commands the arm (a start, a switch,
// a stop) is rate limited: until the new law's torque is within
// switch_torque_step_nm of the last command on every joint, each step's
// command moves at most that far from the one before (a bound on the
// torque change at a switch). Watchdog holds are never rate limited.
// The watchdog judges the last accepted state by its local receive time
// (the kernel's stamp where the socket gives one): older than
// state_timeout_periods − ½ control periods → safe hold (stale); a state
// already that old when the loop handles it (queued while the loop was
// paused) is never controlled from, and a state that comes after a longer
// gap resumes the skill as after a trip; any content rejection (decode, non-finite or absurd, joint
// count) since the last step → safe hold (bad state) for that step, even
// if a valid state followed it. Valid states resume the skill where its
// clock stopped, with the controller's warm start and disturbance estimate
// reset. With a bus key (LoopOptions::authenticator) every command and
// status is signed, and unauthenticated states are dropped uncounted by
// the watchdog: a forger can neither steer nor hold the arm.
//
// Triggers (LoopOptions::trigger):
//   state (default)  a controller step per new accepted state, as soon as
//                    it arrives; step() without one only runs the watchdog
//                    and publishes status (plus the hold command in safe
//                    hold). Skill time from the state's utime:
//                    t = t_session_start + (utime − first utime of the
//                    session) · 1e-6, so that the skill follows the arm's
//                    clock and a run is the same in real time as in
//                    lock-step; a restarted sender continues the skill
//                    clock. With lockstep set (a sender that waits for each
//                    answer), a re-published copy of the last state is
//                    answered again with the last command, without
//                    stepping, no answer deadline applies, and the state
//                    is stale after lockstep_timeout_s of wall time.
//   clock            a controller step every call (a periodic timer) on the
//                    newest accepted state; skill time is the loop clock's
//                    elapsed time, counted only while running or holding
//                    the final pose. For a sender faster than the control
//                    rate.
// A state accepted while another still waits for its step replaces it (the
// newest wins; LoopCounters::superseded_states counts the replaced ones).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>

#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/daemon/clock.hpp"
#include "gpmpc/daemon/compute_statistics.hpp"
#include "gpmpc/daemon/cycle_timing.hpp"
#include "gpmpc/lcm/protocol.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/core/timing/latency_histogram.hpp"
#include "gpmpc/daemon/log_ring.hpp"
#include "gpmpc/daemon/skill_requests.hpp"
#include "gpmpc/daemon/state_validator.hpp"
#include "gpmpc/lcm/message_auth.hpp"

namespace gpmpc::daemon {

inline constexpr int kMessageJoints = protocol::kMaxJoints;
inline constexpr int kMessageTracked = protocol::kMaxTrackedOutputs;
static_assert(sizeof(arm_state_t::q) / sizeof(double) == kMessageJoints, "arm_state_t's joint capacity");
static_assert(sizeof(arm_command_t::tau) / sizeof(double) == kMessageJoints, "arm_command_t's joint capacity");
static_assert(sizeof(controller_status_t::gp_mean) / sizeof(double) == kMessageTracked,
              "controller_status_t's outputs");

enum class DaemonMode : std::int32_t {
  kWaitingForState = controller_status_t::MODE_WAITING_FOR_STATE,
  kRunningSkill = controller_status_t::MODE_RUNNING_SKILL,
  kHoldingFinalPose = controller_status_t::MODE_HOLDING_FINAL_POSE,
  kSafeHold = controller_status_t::MODE_SAFE_HOLD,
  kNoLease = controller_status_t::MODE_NO_LEASE,
  kStopped = controller_status_t::MODE_STOPPED,
};

const char* to_string(DaemonMode mode) noexcept;

// Where encoded messages go. publish() must not allocate or throw.
class MessageSink {
 public:
  virtual ~MessageSink() = default;
  virtual void publish(const std::string& channel, const void* data, int size) noexcept = 0;
};

enum class Trigger : std::int8_t { kState, kClock };

const char* to_string(Trigger trigger) noexcept;

struct LoopOptions {
  Trigger trigger = Trigger::kState;
  bool lockstep = false;  // a lock-step sender (requires the state trigger)
  // Lock-step: the watchdog's limit, wall seconds since the last accepted
  // state. No arm time passes while a lock-step sender waits for its
  // answer, so state_timeout_periods would only measure how busy the
  // machine is: a starved simulator would get holds where the in-process
  // run has none. This limit only tells a sender that has gone.
  double lockstep_timeout_s = 2.0;
  int status_every = 1;   // publish status every N steps (N >= 1)
  bool realtime = false;  // reported in FLAG_REALTIME
  // State trigger, not lock-step: an answer published later than this after
  // its state arrived is a missed deadline (LoopCounters::late_answers).
  // One simulator substep: a later answer acts a substep later than the
  // delay model assumes (sim/README.md).
  double answer_deadline_s = 1e-3;
  // The status of a commanded step is encoded at once but published by
  // publish_deferred_status() (or the next step()): with the loop and the
  // simulator on one CPU, a message published right after the command
  // delays the command's delivery (measured: 62 against 36 us, p50).
  bool defer_status = false;
  // >= 0: the skill starts again from its beginning this long (skill time)
  // after it ends, from wherever the arm is, forever (soak runs); < 0: it
  // ends in its final pose.
  double repeat_after_s = -1.0;
  // Signs every command and status and authenticates every state; no key:
  // a trusted bus.
  protocol::MessageAuthenticator authenticator;
  // This controller session's id (commands and status); 0: a fresh random one.
  std::int64_t session_id = 0;
  // Run-time skill requests from the skill service; null: none (the
  // start-up skill only).
  SkillMailbox* skill_requests = nullptr;
  // At a start, a switch or a stop: the most each joint's command may move
  // per step until the new law's torque is reached, N·m (> 0).
  double switch_torque_step_nm = 2.0;
  // Start stopped: hold the arm where it is until a start request (the
  // start-up skill does not run by itself).
  bool start_stopped = false;
  // Stopped: the stiffness that holds the arm at the pose where it stopped,
  // N·m/rad per joint (with K_d of [run] hold_damping_nms and the model's
  // gravity): the damped hold alone lets the arm drift by the model's
  // gravity error. Keep K_p Δt² well below the smallest joint inertia.
  double stop_stiffness_nm_per_rad = 50.0;
};

// Counters for the shutdown summary.
struct LoopCounters {
  std::int64_t steps = 0;                // step() calls
  std::int64_t controller_steps = 0;     // QP steps (running or holding the final pose)
  std::int64_t hold_steps = 0;           // safe-hold steps
  std::int64_t envelope_hold_steps = 0;  // of which answering a state outside the envelope
  std::int64_t commands = 0;
  std::int64_t statuses = 0;
  std::int64_t republished_answers = 0;
  std::int64_t sessions = 0;  // accepted-state sessions (1 + sender restarts)
  std::int64_t watchdog_trips = 0;
  std::int64_t overruns = 0;               // steps whose compute time exceeded the period
  std::int64_t missed_release_points = 0;  // clock trigger
  std::int64_t late_answers = 0;           // state trigger: past answer_deadline_s
  std::int64_t superseded_states = 0;      // accepted, replaced by a newer one before a step used it
  std::int64_t qp_not_optimal = 0;
  std::int64_t repetitions = 0;              // skill restarts (LoopOptions::repeat_after_s)
  std::int64_t no_lease_steps = 0;           // steps in no lease
  std::int64_t states_leased_elsewhere = 0;  // valid states naming another lease holder
  std::int64_t lease_releases = 0;           // release_lease() sent one (not in commands)
  std::int64_t stale_on_arrival = 0;         // valid states older than the watchdog's limit when handled
  std::int64_t skill_requests = 0;           // requests the skill service handed over, refusals included
  std::int64_t skill_requests_refused = 0;   // of which refused (by the service or the loop)
  std::int64_t skill_switches = 0;           // starts, switches and stops carried out
  std::int64_t switch_limited_steps = 0;     // commands the switch rate limit moved
  std::int64_t stopped_steps = 0;            // steps in stopped
};

// The largest change of a joint's command from one commanded step to the
// next, N·m: at ordinary steps (the skill's controller, both steps), and at
// the steps of a switch's transition (what the rate limit bounds).
struct TorqueStepStatistics {
  double max_ordinary_nm = 0.0;
  double max_at_switch_nm = 0.0;
  std::int64_t ordinary_steps = 0;
  std::int64_t switch_steps = 0;
};

class ControlLoop {
 public:
  // log and timing may be null.
  ControlLoop(const setup::SystemConfig& config, std::unique_ptr<core::SkillController> controller, MessageSink& sink,
              const Clock& clock, const LoopOptions& options, LogRing* log = nullptr, CycleTimingLog* timing = nullptr);

  // The controller's warm-up (SkillController::warm_up: every path of the
  // step from the start state, then reset) and a full encode, so that every
  // lazy initialisation happens before the loop. Nothing is published.
  void warm_up();

  // A raw payload from the state channel, received now; kernel_receive_ns
  // is the socket's receive stamp on the loop's clock, when the receive
  // path has one (0: none). Allocation-free.
  void on_state_message(const void* data, int size, std::int64_t kernel_receive_ns = 0) noexcept;

  // One control step (see the header comment). Allocation-free, noexcept.
  void step() noexcept;

  // A state has arrived that the next step answers: an accepted one, or
  // one outside the envelope.
  bool has_new_state() const noexcept { return new_state_ || outside_pending_; }

  // State trigger: when step() must run if no new state arrives first, on
  // the loop's clock: the watchdog's limit while states come, else one
  // period after the last step (waiting, safe hold).
  std::int64_t next_watchdog_ns() const noexcept;

  // LoopOptions::defer_status: publishes the status the last step encoded,
  // if it is still waiting. Allocation-free.
  void publish_deferred_status() noexcept;
  bool has_deferred_status() const noexcept { return deferred_status_size_ > 0; }

  // The timer's missed release points, reported in the status.
  void add_missed_release_points(std::int64_t n) noexcept;

  // At shutdown: gives the arm's lease up (a command with
  // FLAG_RELEASE_LEASE answering the newest state, hold torque), so that
  // another controller may take the arm at once. Does nothing when no
  // command was ever sent or another session holds the lease.
  void release_lease() noexcept;

  std::int64_t session_id() const noexcept { return session_id_; }
  // The lease holder the newest state named, when it is another session; 0 otherwise.
  std::int64_t lease_holder_elsewhere() const noexcept { return leased_elsewhere_ ? lease_holder_ : 0; }

  DaemonMode mode() const noexcept { return mode_; }
  double skill_time_s() const noexcept { return skill_time_s_; }
  double duration_s() const noexcept { return controller_->spec().duration_s; }
  double period_s() const noexcept { return period_s_; }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  const arm_command_t& last_command() const noexcept { return command_; }
  const controller_status_t& last_status() const noexcept { return status_; }
  const StateValidator& validator() const noexcept { return validator_; }
  const LoopCounters& counters() const noexcept { return counters_; }
  const ComputeStatistics& compute_statistics() const noexcept { return compute_; }
  // Every commanded step's compute time over the whole run (percentiles at
  // shutdown): state trigger, from the state's arrival to the command's
  // publish; clock trigger (and holds), from the step's start.
  const core::LatencyHistogram& compute_histogram() const noexcept { return compute_histogram_; }
  // Its parts, per commanded step: decode and validation of the state
  // (controller steps only), the controller step or hold law, the encode,
  // LCM's publish.
  const core::LatencyHistogram& decode_histogram() const noexcept { return decode_histogram_; }
  const core::LatencyHistogram& step_histogram() const noexcept { return step_histogram_; }
  const core::LatencyHistogram& encode_histogram() const noexcept { return encode_histogram_; }
  const core::LatencyHistogram& publish_histogram() const noexcept { return publish_histogram_; }
  // The active skill's controller.
  const core::SkillController& controller() const noexcept { return *controller_; }
  std::string_view active_skill() const noexcept { return skills_[static_cast<std::size_t>(active_)].name.view(); }
  int loaded_skills() const noexcept { return loaded_; }
  bool switching() const noexcept { return switching_; }
  // Stopped: the pose the arm is held at.
  const Eigen::VectorXd& stop_pose() const noexcept { return stop_pose_; }
  const TorqueStepStatistics& torque_steps() const noexcept { return torque_steps_; }

 private:
  struct SkillSlot {
    SkillName name;
    std::unique_ptr<core::SkillController> controller;
  };

  static constexpr int kPartHistogramUs = 20000;  // longer parts share the overflow bin

  WatchdogCause watchdog(std::int64_t now_ns) const noexcept;
  void set_mode(DaemonMode mode, std::int64_t now_ns) noexcept;
  // step(), by mode.
  void safe_hold_step(WatchdogCause cause, std::int64_t start_ns) noexcept;
  void envelope_hold_step(std::int64_t start_ns) noexcept;
  bool skill_step(std::int64_t start_ns) noexcept;
  void advance_skill_time(std::int64_t start_ns) noexcept;
  // A new session of the state trigger's skill clock (utime of its first state).
  void restart_skill_clock(std::int64_t first_utime) noexcept;
  void record_compute_time(std::int64_t start_ns, bool answered_state) noexcept;
  void publish_status(std::int64_t start_ns, bool commanded) noexcept;
  void run_controller() noexcept;
  void hold_torque() noexcept;
  // Answers state() unless `answered` names another state.
  struct AnsweredState {
    std::int64_t seq, utime, session_id;
  };
  void publish_command(std::int64_t now_ns, std::int32_t extra_flags = 0,
                       const AnsweredState* answered = nullptr) noexcept;
  bool state_triggered() const noexcept { return options_.trigger == Trigger::kState; }
  void fill_status(std::int64_t now_ns, double compute_us, bool stepped) noexcept;
  void log(LogEvent event, std::int64_t a, std::int64_t b, double x) noexcept;
  // Skill requests (at the start of a step).
  void handle_skill_request() noexcept;
  RequestResult carry_out(PreparedRequest& request) noexcept;
  int find_skill(const SkillName& name) const noexcept;
  void activate(int index) noexcept;
  void begin_transition() noexcept;
  void stopped_step(std::int64_t start_ns) noexcept;
  // The switch rate limit on tau_, and the torque step statistics.
  void limit_switch_torque(bool ordinary) noexcept;

  std::array<SkillSlot, kMaxLoadedSkills> skills_;
  int loaded_ = 1;
  int active_ = 0;
  core::SkillController* controller_ = nullptr;  // skills_[active_]'s
  MessageSink& sink_;
  const Clock& clock_;
  LoopOptions options_;
  LogRing* log_;
  CycleTimingLog* timing_;
  setup::RunConfig run_;
  std::string command_channel_, status_channel_;
  int nq_, ny_;
  double period_s_;
  std::int64_t period_ns_;
  std::int64_t timeout_ns_;
  std::int64_t answer_deadline_ns_;
  Eigen::VectorXd tau_min_, tau_max_;  // nq, N·m

  StateValidator validator_;
  // Decoded in place, never copied: the validator decodes into the slot
  // that is not the last accepted state, and acceptance flips the index.
  std::array<arm_state_t, 2> states_{};
  int accepted_slot_ = 0;
  arm_state_t& incoming() noexcept { return states_[static_cast<std::size_t>(1 - accepted_slot_)]; }
  const arm_state_t& state() const noexcept { return states_[static_cast<std::size_t>(accepted_slot_)]; }
  std::int64_t state_receive_ns_ = 0;  // of the last accepted state, its handler's entry
  std::int64_t state_arrival_ns_ = 0;  // its arrival: the kernel's stamp, else the handler's entry
  bool reset_on_resume_ = false;       // a gap the watchdog did not see: the next step resets the controller
  std::int64_t state_decoded_ns_ = 0;
  std::int64_t state_kernel_receive_ns_ = 0;  // its datagram's kernel stamp (0: none)
  bool have_state_ = false;                   // a state has ever been accepted
  bool new_state_ = false;
  bool bad_state_pending_ = false;  // a content rejection since the last step
  // The newest state outside the envelope, when it arrived after the last
  // accepted one and no step has answered it yet.
  bool outside_pending_ = false;
  AnsweredState outside_{};
  std::array<double, kMessageJoints> outside_qd_{};

  std::int64_t session_id_ = 0;
  bool leased_elsewhere_ = false;  // the newest valid state names another lease holder
  std::int64_t lease_holder_ = 0;

  // Session bookkeeping for skill time from utime (state trigger).
  double session_start_skill_s_ = 0.0;
  std::int64_t session_first_utime_ = 0;

  DaemonMode mode_ = DaemonMode::kWaitingForState;
  bool skill_started_ = false;
  double skill_time_s_ = 0.0;
  std::int64_t last_step_ns_ = 0;
  bool clock_running_ = false;  // the previous step advanced the skill (clock trigger)
  core::QpStatus last_qp_status_ = core::QpStatus::kOptimal;
  WatchdogCause watchdog_cause_ = WatchdogCause::kNone;

  Eigen::VectorXd tau_, gravity_;                  // nq
  const core::SkillStepOutput* output_ = nullptr;  // of this step, or null
  double compute_us_ = 0.0;                        // state in to command out, this step
  CycleTiming cycle_{};                            // this step's timestamps
  bool torque_clipped_ = false;
  int status_countdown_ = 0;

  // Skill requests: the newest one's id and result, for the status.
  std::int64_t request_id_ = -1;
  RequestResult request_result_ = RequestResult::kNone;
  bool stopped_ = false;                       // a stop request holds the arm until a start
  bool restart_skill_ = false;                 // the next skill step starts the active skill from its beginning
  bool switching_ = false;                     // the switch rate limit applies
  bool have_previous_tau_ = false;             // this loop's last command is what the arm applies
  std::int64_t transition_limited_steps_ = 0;  // of the current switch
  double transition_largest_nm_ = 0.0;
  Eigen::VectorXd previous_tau_;  // nq, the last command's torque
  Eigen::VectorXd stop_pose_;     // nq, where the arm stopped
  TorqueStepStatistics torque_steps_;

  arm_command_t command_{};
  controller_status_t status_{};
  std::vector<unsigned char> command_buffer_, status_buffer_;  // sized once
  int command_size_ = 0;
  int deferred_status_size_ = 0;

  ComputeStatistics compute_;
  core::LatencyHistogram compute_histogram_;
  core::LatencyHistogram decode_histogram_{kPartHistogramUs}, step_histogram_{kPartHistogramUs},
      encode_histogram_{kPartHistogramUs}, publish_histogram_{kPartHistogramUs};
  LoopCounters counters_;
};

}  // namespace gpmpc::daemon
