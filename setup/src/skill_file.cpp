#include "gpmpc/setup/skill_file.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <utility>

#include <xxhash.h>

#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/setup/skill_from_demonstrations.hpp"

namespace gpmpc::setup {
namespace {

namespace fs = std::filesystem;

#if !defined(__BYTE_ORDER__) || (__BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__ && __BYTE_ORDER__ != __ORDER_BIG_ENDIAN__)
#error "skill files need to know the byte order"
#endif
constexpr bool kLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

// The payload writes every field of these types by name (put() below); a
// field added to one of them must be written and read too, with the next
// kSkillFileFormatVersion. The sizes are those of x86-64 with libstdc++
// and Eigen's 16-byte alignment (the default build), where they catch such
// an addition at compile time.
#if defined(__x86_64__) && defined(__GLIBCXX__) && EIGEN_MAX_STATIC_ALIGN_BYTES == 16
static_assert(sizeof(core::SkillSpec) == 1680, "SkillSpec changed: write the new field into skill files");
static_assert(sizeof(core::ParameterEstimatorSettings) == 120,
              "ParameterEstimatorSettings changed: write the new field into skill files");
static_assert(sizeof(core::OutputSpec) == 160, "OutputSpec changed: write the new field into skill files");
static_assert(sizeof(core::GpSettings) == 32, "GpSettings changed: write the new field into skill files");
static_assert(sizeof(core::QpSettings) == 64, "QpSettings changed: write the new field into skill files");
static_assert(sizeof(core::ArmModel) == 1072, "ArmModel changed: write the new field into skill files");
static_assert(sizeof(core::JointChain) == 264, "JointChain changed: write the new field into skill files");
static_assert(sizeof(core::ChainJoint) == 336, "ChainJoint changed: write the new field into skill files");
static_assert(sizeof(core::PlanarTwoLinkParameters) == 72,
              "PlanarTwoLinkParameters changed: write the new field into skill files");
#endif

[[noreturn]] void fail(const std::string& path, const std::string& reason) {
  throw SkillFileError("skill file " + path + ": " + reason);
}

// A payload that does not parse: caught by read_skill_file, which names
// the file.
struct ParseError {
  std::string what;
};

template <typename... Parts>
[[noreturn]] void parse_fail(const Parts&... parts) {
  std::ostringstream message;
  message.precision(17);
  (message << ... << parts);
  throw ParseError{message.str()};
}

std::string hex64(std::uint64_t value) {
  static const char digits[] = "0123456789abcdef";
  std::string text(16, '0');
  for (int i = 15; i >= 0; --i, value >>= 4) text[static_cast<std::size_t>(i)] = digits[value & 0xf];
  return text;
}

// Maps the pages of a large block about to be written in one call
// (MADV_POPULATE_WRITE) rather than one page fault each: a LASA skill's
// schedules are about 17 000 pages, which fault at about 10 us each on a
// virtual machine. A hint only: where the kernel does not have it, the
// pages fault as usual.
void populate(void* data, std::size_t bytes) noexcept {
  constexpr std::size_t kPopulateFrom = std::size_t{1} << 20;
  if (data == nullptr || bytes < kPopulateFrom) return;
  const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  const auto start = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (start + page - 1) / page * page;
  const std::uintptr_t end = (start + bytes) / page * page;
#ifdef MADV_POPULATE_WRITE
  if (end > first) (void)::madvise(reinterpret_cast<void*>(first), end - first, MADV_POPULATE_WRITE);
#else
  (void)first;
  (void)end;
#endif
}

std::uint64_t bits_of(double value) {
  std::uint64_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  return bits;
}

// The little-endian double at b.
double double_at(const unsigned char* b) {
  std::uint64_t bits = 0;
  if constexpr (kLittleEndian) {
    std::memcpy(&bits, b, sizeof bits);
  } else {
    for (int i = 7; i >= 0; --i) bits = (bits << 8) | b[i];
  }
  double value;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

// A skill that cannot be written as it is; write_skill_file names the file.
struct EncodeError {
  std::string what;
};

// ---------------------------------------------------------------- encoding

// Little-endian, doubles as their IEEE-754 bits. Sections are a 4-byte
// tag and a u64 length, then their body.
class Writer {
 public:
  void u8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void boolean(bool v) { u8(v ? 1 : 0); }
  void u32(std::uint32_t v) {
    for (int i = 0; i < 4; ++i) u8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void i32(int v) { u32(static_cast<std::uint32_t>(v)); }
  void u64(std::uint64_t v) {
    for (int i = 0; i < 8; ++i) u8(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void f64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  void str(const std::string& s) {
    u64(s.size());
    out_.append(s);
  }
  void f64s(const double* values, std::size_t n) {
    u64(n);
    if constexpr (kLittleEndian) {
      out_.append(reinterpret_cast<const char*>(values), n * sizeof(double));
    } else {
      for (std::size_t i = 0; i < n; ++i) f64(values[i]);
    }
  }
  void f64s(const std::vector<double>& v) { f64s(v.data(), v.size()); }
  template <typename Derived>
  void matrix(const Eigen::MatrixBase<Derived>& m) {  // fixed size, column-major, no count
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r) f64(m(r, c));
  }
  void ints(const std::vector<int>& v) {
    u64(v.size());
    for (int x : v) i32(x);
  }

  void begin(const char (&tag)[5]) {
    out_.append(tag, 4);
    section_start_ = out_.size();
    u64(0);
  }
  void end() {
    const std::uint64_t length = out_.size() - section_start_ - 8;
    for (int i = 0; i < 8; ++i)
      out_[section_start_ + static_cast<std::size_t>(i)] = static_cast<char>(length >> (8 * i));
  }

  std::string& bytes() noexcept { return out_; }

 private:
  std::string out_;
  std::size_t section_start_ = 0;
};

class Reader {
 public:
  Reader(const unsigned char* data, std::size_t size) : p_(data), left_(size) {}

  std::uint8_t u8() { return take(1)[0]; }
  bool boolean() {
    const std::uint8_t v = u8();
    if (v > 1) parse_fail("a flag holds ", static_cast<int>(v), ", not 0 or 1");
    return v == 1;
  }
  std::uint32_t u32() {
    const unsigned char* b = take(4);
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | b[i];
    return v;
  }
  int i32() { return static_cast<int>(u32()); }
  std::uint64_t u64() {
    const unsigned char* b = take(8);
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | b[i];
    return v;
  }
  double f64() {
    const std::uint64_t bits = u64();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  std::string str() {
    const std::uint64_t n = count(1, "a text");
    const unsigned char* b = take(static_cast<std::size_t>(n));
    return std::string(reinterpret_cast<const char*>(b), static_cast<std::size_t>(n));
  }
  std::vector<double> f64s() {
    const std::size_t n = static_cast<std::size_t>(count(sizeof(double), "an array"));
    const unsigned char* b = take(n * sizeof(double));
    // Filled as copied, not zeroed first: the schedules are most of a
    // file, and their pages are touched once this way.
    std::vector<double> v;
    v.reserve(n);
    populate(v.data(), n * sizeof(double));
    for (std::size_t i = 0; i < n; ++i, b += sizeof(double)) v.push_back(double_at(b));
    return v;
  }
  template <typename Derived>
  void matrix(Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r) m(r, c) = f64();
  }
  std::vector<int> ints() {
    std::vector<int> v(static_cast<std::size_t>(count(4, "a list")));
    for (int& x : v) x = i32();
    return v;
  }
  // An element count, checked against the bytes left (each element takes
  // at least element_bytes).
  std::uint64_t count(std::size_t element_bytes, const char* what) {
    const std::uint64_t n = u64();
    if (n > left_ / element_bytes)
      parse_fail(what, " of ", n, " elements runs past the end of its section (", left_, " bytes left)");
    return n;
  }
  template <typename Enum>
  Enum enumeration(int count_of_values, const char* what) {
    const std::uint8_t v = u8();
    if (v >= count_of_values) parse_fail("unknown ", what, " ", static_cast<int>(v));
    return static_cast<Enum>(v);
  }

  // The next section, which must carry `tag`; its body as a reader of its own.
  Reader section(const char (&tag)[5]) {
    if (left_ < 12) parse_fail("section ", tag, " is missing: the payload ends");
    if (std::memcmp(p_, tag, 4) != 0)
      parse_fail("expected section ", tag, ", found '", std::string(reinterpret_cast<const char*>(p_), 4), "'");
    take(4);
    const std::uint64_t length = u64();
    if (length > left_) parse_fail("section ", tag, " claims ", length, " bytes, ", left_, " are left");
    Reader body(p_, static_cast<std::size_t>(length));
    take(static_cast<std::size_t>(length));
    return body;
  }
  // The next n bytes, as they are.
  const unsigned char* bytes(std::size_t n) { return take(n); }
  void expect_end(const char* what) const {
    if (left_ != 0) parse_fail(what, " has ", left_, " bytes left over");
  }

 private:
  const unsigned char* take(std::size_t n) {
    if (n > left_) parse_fail("the data ends ", n - left_, " bytes early");
    const unsigned char* b = p_;
    p_ += n;
    left_ -= n;
    return b;
  }
  const unsigned char* p_;
  std::size_t left_;
};

// ------------------------------------------------------------ the skill

void put(Writer& w, const core::LinkInertial& link) {
  w.f64(link.mass_kg);
  w.matrix(link.com_m);
  w.matrix(link.inertia_com_kgm2);
}
void get(Reader& r, core::LinkInertial& link) {
  link.mass_kg = r.f64();
  r.matrix(link.com_m);
  r.matrix(link.inertia_com_kgm2);
}

void put(Writer& w, const core::PlanarTwoLinkParameters& p) {
  for (double v : {p.link1_length_m, p.link2_length_m, p.link1_mass_kg, p.link2_mass_kg, p.link1_com_m, p.link2_com_m,
                   p.link1_inertia_kgm2, p.link2_inertia_kgm2, p.gravity_mps2})
    w.f64(v);
}
void get(Reader& r, core::PlanarTwoLinkParameters& p) {
  for (double* v : {&p.link1_length_m, &p.link2_length_m, &p.link1_mass_kg, &p.link2_mass_kg, &p.link1_com_m,
                    &p.link2_com_m, &p.link1_inertia_kgm2, &p.link2_inertia_kgm2, &p.gravity_mps2})
    *v = r.f64();
}

void put(Writer& w, const core::SerialArmParameters<core::kWam4Joints>& p) {
  for (const core::DhJoint& j : p.dh) {
    w.f64(j.a_m);
    w.f64(j.alpha_rad);
    w.f64(j.d_m);
    w.f64(j.theta_offset_rad);
  }
  for (const core::LinkInertial& link : p.links) put(w, link);
  w.matrix(p.rotor_inertia_kgm2);
  w.matrix(p.tool_point_m);
  w.matrix(p.base_rotation);
  w.matrix(p.base_position_m);
  w.matrix(p.gravity_mps2);
}
void get(Reader& r, core::SerialArmParameters<core::kWam4Joints>& p) {
  for (core::DhJoint& j : p.dh) {
    j.a_m = r.f64();
    j.alpha_rad = r.f64();
    j.d_m = r.f64();
    j.theta_offset_rad = r.f64();
  }
  for (core::LinkInertial& link : p.links) get(r, link);
  r.matrix(p.rotor_inertia_kgm2);
  r.matrix(p.tool_point_m);
  r.matrix(p.base_rotation);
  r.matrix(p.base_position_m);
  r.matrix(p.gravity_mps2);
}

void put(Writer& w, const core::JointChain& c) {
  w.str(c.name);
  w.str(c.source);
  w.u64(c.joints.size());
  for (const core::ChainJoint& j : c.joints) {
    w.str(j.name);
    w.str(j.link_name);
    w.matrix(j.origin_rotation);
    w.matrix(j.origin_position_m);
    w.matrix(j.axis);
    put(w, j.link);
    for (double v :
         {j.rotor_inertia_kgm2, j.position_min_rad, j.position_max_rad, j.effort_limit_nm, j.velocity_limit_radps})
      w.f64(v);
    w.boolean(j.continuous);
  }
  w.matrix(c.base_rotation);
  w.matrix(c.base_position_m);
  w.matrix(c.tool_point_m);
  w.str(c.tool_link);
  w.matrix(c.gravity_mps2);
}
void get(Reader& r, core::JointChain& c) {
  c.name = r.str();
  c.source = r.str();
  // The lists are grown as their elements are read, never sized from the
  // count up front: the count is only checked against the bytes left (at 8
  // bytes an element), and an element takes far more in memory (a
  // ChainJoint 336 bytes), so a claimed count would allocate many times the
  // file's size before the parse fails.
  const std::uint64_t joints = r.count(8, "a joint list");
  c.joints.clear();
  for (std::uint64_t i = 0; i < joints; ++i) {
    core::ChainJoint& j = c.joints.emplace_back();
    j.name = r.str();
    j.link_name = r.str();
    r.matrix(j.origin_rotation);
    r.matrix(j.origin_position_m);
    r.matrix(j.axis);
    get(r, j.link);
    for (double* v :
         {&j.rotor_inertia_kgm2, &j.position_min_rad, &j.position_max_rad, &j.effort_limit_nm, &j.velocity_limit_radps})
      *v = r.f64();
    j.continuous = r.boolean();
  }
  r.matrix(c.base_rotation);
  r.matrix(c.base_position_m);
  r.matrix(c.tool_point_m);
  c.tool_link = r.str();
  r.matrix(c.gravity_mps2);
}

void put(Writer& w, const core::OutputSpec& o) {
  w.str(o.name);
  w.f64s(o.training.times_s);
  w.f64s(o.training.targets);
  w.f64s(o.training.noise_variances);
  w.f64(o.gp.sigma_f);
  w.f64(o.gp.length_scale_s);
  w.f64(o.gp.prior_mean);
  w.u8(static_cast<std::uint8_t>(o.gp.extrapolation));
  w.boolean(o.wrap_angle);
  w.f64(o.min);
  w.f64(o.max);
}
void get(Reader& r, core::OutputSpec& o) {
  o.name = r.str();
  o.training.times_s = r.f64s();
  o.training.targets = r.f64s();
  o.training.noise_variances = r.f64s();
  o.gp.sigma_f = r.f64();
  o.gp.length_scale_s = r.f64();
  o.gp.prior_mean = r.f64();
  o.gp.extrapolation = r.enumeration<core::GpExtrapolation>(2, "GP extrapolation rule");
  o.wrap_angle = r.boolean();
  o.min = r.f64();
  o.max = r.f64();
}

void put(Writer& w, const core::QpSettings& q) {
  w.i32(q.max_iterations);
  w.f64(q.time_budget_s);
  w.f64(q.primal_tolerance);
  w.f64(q.dual_tolerance);
  w.f64(q.dependency_tolerance);
  w.boolean(q.compute_kkt_residuals);
  w.boolean(q.full_violation_scan);
  w.f64(q.stale_warm_start_fraction);
  w.i32(q.stale_warm_start_min_drops);
}
void get(Reader& r, core::QpSettings& q) {
  q.max_iterations = r.i32();
  q.time_budget_s = r.f64();
  q.primal_tolerance = r.f64();
  q.dual_tolerance = r.f64();
  q.dependency_tolerance = r.f64();
  q.compute_kkt_residuals = r.boolean();
  q.full_violation_scan = r.boolean();
  q.stale_warm_start_fraction = r.f64();
  q.stale_warm_start_min_drops = r.i32();
}

void put(Writer& w, const core::ParameterEstimatorSettings& a) {
  w.f64(a.period_s);
  w.f64(a.forgetting);
  w.f64(a.torque_noise_nm);
  w.f64(a.prior_relative);
  w.f64(a.prior_floor_mass_kg);
  w.f64(a.prior_floor_moment_kgm);
  w.f64(a.prior_floor_inertia_kgm2);
  w.f64(a.prior_floor_friction);
  w.boolean(a.estimate_rotor);
  w.boolean(a.estimate_friction);
  w.f64(a.min_speed_radps);
  w.f64(a.max_step_fraction);
  w.f64(a.min_mass_fraction);
  w.f64(a.min_second_moment_kgm2);
  w.f64(a.fallback_residual_ratio);
  w.i32(a.fallback_window_updates);
  w.i32(a.warm_up_updates);
}
void get(Reader& r, core::ParameterEstimatorSettings& a) {
  a.period_s = r.f64();
  a.forgetting = r.f64();
  a.torque_noise_nm = r.f64();
  a.prior_relative = r.f64();
  a.prior_floor_mass_kg = r.f64();
  a.prior_floor_moment_kgm = r.f64();
  a.prior_floor_inertia_kgm2 = r.f64();
  a.prior_floor_friction = r.f64();
  a.estimate_rotor = r.boolean();
  a.estimate_friction = r.boolean();
  a.min_speed_radps = r.f64();
  a.max_step_fraction = r.f64();
  a.min_mass_fraction = r.f64();
  a.min_second_moment_kgm2 = r.f64();
  a.fallback_residual_ratio = r.f64();
  a.fallback_window_updates = r.i32();
  a.warm_up_updates = r.i32();
}

// Every field of the spec, in declaration order.
void put(Writer& w, const core::SkillSpec& s) {
  w.str(s.name);
  w.u8(static_cast<std::uint8_t>(s.model.kind));
  put(w, s.model.planar);
  put(w, s.model.wam4);
  put(w, s.model.chain);
  w.u8(static_cast<std::uint8_t>(s.space));
  w.ints(s.task_rows);
  w.u64(s.outputs.size());
  for (const core::OutputSpec& o : s.outputs) put(w, o);
  w.i32(s.horizon);
  w.f64(s.period_s);
  w.f64(s.duration_s);
  w.u8(static_cast<std::uint8_t>(s.covariance));
  w.f64(s.position_weight);
  w.f64(s.velocity_weight);
  w.f64s(s.torque_weight);
  w.f64(s.joint_velocity_damping);
  w.f64(s.acceleration_regularisation);
  w.f64s(s.torque_min_nm);
  w.f64s(s.torque_max_nm);
  w.f64s(s.joint_min_rad);
  w.f64s(s.joint_max_rad);
  w.f64(s.velocity_weight_outside_limits);
  w.f64(s.slack_linear_weight);
  w.f64(s.slack_quadratic_weight);
  w.boolean(s.disturbance_observer);
  w.f64(s.disturbance_gain);
  put(w, s.qp);
  w.f64s(s.torque_rate_weight);
  w.f64s(s.torque_rate_limit_nmps);
  w.boolean(s.adaptive_model);
  put(w, s.adaptive);
  w.f64s(s.q0_rad);
  w.f64s(s.qd0_radps);
}
void get(Reader& r, core::SkillSpec& s) {
  s.name = r.str();
  s.model.kind = r.enumeration<core::ArmKind>(3, "arm kind");
  get(r, s.model.planar);
  get(r, s.model.wam4);
  get(r, s.model.chain);
  s.space = r.enumeration<core::TrackingSpace>(2, "tracking space");
  s.task_rows = r.ints();
  const std::uint64_t outputs = r.count(8, "an output list");
  s.outputs.clear();
  for (std::uint64_t i = 0; i < outputs; ++i) get(r, s.outputs.emplace_back());  // grown as read (JointChain)
  s.horizon = r.i32();
  s.period_s = r.f64();
  s.duration_s = r.f64();
  s.covariance = r.enumeration<core::HorizonCovariance>(2, "covariance form");
  s.position_weight = r.f64();
  s.velocity_weight = r.f64();
  s.torque_weight = r.f64s();
  s.joint_velocity_damping = r.f64();
  s.acceleration_regularisation = r.f64();
  s.torque_min_nm = r.f64s();
  s.torque_max_nm = r.f64s();
  s.joint_min_rad = r.f64s();
  s.joint_max_rad = r.f64s();
  s.velocity_weight_outside_limits = r.f64();
  s.slack_linear_weight = r.f64();
  s.slack_quadratic_weight = r.f64();
  s.disturbance_observer = r.boolean();
  s.disturbance_gain = r.f64();
  get(r, s.qp);
  s.torque_rate_weight = r.f64s();
  s.torque_rate_limit_nmps = r.f64s();
  s.adaptive_model = r.boolean();
  get(r, s.adaptive);
  s.q0_rad = r.f64s();
  s.qd0_radps = r.f64s();
}

std::string encoded(const core::SkillSpec& spec) {
  Writer w;
  put(w, spec);
  return std::move(w.bytes());
}

// -------------------------------------------------------- the schedules

void put(Writer& w, const core::ConditionRange& c) {
  w.f64(c.min);
  w.f64(c.median);
  w.f64(c.max);
}
void get(Reader& r, core::ConditionRange& c) {
  c.min = r.f64();
  c.median = r.f64();
  c.max = r.f64();
}

bool is_precision(core::ScheduleArray a) {
  return a == core::ScheduleArray::kPositionPrecision || a == core::ScheduleArray::kVelocityPrecision;
}

// The precision matrices are symmetric to the last bit (horizon_schedule.cpp
// makes them so): each is stored as its lower triangle, column by column,
// n(n+1)/2 values, which halves the file.
void put_symmetric(Writer& w, const std::vector<double>& m, int steps, int horizon, core::ScheduleArray which) {
  const std::size_t n = static_cast<std::size_t>(horizon);
  const std::size_t packed = n * (n + 1) / 2;
  w.u64(static_cast<std::uint64_t>(steps) * packed);
  for (std::size_t k = 0; k < static_cast<std::size_t>(steps); ++k) {
    const double* window = m.data() + k * n * n;
    for (std::size_t c = 0; c < n; ++c)
      for (std::size_t r = c; r < n; ++r) {
        if (bits_of(window[c * n + r]) != bits_of(window[r * n + c]))
          throw EncodeError{std::string("the ") + core::to_string(which) + " matrix of step " + std::to_string(k) +
                            " is not symmetric"};
        w.f64(window[c * n + r]);
      }
  }
}

std::vector<double> get_symmetric(Reader& r, int steps, int horizon) {
  const std::size_t n = static_cast<std::size_t>(horizon);
  const std::size_t packed = n * (n + 1) / 2;
  const std::uint64_t count = r.count(sizeof(double), "a precision array");
  if (count != static_cast<std::uint64_t>(steps) * packed)
    parse_fail("a precision array holds ", count, " values, ", steps, " steps with horizon ", horizon, " need ",
               static_cast<std::uint64_t>(steps) * packed);
  const unsigned char* bytes = r.bytes(static_cast<std::size_t>(count) * sizeof(double));
  std::vector<double> m;
  const std::size_t total = static_cast<std::size_t>(steps) * n * n;
  m.reserve(total);
  populate(m.data(), total * sizeof(double));
  m.resize(total);
  // Each packed column is the lower part of the window's column; the
  // upper part is then mirrored from it.
  const unsigned char* in = bytes;
  for (std::size_t k = 0; k < static_cast<std::size_t>(steps); ++k) {
    double* window = m.data() + k * n * n;
    for (std::size_t c = 0; c < n; ++c) {
      double* column = window + c * n + c;
      const std::size_t length = n - c;
      if constexpr (kLittleEndian) {
        std::memcpy(column, in, length * sizeof(double));
      } else {
        for (std::size_t i = 0; i < length; ++i) column[i] = double_at(in + i * sizeof(double));
      }
      in += length * sizeof(double);
    }
    for (std::size_t c = 0; c < n; ++c)
      for (std::size_t row = c + 1; row < n; ++row) window[row * n + c] = window[c * n + row];
  }
  return m;
}

void put(Writer& w, const core::HorizonScheduleData& s) {
  w.f64(s.grid().start_s);
  w.f64(s.grid().period_s);
  w.i32(s.grid().num_steps);
  w.i32(s.horizon());
  w.u8(static_cast<std::uint8_t>(s.options().covariance));
  w.boolean(s.options().report_latent_conditioning);
  const core::ScheduleConditioning& c = s.conditioning();
  put(w, c.position);
  put(w, c.velocity);
  w.boolean(c.latent_reported);
  put(w, c.latent_position);
  put(w, c.latent_velocity);
  w.i32(c.latent_position_nonpositive);
  w.i32(c.latent_velocity_nonpositive);
  for (int a = 0; a < core::kScheduleArrayCount; ++a) {
    const auto which = static_cast<core::ScheduleArray>(a);
    if (is_precision(which))
      put_symmetric(w, s.array(which), s.num_steps(), s.horizon(), which);
    else
      w.f64s(s.array(which));
  }
}
core::HorizonScheduleParts get_schedule(Reader& r) {
  core::HorizonScheduleParts p;
  p.grid.start_s = r.f64();
  p.grid.period_s = r.f64();
  p.grid.num_steps = r.i32();
  p.horizon = r.i32();
  p.options.covariance = r.enumeration<core::HorizonCovariance>(2, "covariance form");
  p.options.report_latent_conditioning = r.boolean();
  core::ScheduleConditioning& c = p.conditioning;
  get(r, c.position);
  get(r, c.velocity);
  c.latent_reported = r.boolean();
  get(r, c.latent_position);
  get(r, c.latent_velocity);
  c.latent_position_nonpositive = r.i32();
  c.latent_velocity_nonpositive = r.i32();
  if (p.horizon < 1 || p.horizon > core::kMaxHorizon || p.grid.num_steps < 1)
    parse_fail("a schedule of ", p.grid.num_steps, " steps with horizon ", p.horizon);
  for (int a = 0; a < core::kScheduleArrayCount; ++a) {
    const auto which = static_cast<core::ScheduleArray>(a);
    p.arrays[a] = is_precision(which) ? get_symmetric(r, p.grid.num_steps, p.horizon) : r.f64s();
  }
  return p;
}

// ------------------------------------------------------------- summary

TrainingSummary summarise(const SystemConfig& config, const core::SkillSpec& spec) {
  TrainingSummary s;
  // Any skill whose [demonstrations] table named a file (the LASA skill
  // of the WAM, and skills of other arms learned from demonstrations).
  if (config.from_demonstrations || !config.demonstrations.resolved_file.empty()) {
    const core::DemonstrationStatistics stats = demonstration_statistics(config.demonstrations);
    s.from_demonstrations = true;
    s.demonstrations_file = config.demonstrations.resolved_file;
    s.demonstration_count = static_cast<std::uint32_t>(stats.num_demos);
    s.demonstration_duration_s = stats.duration_s;
    s.alignment = core::to_string(stats.alignment);
  }
  for (const core::OutputSpec& o : spec.outputs) {
    TrainingSummary::Output out;
    out.name = o.name;
    out.samples = o.training.times_s.size();
    out.sigma_f = o.gp.sigma_f;
    out.length_scale_s = o.gp.length_scale_s;
    if (!o.training.noise_variances.empty()) {
      const auto [lo, hi] = std::minmax_element(o.training.noise_variances.begin(), o.training.noise_variances.end());
      out.noise_std_min = std::sqrt(*lo);
      out.noise_std_max = std::sqrt(*hi);
    }
    s.outputs.push_back(out);
  }
  return s;
}

void put(Writer& w, const TrainingSummary& s) {
  w.boolean(s.from_demonstrations);
  w.str(s.demonstrations_file);
  w.u32(s.demonstration_count);
  w.f64(s.demonstration_duration_s);
  w.str(s.alignment);
  w.u64(s.outputs.size());
  for (const TrainingSummary::Output& o : s.outputs) {
    w.str(o.name);
    w.u64(o.samples);
    w.f64(o.sigma_f);
    w.f64(o.length_scale_s);
    w.f64(o.noise_std_min);
    w.f64(o.noise_std_max);
  }
}
void get(Reader& r, TrainingSummary& s) {
  s.from_demonstrations = r.boolean();
  s.demonstrations_file = r.str();
  s.demonstration_count = r.u32();
  s.demonstration_duration_s = r.f64();
  s.alignment = r.str();
  const std::uint64_t outputs = r.count(8, "an output list");
  s.outputs.clear();
  for (std::uint64_t i = 0; i < outputs; ++i) {  // grown as read (JointChain)
    TrainingSummary::Output& o = s.outputs.emplace_back();
    o.name = r.str();
    o.samples = r.u64();
    o.sigma_f = r.f64();
    o.length_scale_s = r.f64();
    o.noise_std_min = r.f64();
    o.noise_std_max = r.f64();
  }
}

// ------------------------------------------------------------- files

std::string errno_text() { return std::strerror(errno); }

// Removes the temporary file unless it was handed over.
class TemporaryFile {
 public:
  TemporaryFile(const std::string& target) {
    const fs::path path(target);
    const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
    name_ = (folder / ("." + path.filename().string() + ".tmp-XXXXXX")).string();
    fd_ = ::mkostemp(name_.data(), O_CLOEXEC);
    if (fd_ < 0) fail(target, "cannot create a temporary file in " + folder.string() + ": " + errno_text());
  }
  ~TemporaryFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!name_.empty()) ::unlink(name_.c_str());
  }
  TemporaryFile(const TemporaryFile&) = delete;
  TemporaryFile& operator=(const TemporaryFile&) = delete;

  int fd() const noexcept { return fd_; }
  const std::string& name() const noexcept { return name_; }
  // Closes the descriptor; throws with errno's text on failure.
  bool close() {
    const int fd = fd_;
    fd_ = -1;
    return ::close(fd) == 0;
  }
  void handed_over() { name_.clear(); }

 private:
  std::string name_;
  int fd_ = -1;
};

void write_all(int fd, const char* data, std::size_t size, const std::string& path) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, std::min<std::size_t>(size, std::size_t{1} << 30));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail(path, "cannot write: " + errno_text());
    data += n;
    size -= static_cast<std::size_t>(n);
  }
}

