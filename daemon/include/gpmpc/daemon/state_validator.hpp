// The checks every incoming arm state passes before it may reach the
// controller, counted per cause in the indices of
// controller_status_t::rejected[] (lcmtypes/README.md). A message is
// counted once, under the first check it fails; authentication comes
// first, then decoding.
//
//   unauthenticated with a bus key: the size is not an arm_state_t's or the
//                   MAC (its last 32 bytes) is wrong; nothing is decoded
//   decode failure  the payload does not decode (size, fingerprint)
//   non-finite      NaN or Inf in q, qd or tau_measured (all 8 entries)
//   out of envelope finite, but |q| > max_abs_position_rad or
//                   |qd| > max_abs_velocity_radps (all 8 entries; the angle
//                   of a continuous joint after it is taken modulo 2π into
//                   the turn around its wrap centre, which the decoded
//                   state then holds)
//   joint count     num_joints is not the arm's
//   other session   session_id is not that of the arm session followed
//                   (one whose messages were accepted since the last
//                   rearm()): a second sender, or an old recording
//   seq stale       seq below the last accepted, by at most kReorderWindow
//   seq duplicate   seq equal to the last accepted with a different payload
//                   (a byte-identical copy is a re-publish: see below)
//   seq replayed    seq below the last accepted by more than kReorderWindow:
//                   a sender restarted, or an old log played back
//   time jump       utime below the last accepted, or ahead of the last
//                   accepted utime by more than max_time_jump_s plus the
//                   lesser of Δseq · period and the receiver's own time
//                   since that state arrived: a sender that skips seq
//                   values cannot stretch the allowance beyond the time
//                   that really passed (a lock-step sender, faster than
//                   real time, still has max_time_jump_s per state)
//
// Re-publish. A lock-step simulator sends its newest state again, byte for
// byte, while it waits for the answer. Such a copy is neither new nor bad:
// it is reported as kRepublished, not counted as a rejection.
//
// New session. When the watchdog has declared the sender lost (no state
// for longer than its timeout), the next state that passes the content
// checks starts a new session whatever its seq and utime: that is how a
// restarted sender (seq from 0 again) is taken back. rearm() does this.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include <gpmpc/arm_state_t.hpp>

#include "gpmpc/lcm/message_auth.hpp"

namespace gpmpc::daemon {

enum class StateVerdict : std::int8_t {
  kAccepted,
  kRepublished,  // identical to the last accepted message
  kRejected,
};

// controller_status_t::REJECT_* indices.
enum class RejectCause : std::int8_t {
  kNonFinite = 0,
  kJointCount = 1,
  kSeqStale = 2,
  kSeqDuplicate = 3,
  kSeqReplayed = 4,
  kTimeJump = 5,
  kDecodeFailure = 6,
  kUnauthenticated = 7,
  kOtherSession = 8,
  kOutOfEnvelope = 9,
};
inline constexpr int kRejectCounters = 12;  // the size of controller_status_t::rejected
inline constexpr std::array<RejectCause, 10> kAllRejectCauses = {
    RejectCause::kNonFinite,    RejectCause::kJointCount,    RejectCause::kSeqStale,      RejectCause::kSeqDuplicate,
    RejectCause::kSeqReplayed,  RejectCause::kTimeJump,      RejectCause::kDecodeFailure, RejectCause::kUnauthenticated,
    RejectCause::kOtherSession, RejectCause::kOutOfEnvelope,
};

// In words, for logs ("stale seq").
const char* to_string(RejectCause cause) noexcept;
// As a key, for JSON ("seq_stale").
const char* key_of(RejectCause cause) noexcept;

// A content rejection says the arm's state is unusable (hold now); an order
// rejection only says this message is not newer than what was used. An
// unauthenticated message says nothing about the arm (anyone may send one):
// dropping it must not be a way to make the arm hold.
constexpr bool is_content_rejection(RejectCause c) noexcept {
  return c == RejectCause::kNonFinite || c == RejectCause::kJointCount || c == RejectCause::kDecodeFailure ||
         c == RejectCause::kOutOfEnvelope;
}

// a − b, saturated at the ends of int64: sender-chosen utime and seq
// values are anything, and their difference must still be defined (and
// exact wherever it fits).
constexpr std::int64_t saturating_difference(std::int64_t a, std::int64_t b) noexcept {
  std::int64_t d = 0;
  if (!__builtin_sub_overflow(a, b, &d)) return d;
  return b < 0 ? std::numeric_limits<std::int64_t>::max() : std::numeric_limits<std::int64_t>::min();
}

struct StateLimits {
  int num_joints = 2;
  double max_abs_position_rad = 100.0;
  double max_abs_velocity_radps = 100.0;
  double max_time_jump_s = 1.0;
  double period_s = 0.01;  // the expected utime step per seq step
  // Joints without end stops, and the centre of the turn their angle is
  // taken into, (centre − π, centre + π].
  std::array<bool, 8> continuous{};
  std::array<double, 8> wrap_centre_rad{};
};

// angle modulo 2π, in (centre − π, centre + π].
double wrap_angle(double angle_rad, double centre_rad) noexcept;

class StateValidator {
 public:
  static constexpr std::int64_t kReorderWindow = 100;  // messages
  static constexpr int kMaxPayloadBytes = 512;         // an encoded arm_state_t is 269

  // Without a key in authenticator, messages are not authenticated.
  explicit StateValidator(const StateLimits& limits, const protocol::MessageAuthenticator& authenticator = {});

  // Decodes and checks one payload into `state` (which then holds the
  // decoded message, valid only if accepted), received at receive_ns on
  // the receiver's monotonic clock. Allocation-free, noexcept.
  StateVerdict check(const void* data, int size, arm_state_t& state, std::int64_t receive_ns) noexcept;

  // The cause of the last kRejected verdict.
  RejectCause last_cause() const noexcept { return last_cause_; }
  // Whether a state has been accepted in the current session.
  bool has_accepted() const noexcept { return has_accepted_; }
  std::int64_t last_seq() const noexcept { return last_seq_; }
  std::int64_t last_utime() const noexcept { return last_utime_; }
  std::int64_t session_id() const noexcept { return session_id_; }  // of the session followed
  // True when the last accepted state started a new session (the first
  // state, or the first after rearm()).
  bool last_started_session() const noexcept { return started_session_; }

  // Forget the sequence baseline: the next content-valid state starts a new
  // session.
  void rearm() noexcept { has_accepted_ = false; }

  const std::array<std::int64_t, kRejectCounters>& rejected() const noexcept { return rejected_; }
  std::int64_t rejected(RejectCause cause) const noexcept { return rejected_[static_cast<std::size_t>(cause)]; }
  std::int64_t republished() const noexcept { return republished_; }

 private:
  StateVerdict reject(RejectCause cause) noexcept;

  StateLimits limits_;
  protocol::MessageAuthenticator authenticator_;
  int encoded_size_ = 0;  // of every arm_state_t (fixed arrays)
  bool has_accepted_ = false;
  std::int64_t session_id_ = 0;
  bool started_session_ = false;
  std::int64_t last_seq_ = -1;
  std::int64_t last_utime_ = -1;
  std::int64_t last_receive_ns_ = 0;
  int last_size_ = 0;
  std::array<unsigned char, kMaxPayloadBytes> last_payload_{};
  RejectCause last_cause_ = RejectCause::kDecodeFailure;
  std::array<std::int64_t, kRejectCounters> rejected_{};
  std::int64_t republished_ = 0;
};

}  // namespace gpmpc::daemon
