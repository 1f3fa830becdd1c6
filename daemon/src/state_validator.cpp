#include "gpmpc/daemon/state_validator.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace gpmpc::daemon {

const char* to_string(RejectCause cause) noexcept {
  switch (cause) {
    case RejectCause::kNonFinite: return "non-finite values";
    case RejectCause::kJointCount: return "wrong joint count";
    case RejectCause::kSeqStale: return "stale seq";
    case RejectCause::kSeqDuplicate: return "duplicate seq";
    case RejectCause::kSeqReplayed: return "replayed seq";
    case RejectCause::kTimeJump: return "time jump";
    case RejectCause::kDecodeFailure: return "decode failure";
    case RejectCause::kUnauthenticated: return "unauthenticated";
    case RejectCause::kOtherSession: return "another arm session";
    case RejectCause::kOutOfEnvelope: return "outside the plausibility envelope";
  }
  return "unknown";
}

const char* key_of(RejectCause cause) noexcept {
  switch (cause) {
    case RejectCause::kNonFinite: return "non_finite";
    case RejectCause::kJointCount: return "joint_count";
    case RejectCause::kSeqStale: return "seq_stale";
    case RejectCause::kSeqDuplicate: return "seq_duplicate";
    case RejectCause::kSeqReplayed: return "seq_replayed";
    case RejectCause::kTimeJump: return "time_jump";
    case RejectCause::kDecodeFailure: return "decode_failure";
    case RejectCause::kUnauthenticated: return "unauthenticated";
    case RejectCause::kOtherSession: return "other_session";
    case RejectCause::kOutOfEnvelope: return "out_of_envelope";
  }
  return "unknown";
}

double wrap_angle(double angle_rad, double centre_rad) noexcept {
  constexpr double kPi = 3.141592653589793238462643383279502884;
  constexpr double kTurn = 2.0 * kPi;
  // remainder() is exact; its result lies in [−π, π], and −π goes to +π.
  double offset = std::remainder(angle_rad - centre_rad, kTurn);
  if (offset <= -kPi) offset += kTurn;
  return centre_rad + offset;
}

StateValidator::StateValidator(const StateLimits& limits, const protocol::MessageAuthenticator& authenticator)
    : limits_(limits), authenticator_(authenticator), encoded_size_(arm_state_t{}.getEncodedSize()) {}

StateVerdict StateValidator::reject(RejectCause cause) noexcept {
  last_cause_ = cause;
  ++rejected_[static_cast<std::size_t>(cause)];
  return StateVerdict::kRejected;
}

StateVerdict StateValidator::check(const void* data, int size, arm_state_t& state, std::int64_t receive_ns) noexcept {
  // A payload with trailing bytes is as suspect as a short one.
  // The MAC before anything else: a forged state costs one MAC.
  if (authenticator_.has_key() && (size != encoded_size_ || !authenticator_.verify(data, size)))
    return reject(RejectCause::kUnauthenticated);
  if (data == nullptr || size <= 0 || size > kMaxPayloadBytes) return reject(RejectCause::kDecodeFailure);
  if (state.decode(data, 0, size) != size) return reject(RejectCause::kDecodeFailure);

  for (int j = 0; j < 8; ++j)
    if (!std::isfinite(state.q[j]) || !std::isfinite(state.qd[j]) || !std::isfinite(state.tau_measured[j]))
      return reject(RejectCause::kNonFinite);
  for (int j = 0; j < 8; ++j)
    if (limits_.continuous[static_cast<std::size_t>(j)])
      state.q[j] = wrap_angle(state.q[j], limits_.wrap_centre_rad[static_cast<std::size_t>(j)]);
  for (int j = 0; j < 8; ++j)
    if (std::fabs(state.q[j]) > limits_.max_abs_position_rad || std::fabs(state.qd[j]) > limits_.max_abs_velocity_radps)
      return reject(RejectCause::kOutOfEnvelope);
  if (state.num_joints != limits_.num_joints) return reject(RejectCause::kJointCount);

  if (has_accepted_) {
    if (state.session_id != session_id_) return reject(RejectCause::kOtherSession);
    if (state.seq == last_seq_) {
      if (size == last_size_ && std::memcmp(data, last_payload_.data(), static_cast<std::size_t>(size)) == 0) {
        ++republished_;
        return StateVerdict::kRepublished;
      }
      return reject(RejectCause::kSeqDuplicate);
    }
    if (state.seq < last_seq_) {
      // Difference in double: seq values are the sender's and may be anything.
      const double behind = static_cast<double>(last_seq_) - static_cast<double>(state.seq);
      return reject(behind <= static_cast<double>(kReorderWindow) ? RejectCause::kSeqStale : RejectCause::kSeqReplayed);
    }
    // Saturated: utime and seq are the sender's and may be anything.
    const auto seq_step = static_cast<double>(saturating_difference(state.seq, last_seq_));
    const auto ahead_us = static_cast<double>(saturating_difference(state.utime, last_utime_));
    const double elapsed_us = (static_cast<double>(receive_ns) - static_cast<double>(last_receive_ns_)) * 1e-3;
    const double allowed_us =
        std::min(seq_step * limits_.period_s * 1e6, std::max(0.0, elapsed_us)) + limits_.max_time_jump_s * 1e6;
    if (ahead_us < 0.0 || ahead_us > allowed_us) return reject(RejectCause::kTimeJump);
  }

  started_session_ = !has_accepted_;
  has_accepted_ = true;
  session_id_ = state.session_id;
  last_seq_ = state.seq;
  last_utime_ = state.utime;
  last_receive_ns_ = receive_ns;
  last_size_ = size;
  std::memcpy(last_payload_.data(), data, static_cast<std::size_t>(size));
  return StateVerdict::kAccepted;
}

}  // namespace gpmpc::daemon