std::uint32_t le32(const unsigned char* b) { return b[0] | (b[1] << 8) | (b[2] << 16) | (std::uint32_t{b[3]} << 24); }
std::uint64_t le64(const unsigned char* b) { return le32(b) | (std::uint64_t{le32(b + 4)} << 32); }

std::string bytes_text(std::uint64_t n) { return std::to_string(n) + (n == 1 ? " byte" : " bytes"); }

struct FileBytes {
  std::unique_ptr<unsigned char[]> bytes;
  std::size_t size = 0;
};

// The whole file, after the checks that need only its metadata.
FileBytes read_whole(const std::string& path) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused
  // below, as not a regular file).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) fail(path, "cannot open: " + errno_text());
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) fail(path, "cannot stat: " + errno_text());
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, not a skill file");
  if (!S_ISREG(st.st_mode)) fail(path, "is not a regular file (a device, FIFO or socket), not a skill file");
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > kMaxSkillFileBytes)
    fail(path,
         "is " + bytes_text(size) + ", more than the " + bytes_text(kMaxSkillFileBytes) + " a skill file may have");
  if (size == 0) fail(path, "is empty, not a skill file");
  // Not zeroed first: read() fills it.
  FileBytes data{std::unique_ptr<unsigned char[]>(new unsigned char[static_cast<std::size_t>(size)]), 0};
  populate(data.bytes.get(), static_cast<std::size_t>(size));
  while (data.size < size) {
    const ssize_t n = ::read(fd, data.bytes.get() + data.size, static_cast<std::size_t>(size) - data.size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(path, "cannot read: " + errno_text());
    if (n == 0) break;  // a file that shrank while read is judged by what it held
    data.size += static_cast<std::size_t>(n);
  }
  return data;
}

