#include "message_fields.hpp"

#include <algorithm>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>
#include <gpmpc/skill_command_t.hpp>

#include "gpmpc/lcm/checked_decode.hpp"

namespace gpmpc::tools {
namespace {

// Appends fields in .lcm order; the helpers keep the per-type lists short.
class FieldList {
 public:
  explicit FieldList(std::vector<Field>& fields) : fields_(fields) {}

  void integer(const char* name, std::int64_t value) {
    Field& f = add(name, Field::Kind::kInteger, false);
    f.integers.push_back(value);
  }
  void real(const char* name, double value) {
    Field& f = add(name, Field::Kind::kReal, false);
    f.reals.push_back(value);
  }
  void text(const char* name, const std::string& value) { add(name, Field::Kind::kText, false).text = value; }
  void mac(const std::uint8_t (&value)[protocol::kMacBytes]) {
    Field& f = add("mac", Field::Kind::kMac, false);
    std::copy(std::begin(value), std::end(value), f.mac.begin());
  }

  // An array of N entries; with a count field, only the first `count`
  // (clamped to 0..N) are live.
  template <class T, std::size_t N>
  void integers(const char* name, const T (&values)[N]) {
    Field& f = add(name, Field::Kind::kInteger, true);
    f.integers.assign(std::begin(values), std::end(values));
    f.live_entries = N;
  }
  template <std::size_t N>
  void reals(const char* name, const double (&values)[N], const char* count_field, std::int64_t count) {
    Field& f = add(name, Field::Kind::kReal, true);
    f.reals.assign(std::begin(values), std::end(values));
    f.live_entries = static_cast<std::size_t>(std::clamp<std::int64_t>(count, 0, static_cast<std::int64_t>(N)));
    f.count_field = count_field;
  }

 private:
  Field& add(const char* name, Field::Kind kind, bool array) {
    Field& f = fields_.emplace_back();
    f.name = name;
    f.kind = kind;
    f.array = array;
    return f;
  }