std::string describe_version(std::uint32_t version) {
  if (version > kSkillFileFormatVersion)
    return "has format version " + std::to_string(version) + ", newer than the version " +
           std::to_string(kSkillFileFormatVersion) + " this build reads: use a newer gpmpc or train the skill again";
  return "has format version " + std::to_string(version) + ", older than the version " +
         std::to_string(kSkillFileFormatVersion) + " this build reads: train the skill again (gpmpc-skill train)";
}

void check_schedules_match(const core::SkillSpec& spec, const std::vector<core::HorizonScheduleParts>& schedules) {
  if (schedules.size() != spec.outputs.size())
    parse_fail(schedules.size(), " schedules for ", spec.outputs.size(), " outputs");
  const core::HorizonGrid grid = core::skill_schedule_grid(spec);
  for (std::size_t i = 0; i < schedules.size(); ++i) {
    const core::HorizonScheduleParts& s = schedules[i];
    if (s.horizon != spec.horizon || s.grid.start_s != grid.start_s || s.grid.period_s != grid.period_s ||
        s.grid.num_steps != grid.num_steps || s.options.covariance != spec.covariance)
      parse_fail("the schedule of output ", i, " (horizon ", s.horizon, ", ", s.grid.num_steps, " steps of ",
                 s.grid.period_s, " s, ", core::to_string(s.options.covariance), " covariance) is not the skill's (",
                 spec.horizon, ", ", grid.num_steps, " steps of ", grid.period_s, " s, ",
                 core::to_string(spec.covariance), ")");
  }
}

}  // namespace

std::string arm_identity(const core::ArmModel& model) {
  const int joints = core::joint_count(model);
  std::string text = std::string(core::to_string(model.kind));
  if (model.kind == core::ArmKind::kChain) text += ", robot '" + model.chain.name + "'";
  text += ", " + std::to_string(joints) + " joints";
  if (model.kind == core::ArmKind::kChain) {
    text += ":";
    for (std::size_t j = 0; j < model.chain.joints.size(); ++j)
      text += (j == 0 ? " " : ", ") + model.chain.joints[j].name;
  }
  return text;
}

SkillFileWritten write_skill_file(const std::string& path, const SystemConfig& config,
                                  const core::SkillController& controller, bool overwrite) {
  const core::SkillSpec& spec = controller.spec();
  const std::string spec_bytes = encoded(spec);
  if (spec_bytes != encoded(config.skill))
    fail(path, "the controller was not made from this configuration's skill ('" + config.skill.name + "' of " +
                   config.source + ")");
  if (!overwrite && fs::symlink_status(path).type() != fs::file_type::not_found)
    fail(path, "exists already (overwrite it on purpose: --force)");

  Writer w;
  w.bytes().resize(kSkillFileHeaderBytes);
  w.begin("NAME");
  w.str(spec.name);
  w.str(arm_identity(spec.model));
  w.end();
  w.begin("CONF");
  w.str(config.source);
  w.str(to_toml(config));
  w.end();
  w.begin("SUMM");
  try {
    put(w, summarise(config, spec));
  } catch (const ConfigError& e) {
    fail(path, std::string("cannot summarise the training data: ") + e.what());
  }
  w.end();
  w.begin("SPEC");
  w.bytes().append(spec_bytes);
  w.f64(config.run.hold_damping_nms);
  w.end();
  w.begin("SCHD");
  w.u64(static_cast<std::uint64_t>(controller.num_outputs()));
  for (int i = 0; i < controller.num_outputs(); ++i) {
    try {
      put(w, controller.schedule(i));
    } catch (const EncodeError& e) {
      fail(path, "the schedule of output " + std::to_string(i) + " cannot be written: " + e.what);
    }
  }
  w.end();

  std::string& bytes = w.bytes();
  const std::uint64_t payload = bytes.size() - kSkillFileHeaderBytes;
  if (bytes.size() > kMaxSkillFileBytes)
    fail(path, "the skill needs " + bytes_text(bytes.size()) + ", more than the " + bytes_text(kMaxSkillFileBytes) +
                   " a skill file may have: shorten the skill or the horizon");
  const std::uint64_t checksum = XXH3_64bits(bytes.data() + kSkillFileHeaderBytes, payload);
  Writer header;
  header.bytes().append(kSkillFileMagic, sizeof kSkillFileMagic);
  header.u32(kSkillFileFormatVersion);
  header.u32(0);
  header.u64(payload);
  header.u64(checksum);
  std::copy(header.bytes().begin(), header.bytes().end(), bytes.begin());

  TemporaryFile temporary(path);
  write_all(temporary.fd(), bytes.data(), bytes.size(), temporary.name());
  if (::fchmod(temporary.fd(), 0644) != 0 || ::fsync(temporary.fd()) != 0)
    fail(temporary.name(), "cannot flush to disk: " + errno_text());
  if (!temporary.close()) fail(temporary.name(), "cannot close: " + errno_text());
  if (overwrite) {
    if (::rename(temporary.name().c_str(), path.c_str()) != 0) fail(path, "cannot move into place: " + errno_text());
    temporary.handed_over();
  } else {
    // A link fails when the name exists, also if it appeared since the
    // check above: an existing file is never replaced.
    if (::link(temporary.name().c_str(), path.c_str()) != 0) {
      if (errno == EEXIST) fail(path, "exists already (overwrite it on purpose: --force)");
      fail(path, "cannot move into place: " + errno_text());
    }
  }
  // The folder's entry, so that the new name survives a crash.
  const fs::path folder = fs::path(path).has_parent_path() ? fs::path(path).parent_path() : fs::path(".");
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
  return {bytes.size(), checksum};
}