  std::vector<Field>& fields_;
};

void list_fields(const arm_state_t& m, FieldList& out) {
  out.integer("utime", m.utime);
  out.integer("seq", m.seq);
  out.integer("num_joints", m.num_joints);
  out.reals("q", m.q, "num_joints", m.num_joints);
  out.reals("qd", m.qd, "num_joints", m.num_joints);
  out.reals("tau_measured", m.tau_measured, "num_joints", m.num_joints);
  out.integer("flags", m.flags);
  out.integer("session_id", m.session_id);
  out.integer("lease_session_id", m.lease_session_id);
  out.mac(m.mac);
}

void list_fields(const arm_command_t& m, FieldList& out) {
  out.integer("utime", m.utime);
  out.integer("seq", m.seq);
  out.integer("state_seq", m.state_seq);
  out.integer("state_utime", m.state_utime);
  out.integer("num_joints", m.num_joints);
  out.reals("tau", m.tau, "num_joints", m.num_joints);
  out.integer("mode", m.mode);
  out.integer("flags", m.flags);
  out.integer("session_id", m.session_id);
  out.integer("state_session_id", m.state_session_id);
  out.mac(m.mac);
}

void list_fields(const controller_status_t& m, FieldList& out) {
  out.integer("utime", m.utime);
  out.integer("seq", m.seq);
  out.integer("state_seq", m.state_seq);
  out.integer("state_utime", m.state_utime);
  out.integer("mode", m.mode);
  out.integer("qp_status", m.qp_status);
  out.integer("qp_iterations", m.qp_iterations);
  out.integer("active_set_size", m.active_set_size);
  out.integer("flags", m.flags);
  out.integer("step_count", m.step_count);
  out.real("step_time_us", m.step_time_us);
  out.integer("compute_window_steps", m.compute_window_steps);
  out.real("step_time_p50_us", m.step_time_p50_us);
  out.real("step_time_p99_us", m.step_time_p99_us);
  out.real("step_time_max_us", m.step_time_max_us);
  out.integer("deadline_misses", m.deadline_misses);
  out.integers("rejected", m.rejected);
  out.integer("num_tracked", m.num_tracked);
  out.reals("tracking_error", m.tracking_error, "num_tracked", m.num_tracked);
  out.reals("gp_mean", m.gp_mean, "num_tracked", m.num_tracked);
  out.reals("gp_std", m.gp_std, "num_tracked", m.num_tracked);
  out.real("skill_time_s", m.skill_time_s);
  out.integer("session_id", m.session_id);
  out.text("active_skill", m.active_skill);
  out.real("skill_progress", m.skill_progress);
  out.integer("loaded_skills", m.loaded_skills);
  out.integer("request_id", m.request_id);
  out.integer("request_result", m.request_result);
  out.integer("requests_refused", m.requests_refused);
  out.integer("skill_switches", m.skill_switches);
  out.integers("adaptive", m.adaptive);
  out.mac(m.mac);
}

void list_fields(const skill_command_t& m, FieldList& out) {
  out.integer("utime", m.utime);
  out.integer("seq", m.seq);
  out.integer("request_id", m.request_id);
  out.integer("action", m.action);
  out.text("skill", m.skill);
  out.text("path", m.path);
  out.mac(m.mac);
}

std::uint64_t read_fingerprint(const std::uint8_t* bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value = (value << 8) | bytes[i];  // LCM writes it big-endian
  return value;
}

template <class Message>
bool decode_as(const std::uint8_t* bytes, int size, std::uint64_t fingerprint, DecodedMessage& out) {
  if (fingerprint != static_cast<std::uint64_t>(Message::getHash())) return false;
  out.type = Message::getTypeName();
  Message m{};
  if (!protocol::strings_well_formed(m, bytes, size)) {
    out.outcome = DecodedMessage::Outcome::kDecodeFailed;
    out.error = std::to_string(size) + " bytes do not decode as " + out.type +
                " (a string length is below 1 or runs past the payload)";
    return true;
  }
  const int decoded = protocol::checked_decode(m, bytes, size);
  if (decoded < 0) {
    out.outcome = DecodedMessage::Outcome::kDecodeFailed;
    out.error = std::to_string(size) + " bytes do not decode as " + out.type + " (truncated or malformed)";
  } else if (decoded != size) {
    out.outcome = DecodedMessage::Outcome::kDecodeFailed;
    out.error = std::to_string(size) + " bytes do not decode as " + out.type + ": " + std::to_string(size - decoded) +
                " bytes follow its " + std::to_string(decoded);
  } else {
    out.outcome = DecodedMessage::Outcome::kDecoded;
    FieldList list(out.fields);
    list_fields(m, list);
  }
  return true;
}

}  // namespace

bool DecodedMessage::mac_is_zero() const {
  for (const Field& f : fields) {
    if (f.kind == Field::Kind::kMac) {
      return std::all_of(f.mac.begin(), f.mac.end(), [](std::uint8_t b) { return b == 0; });
    }
  }
  return true;
}

const std::vector<std::string>& gpmpc_type_names() {
  static const std::vector<std::string> names = {arm_state_t::getTypeName(), arm_command_t::getTypeName(),
                                                 controller_status_t::getTypeName(), skill_command_t::getTypeName()};
  return names;
}

DecodedMessage decode_gpmpc_message(const void* data, int size) {
  DecodedMessage out;
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  if (bytes == nullptr || size < 8) {
    out.error = "shorter than a fingerprint";
    return out;
  }
  out.fingerprint = read_fingerprint(bytes);
  if (decode_as<arm_state_t>(bytes, size, out.fingerprint, out) ||
      decode_as<arm_command_t>(bytes, size, out.fingerprint, out) ||
      decode_as<controller_status_t>(bytes, size, out.fingerprint, out) ||
      decode_as<skill_command_t>(bytes, size, out.fingerprint, out)) {
    return out;
  }
  out.error = "no gpmpc type has its fingerprint";
  return out;
}

}  // namespace gpmpc::tools