SkillFile read_skill_file(const std::string& path) {
  const FileBytes file_bytes = read_whole(path);
  const unsigned char* const data = file_bytes.bytes.get();
  const std::size_t size = file_bytes.size;
  if (size == 0) fail(path, "is empty, not a skill file");
  const std::size_t magic_bytes = std::min(size, sizeof kSkillFileMagic);
  if (std::memcmp(data, kSkillFileMagic, magic_bytes) != 0)
    fail(path, "is not a skill file (it does not start with \"" + std::string(kSkillFileMagic, 8) + "\")");
  if (size < kSkillFileHeaderBytes)
    fail(path,
         "is truncated: " + bytes_text(size) + ", shorter than the " + bytes_text(kSkillFileHeaderBytes) + " header");
  SkillFile file;
  file.path = path;
  file.file_bytes = size;
  file.header.format_version = le32(data + 8);
  if (file.header.format_version != kSkillFileFormatVersion) fail(path, describe_version(file.header.format_version));
  if (le32(data + 12) != 0) fail(path, "the header's reserved field is not zero: not a valid skill file");
  file.header.payload_bytes = le64(data + 16);
  file.header.checksum = le64(data + 24);
  const std::uint64_t payload = size - kSkillFileHeaderBytes;
  if (payload < file.header.payload_bytes)
    fail(path, "is truncated: it holds " + bytes_text(payload) + " of payload, its header says " +
                   bytes_text(file.header.payload_bytes));
  if (payload > file.header.payload_bytes)
    fail(path, "has " + bytes_text(payload - file.header.payload_bytes) + " after the " +
                   bytes_text(file.header.payload_bytes) + " of payload its header gives: not a valid skill file");
  const unsigned char* body = data + kSkillFileHeaderBytes;
  const std::uint64_t checksum = XXH3_64bits(body, payload);
  if (checksum != file.header.checksum)
    fail(path, "checksum mismatch: the payload hashes to " + hex64(checksum) + ", the header says " +
                   hex64(file.header.checksum) + ": the file is damaged");

  std::vector<core::HorizonScheduleParts> parts;
  const char* section = "NAME";
  try {
    Reader r(body, static_cast<std::size_t>(payload));
    Reader name = r.section("NAME");
    file.name = name.str();
    file.arm = name.str();
    name.expect_end("section NAME");
    section = "CONF";
    Reader conf = r.section("CONF");
    file.config_source = conf.str();
    file.config_toml = conf.str();
    conf.expect_end("section CONF");
    section = "SUMM";
    Reader summary = r.section("SUMM");
    get(summary, file.summary);
    summary.expect_end("section SUMM");
    section = "SPEC";
    Reader spec = r.section("SPEC");
    get(spec, file.spec);
    file.hold_damping_nms = spec.f64();
    spec.expect_end("section SPEC");
    section = "SCHD";
    Reader schedules = r.section("SCHD");
    const std::uint64_t count = schedules.count(8, "a schedule list");
    for (std::uint64_t i = 0; i < count; ++i) parts.push_back(get_schedule(schedules));
    schedules.expect_end("section SCHD");
    section = "the payload";
    r.expect_end("the payload");
  } catch (const ParseError& e) {
    fail(path, std::string("the payload does not parse (") + section + "): " + e.what);
  }

  try {
    if (file.name != file.spec.name)
      parse_fail("it names the skill '", file.name, "', its spec '", file.spec.name, "'");
    if (file.arm != arm_identity(file.spec.model))
      parse_fail("it names the arm '", file.arm, "', its spec's model is '", arm_identity(file.spec.model), "'");
    if (!std::isfinite(file.hold_damping_nms) || file.hold_damping_nms < 0.0)
      parse_fail("the hold damping ", file.hold_damping_nms, " N·m·s/rad is not a non-negative number");
    core::validate(file.spec);
    check_schedules_match(file.spec, parts);
    for (std::size_t i = 0; i < parts.size(); ++i) {
      try {
        file.schedules.push_back(core::HorizonScheduleData::restore(std::move(parts[i])));
      } catch (const core::SetupError& e) {
        parse_fail("output ", i, " (", file.spec.outputs[i].name, "): ", e.what());
      }
    }
  } catch (const ParseError& e) {
    fail(path, "the skill fails validation: " + e.what);
  } catch (const core::SetupError& e) {
    fail(path, std::string("the skill fails validation: ") + e.what());
  }
  return file;
}

void check_arm(const SkillFile& skill, const core::ArmModel& expected) {
  const std::string wanted = arm_identity(expected);
  if (skill.arm != wanted)
    throw WrongArmError("skill file " + skill.path + ": the skill '" + skill.name + "' is for the arm '" + skill.arm +
                        "', not for the arm '" + wanted + "'");
}

std::unique_ptr<core::SkillController> make_skill_controller(SkillFile&& skill) {
  try {
    return core::make_skill_controller(skill.spec, skill.hold_damping_nms, std::move(skill.schedules));
  } catch (const core::SetupError& e) {
    fail(skill.path, std::string("cannot build the controller: ") + e.what());
  }
}

}  // namespace gpmpc::setup
