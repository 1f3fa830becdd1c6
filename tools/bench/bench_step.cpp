// gpmpc-bench-step: time of the full control step in closed loop, and of its
// parts (GP read, condensing, QP), for three configurations:
//   planar-joint  the paper's IV.A.1 skill, N = 20
//   planar-task   the paper's IV.A.2 skill, N = 20
//   wam-task      the 4-DOF WAM tracking a 3-D tool-point circle, N = 45
// Each runs the whole skill against the simulated true arm (the experiment
// runner's closed loop); the first --warmup steps of each run are left out
// (caches, first cold QP). Prints JSON; the times are the controller's own
// (SkillStepOutput: gp_read_us, condense_us, qp_us, total_us).
//
// Beside that hot loop (steps back to back), each configuration also runs
// the way the daemon does: the controller built and warmed up as at its
// start, then one step per period on absolute deadlines, so that caches and
// branch predictors cool between steps; and once more with a pass over a
// buffer larger than the last-level cache between steps, for the other
// processes of the machine. Its first real steps are reported against the
// median step. --beyond-paper adds the hot loop with the adaptive model
// (its update's own time, adapt_us) and with the torque-rate cost and limit.
#include <sched.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/core/gp/horizon_schedule.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/experiment/metrics.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"
#include "gpmpc/sim/simulated_arm.hpp"

namespace {

namespace core = gpmpc::core;
namespace ex = gpmpc::experiment;
using nlohmann::json;

constexpr double kCircleRadiusM = 0.1;
constexpr double kCirclePeriodS = 4.0;

// The WAM's tool point on a circle of radius 0.1 m in the vertical y-z plane
// in front of the arm, starting (at rest) at the tool point of the pose
// q = (0, 0.8, 0, 1.6) rad and easing in and out (quintic time scaling).
ex::Experiment wam_task_experiment() {
  ex::Experiment e;
  core::SkillSpec& s = e.spec;
  s.name = e.name = "wam-task";
  e.world.arm = core::ArmKind::kWam4;  // the default 10 % uniform model error, RK4 at 1 ms
  s.model = core::controller_arm_model(e.world);
  s.space = core::TrackingSpace::kTask;
  s.task_rows = {0, 1, 2};
  s.horizon = 45;
  s.period_s = 0.01;
  s.duration_s = kCirclePeriodS;
  s.torque_weight.assign(4, 0.005);
  s.joint_velocity_damping = 1e-3;  // 4 joints, 3 outputs: damp the null space
  // wam4.md §3: URDF effort limits; Barrett's mechanical joint stops.
  s.torque_max_nm = {60.0, 60.0, 45.0, 30.0};
  s.torque_min_nm = {-60.0, -60.0, -45.0, -30.0};
  s.joint_min_rad = {-2.6, -2.0, -2.8, -0.9};
  s.joint_max_rad = {2.6, 2.0, 2.8, 3.1};
  s.q0_rad = {0.0, 0.8, 0.0, 1.6};
  s.qd0_radps = {0.0, 0.0, 0.0, 0.0};

  const core::SerialArm<4> truth(core::wam4_parameters(e.world.wam4));
  const core::Vector3 start = truth.tool_position(Eigen::Vector4d(0.0, 0.8, 0.0, 1.6));
  const auto circle = [start](double t_s) {
    const double u = std::clamp(t_s / kCirclePeriodS, 0.0, 1.0);
    const double theta = 2.0 * M_PI * u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
    return core::Vector3(start(0), start(1) + kCircleRadiusM * std::sin(theta),
                         start(2) + kCircleRadiusM * (std::cos(theta) - 1.0));
  };
  const char* names[] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    core::OutputSpec o;
    o.name = names[axis];
    o.gp.sigma_f = 0.5;
    o.gp.length_scale_s = 0.2;
    o.gp.prior_mean = start(axis);
    for (int i = 0; i * 0.02 <= s.duration_s + 1e-9; ++i) {
      o.training.times_s.push_back(i * 0.02);
      o.training.targets.push_back(circle(i * 0.02)(axis));
      o.training.noise_variances.push_back(0.005 * 0.005);
    }
    s.outputs.push_back(std::move(o));
  }
  e.reference = [circle](double t, Eigen::Ref<Eigen::VectorXd> y, Eigen::Ref<Eigen::VectorXd> yd) {
    y = circle(t);
    yd = (circle(t + 1e-6) - circle(t - 1e-6)) / 2e-6;
  };
  e.metrics.task_space = true;
  e.metrics.wrap_angle.assign(3, false);
  return e;
}

json timing(const std::vector<double>& v) {
  return json{{"median", ex::percentile(v, 50.0)},
              {"p50", ex::percentile(v, 50.0)},
              {"p99", ex::percentile(v, 99.0)},
              {"max", *std::max_element(v.begin(), v.end())}};
}

json bench(const ex::Experiment& e, int repeats, int warmup) {
  std::vector<double> total, gp_read, condense, qp, adapt;
  double iterations = 0.0;
  int iterations_max = 0, relaxed = 0, fallback = 0;
  for (int r = 0; r < repeats; ++r) {
    std::fprintf(stderr, "gpmpc-bench-step: %s, run %d of %d\n", e.name.c_str(), r + 1, repeats);
    const ex::ClosedLoopRun run = ex::run_closed_loop(e);
    for (std::size_t k = static_cast<std::size_t>(warmup); k < run.table.rows.size(); ++k) {
      const ex::StepRecord& s = run.table.rows[k];
      total.push_back(s.total_us);
      gp_read.push_back(s.gp_read_us);
      condense.push_back(s.condense_us);
      qp.push_back(s.qp_us);
      adapt.push_back(s.adapt_us);
      iterations += s.qp_iterations;
      iterations_max = std::max(iterations_max, s.qp_iterations);
      relaxed += s.relaxed ? 1 : 0;
      fallback += s.fallback != core::MpcFallback::kNone ? 1 : 0;
    }
  }
  if (total.empty()) throw std::runtime_error("no steps left after the warm-up");
  json r{{"configuration", e.name},
         {"joints", core::joint_count(e.spec.model)},
         {"outputs", e.spec.outputs.size()},
         {"horizon", e.spec.horizon},
         {"runs", repeats},
         {"warmup_steps_excluded_per_run", warmup},
         {"steps_timed", total.size()},
         {"step_us", timing(total)},
         {"gp_read_us", timing(gp_read)},
         {"condense_us", timing(condense)},
         {"qp_us", timing(qp)},
         {"qp_iterations", {{"mean", iterations / static_cast<double>(total.size())}, {"max", iterations_max}}},
         {"relaxed_steps", relaxed},
         {"fallback_steps", fallback}};
  if (e.spec.adaptive_model) r["adapt_us"] = timing(adapt);  // part of gp_read_us: it runs first
  return r;
}

// The controllers beyond the paper on the same skill: the adaptive model,
// and the torque-rate cost (R_delta = 0.01 per joint) with a 1000 N m/s
// limit, each against the plain controller's figures of the same process.
json bench_beyond_paper(const ex::Experiment& e, int repeats, int warmup) {
  ex::Experiment adaptive = e;
  adaptive.spec.adaptive_model = true;
  ex::Experiment rate = e;
  rate.spec.torque_rate_weight.assign(static_cast<std::size_t>(core::joint_count(e.spec.model)), 0.01);
  rate.spec.torque_rate_limit_nmps.assign(static_cast<std::size_t>(core::joint_count(e.spec.model)), 1000.0);
  return json{{"adaptive_model", bench(adaptive, repeats, warmup)}, {"torque_rate", bench(rate, repeats, warmup)}};
}

// ---- periodic (cold-cache) mode ----

constexpr std::size_t kCacheLineBytes = 64;
constexpr std::size_t kMiB = 1024 * 1024;
// Larger reported caches are taken for a virtual machine's view of the
// whole socket (an EPYC's L3 is 32 MiB per core complex): a pass over them
// would outlast the period.
constexpr std::size_t kMaxDefaultThrashBytes = 64 * kMiB;
constexpr std::size_t kFallbackLlcBytes = 32 * kMiB;

// The last-level cache as the system reports it, 0 when it does not.
std::size_t reported_llc_bytes() {
  const long from_sysconf = sysconf(_SC_LEVEL3_CACHE_SIZE);
  if (from_sysconf > 0) return static_cast<std::size_t>(from_sysconf);
  std::ifstream in("/sys/devices/system/cpu/cpu0/cache/index3/size");
  std::size_t value = 0;
  char unit = 0;
  if (in >> value) {
    in >> unit;
    if (unit == 'K') value *= 1024;
    if (unit == 'M') value *= kMiB;
    return value;
  }
  return 0;
}

std::size_t default_thrash_bytes() {
  const std::size_t llc = reported_llc_bytes();
  const std::size_t base = llc > 0 ? llc : kFallbackLlcBytes;
  return std::min(2 * base, kMaxDefaultThrashBytes);
}

// Writes one byte of every cache line of a buffer: evicts the controller's
// data (and its page-table entries from the TLB) as a busy neighbour would.
class CacheThrasher {
 public:
  explicit CacheThrasher(std::size_t bytes) : buffer_(bytes, 1) {}
  std::size_t bytes() const noexcept { return buffer_.size(); }
  void pass() noexcept {
    unsigned char* data = buffer_.data();
    for (std::size_t i = 0; i < buffer_.size(); i += kCacheLineBytes) data[i] = static_cast<unsigned char>(data[i] + 1);
    // Keeps the stores: the buffer is read after the loop.
    checksum_ += data[0];
  }
  unsigned checksum() const noexcept { return checksum_; }

 private:
  std::vector<unsigned char> buffer_;
  unsigned checksum_ = 0;
};

long minor_faults() noexcept {
  rusage usage{};
  getrusage(RUSAGE_THREAD, &usage);
  return usage.ru_minflt;
}

double now_us() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

void add_ns(timespec& t, long ns) noexcept {
  t.tv_nsec += ns;
  while (t.tv_nsec >= 1000000000L) {
    t.tv_nsec -= 1000000000L;
    ++t.tv_sec;
  }
}

bool later(const timespec& a, const timespec& b) noexcept {
  return a.tv_sec > b.tv_sec || (a.tv_sec == b.tv_sec && a.tv_nsec > b.tv_nsec);
}

// How the controller is prepared before its first real state.
enum class WarmUp {
  kNone,     // first real step on a fresh controller
  kOneStep,  // one step at the start state, then reset()
  kFull,     // SkillController::warm_up(): every path of the step, then reset (ControlLoop::warm_up)
};

const char* to_string(WarmUp w) {
  switch (w) {
    case WarmUp::kNone: return "none";
    case WarmUp::kOneStep: return "one-step";
    case WarmUp::kFull: return "full";
  }
  return "unknown";
}

struct StepSample {
  double total_us = 0.0, gp_read_us = 0.0, condense_us = 0.0, qp_us = 0.0;
  long minor_faults = 0;
  int qp_iterations = 0;
  bool relaxed = false;
};

struct PacedRun {
  std::vector<StepSample> steps;
  StepSample warm_up;  // the warm-up step (kOneStep)
  double warm_up_us = 0.0;
  long warm_up_faults = 0;
  int missed_deadlines = 0;
  std::vector<double> thrash_us;
  double touch_sum = 0.0;
};

struct PaceOptions {
  bool periodic = true;               // false: back to back
  CacheThrasher* thrasher = nullptr;  // a pass between steps when set
  int steps = 300;
  WarmUp warm_up = WarmUp::kFull;
  bool touch_schedule = false;  // read the step's schedule window just before it (untimed)
};

// Reads the schedule window the step at t_s will read (means, stds and
// precision matrices of every output), as a prefetch would bring it in.
double touch_schedule(const core::SkillController& c, double t_s) {
  double sum = 0.0;
  const int n = c.horizon();
  for (int i = 0; i < c.num_outputs(); ++i) {
    const core::HorizonScheduleData& d = c.schedule(i);
    const int step = d.clamp_step(static_cast<int>(std::lround((t_s - d.grid().start_s) / d.grid().period_s)));
    for (const int k : {step, step > 0 ? step - 1 : 0}) {
      for (const double* v : {d.position_mean(k), d.velocity_mean(k), d.position_std(k)})
        for (int j = 0; j < n; ++j) sum += v[j];
      for (const double* m : {d.position_precision(k), d.velocity_precision(k)})
        for (int j = 0; j < n * n; j += 8) sum += m[j];
    }
  }
  return sum;
}

// Eigen's LLT of an n × n symmetric positive definite matrix, the size of
// the configuration's QP (n = joints × horizon), timed `count` times: the
// floor of a dense solver that factorises H every step. The work of a
// Cholesky factorisation depends on n alone, not on the values.
json llt_floor(int n, int count) {
  std::mt19937 rng(2024);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd B(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) B(i, j) = normal(rng);
  const Eigen::MatrixXd H = B * B.transpose() / n + Eigen::MatrixXd::Identity(n, n);
  Eigen::LLT<Eigen::MatrixXd> llt(n);
  std::vector<double> times_us;
  times_us.reserve(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) {
    const double start = now_us();
    llt.compute(H);
    times_us.push_back(now_us() - start);
  }
  json floor = timing(times_us);
  floor["n"] = n;
  floor["factorisations"] = count;
  floor["note"] = "Eigen::LLT<MatrixXd>::compute of an SPD matrix of the QP's size, back to back";
  return floor;
}

// The skill from its start state, as the daemon and the simulator run it:
// the controller built as the daemon builds it, warmed up, then one step per
// period on absolute CLOCK_MONOTONIC deadlines (or back to back).
PacedRun run_paced(const ex::Experiment& e, const PaceOptions& o) {
  const core::SkillSpec& spec = e.spec;
  const int nq = core::joint_count(spec.model);
  const std::unique_ptr<core::SkillController> controller = core::make_skill_controller(spec, e.hold_damping_nms);
  const std::unique_ptr<gpmpc::sim::SimulatedArm> arm = gpmpc::sim::make_simulated_arm(e.world, spec.period_s);
  const gpmpc::sim::TorqueLimits torque_limits = gpmpc::sim::torque_limits(spec);
  const gpmpc::sim::JointArray q0 = gpmpc::sim::joint_array(spec.q0_rad, nq, 0.0, "q0_rad");
  const gpmpc::sim::JointArray qd0 = gpmpc::sim::joint_array(spec.qd0_radps, nq, 0.0, "qd0_radps");
  arm->reset(q0, qd0);
  Eigen::VectorXd q(nq), qd(nq);
  const auto to_sample = [](const core::SkillStepOutput& out, long faults) {
    StepSample s;
    s.total_us = out.total_us;
    s.gp_read_us = out.gp_read_us;
    s.condense_us = out.condense_us;
    s.qp_us = out.qp_us;
    s.qp_iterations = out.qp_iterations;
    s.relaxed = out.relaxed;
    s.minor_faults = faults;
    return s;
  };

  PacedRun run;
  const long faults_before_warm_up = minor_faults();
  const double warm_up_start = now_us();
  if (o.warm_up == WarmUp::kOneStep) {
    for (int j = 0; j < nq; ++j) {
      q(j) = q0[static_cast<std::size_t>(j)];
      qd(j) = qd0[static_cast<std::size_t>(j)];
    }
    run.warm_up = to_sample(controller->step(0.0, q, qd), 0);
    controller->reset();
  } else if (o.warm_up == WarmUp::kFull) {
    controller->warm_up();
  }
  run.warm_up_us = now_us() - warm_up_start;
  run.warm_up_faults = minor_faults() - faults_before_warm_up;
  run.warm_up.minor_faults = run.warm_up_faults;

  const int last_step = static_cast<int>(std::lround(spec.duration_s / spec.period_s));
  const int steps = std::min(o.steps, last_step + 1);
  run.steps.reserve(static_cast<std::size_t>(steps));
  if (o.thrasher != nullptr) run.thrash_us.reserve(static_cast<std::size_t>(steps));
  const long period_ns = std::lround(spec.period_s * 1e9);
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  gpmpc::sim::JointArray tau{}, applied{};
  for (int k = 0; k < steps; ++k) {
    if (o.periodic) {
      add_ns(next, period_ns);
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
      }
    }
    for (int j = 0; j < nq; ++j) {
      q(j) = arm->q_rad()[static_cast<std::size_t>(j)];
      qd(j) = arm->qd_radps()[static_cast<std::size_t>(j)];
    }
    if (o.touch_schedule) run.touch_sum += touch_schedule(*controller, k * spec.period_s);
    const long faults_before = minor_faults();
    const core::SkillStepOutput& out = controller->step(k * spec.period_s, q, qd);
    run.steps.push_back(to_sample(out, minor_faults() - faults_before));
    for (int j = 0; j < nq; ++j) tau[static_cast<std::size_t>(j)] = out.torque_nm(j);
    gpmpc::sim::clip_torque(tau, torque_limits, nq, applied);
    arm->step(applied);
    if (o.thrasher != nullptr) {
      const double start = now_us();
      o.thrasher->pass();
      run.thrash_us.push_back(now_us() - start);
    }
    if (o.periodic) {
      // An overrun re-anchors the deadlines rather than bursting to catch up.
      timespec now{};
      clock_gettime(CLOCK_MONOTONIC, &now);
      timespec late = next;
      add_ns(late, period_ns);
      if (later(now, late)) {
        ++run.missed_deadlines;
        next = now;
      }
    }
  }
  return run;
}

json step_timings(const std::vector<StepSample>& steps, std::size_t from) {
  std::vector<double> total, gp_read, condense, qp;
  long faults = 0;
  int iterations_max = 0;
  double iterations = 0.0;
  for (std::size_t k = from; k < steps.size(); ++k) {
    total.push_back(steps[k].total_us);
    gp_read.push_back(steps[k].gp_read_us);
    condense.push_back(steps[k].condense_us);
    qp.push_back(steps[k].qp_us);
    faults += steps[k].minor_faults;
    iterations += steps[k].qp_iterations;
    iterations_max = std::max(iterations_max, steps[k].qp_iterations);
  }
  if (total.empty()) throw std::runtime_error("no periodic steps left after the warm-up");
  return json{{"steps_timed", total.size()},
              {"total_us", timing(total)},
              {"gp_read_us", timing(gp_read)},
              {"condense_us", timing(condense)},
              {"qp_us", timing(qp)},
              {"minor_faults", faults},
              {"qp_iterations", {{"mean", iterations / static_cast<double>(total.size())}, {"max", iterations_max}}}};
}

json sample_json(const StepSample& s) {
  return json{{"total_us", s.total_us}, {"gp_read_us", s.gp_read_us},     {"condense_us", s.condense_us},
              {"qp_us", s.qp_us},       {"minor_faults", s.minor_faults}, {"qp_iterations", s.qp_iterations},
              {"relaxed", s.relaxed}};
}

struct PacedOptions {
  int steps = 300;
  int warmup = 10;
  int first_steps = 5;
  std::size_t thrash_bytes = 0;  // 0: no periodic_thrash mode
  WarmUp warm_up = WarmUp::kFull;
  bool touch_schedule = false;
};

// The periodic modes of one configuration; the periodic run's first real
// steps (after the warm-up) against its median step.
json bench_paced(const ex::Experiment& e, const PacedOptions& o, CacheThrasher* thrasher) {
  json modes = json::object();
  json first = json::object();
  struct Mode {
    const char* name;
    bool periodic;
    bool thrash;
  };
  for (const Mode& m :
       {Mode{"periodic", true, false}, Mode{"periodic_thrash", true, true}, Mode{"hot", false, false}}) {
    if (m.thrash && thrasher == nullptr) continue;
    std::fprintf(stderr, "gpmpc-bench-step: %s, %s, %d steps\n", e.name.c_str(), m.name, o.steps);
    PaceOptions p;
    p.periodic = m.periodic;
    p.thrasher = m.thrash ? thrasher : nullptr;
    p.steps = o.steps;
    p.warm_up = o.warm_up;
    p.touch_schedule = o.touch_schedule;
    const PacedRun run = run_paced(e, p);
    json mode = step_timings(run.steps,
                             static_cast<std::size_t>(std::min<int>(o.warmup, static_cast<int>(run.steps.size()) - 1)));
    mode["missed_deadlines"] = run.missed_deadlines;
    if (!run.thrash_us.empty()) mode["thrash_pass_us"] = timing(run.thrash_us);
    if (p.touch_schedule) mode["touch_checksum"] = run.touch_sum;
    // The first real steps, as the daemon meets them after its warm-up.
    const double median = mode["total_us"]["p50"].get<double>();
    json steps = json::array();
    for (int k = 0; k < o.first_steps && k < static_cast<int>(run.steps.size()); ++k) {
      json s = sample_json(run.steps[static_cast<std::size_t>(k)]);
      s["ratio_to_median"] = run.steps[static_cast<std::size_t>(k)].total_us / median;
      steps.push_back(s);
    }
    json f{{"warm_up", to_string(o.warm_up)}, {"median_total_us", median}, {"steps", steps}};
    // The first step whose QP iterates (constraints enter): its code runs
    // for the first time there unless the warm-up ran it.
    std::vector<double> iterating;
    int first_iterating = -1;
    for (std::size_t k = 0; k < run.steps.size(); ++k) {
      if (run.steps[k].qp_iterations == 0) continue;
      if (first_iterating < 0)
        first_iterating = static_cast<int>(k);
      else
        iterating.push_back(run.steps[k].total_us);
    }
    if (first_iterating >= 0 && !iterating.empty()) {
      const StepSample& s = run.steps[static_cast<std::size_t>(first_iterating)];
      json first_iterating_step = sample_json(s);
      first_iterating_step["step"] = first_iterating;
      first_iterating_step["median_total_us_of_iterating_steps"] = ex::percentile(iterating, 50.0);
      first_iterating_step["ratio_to_median"] = s.total_us / ex::percentile(iterating, 50.0);
      f["first_iterating_step"] = first_iterating_step;
    }
    if (o.warm_up != WarmUp::kNone) {
      f["warm_up_us"] = run.warm_up_us;
      f["warm_up_minor_faults"] = run.warm_up_faults;
      f["warm_up_step"] = sample_json(run.warm_up);
    }
    first[m.name] = f;
    modes[m.name] = mode;
  }
  return json{{"modes", modes}, {"first_steps", first}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-bench-step: closed-loop timing of the control step and its parts, as JSON"};
  int repeats = 3, warmup = 10;
  app.add_option("--runs", repeats, "closed-loop runs per configuration (hot loop; 0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  app.add_option("--warmup", warmup, "steps left out at the start of each run")
      ->capture_default_str()
      ->check(CLI::Range(0, 300));
  PacedOptions paced;
  app.add_option("--periodic-steps", paced.steps,
                 "steps per periodic mode and configuration, one per period (0: no periodic modes)")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  const std::size_t llc_bytes = reported_llc_bytes();
  double thrash_mib = static_cast<double>(default_thrash_bytes()) / static_cast<double>(kMiB);
  app.add_option("--thrash-mib", thrash_mib,
                 "buffer written between the steps of periodic_thrash, MiB (default: twice the reported "
                 "last-level cache, at most 64; 0: no periodic_thrash mode)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 4096.0));
  app.add_option("--first-steps", paced.first_steps, "first real steps reported per mode")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  std::string warm_up = "full";
  app.add_option("--warm-up", warm_up,
                 "before the first real step: none, one-step (one step at the start state, then reset) or "
                 "full (SkillController::warm_up, as the daemon does)")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "one-step", "full"}));
  app.add_flag("--touch-schedule", paced.touch_schedule,
               "periodic modes: read each step's GP schedule window just before the step, untimed");
  int cpu = -1;
  app.add_option("--cpu", cpu, "pin the process to this CPU (sched_setaffinity; -1: not pinned)")
      ->capture_default_str()
      ->check(CLI::Range(-1, 1023));
  std::vector<std::string> only;
  app.add_option("--configuration", only, "run only these configurations (planar-joint, planar-task, wam-task)")
      ->check(CLI::IsMember({"planar-joint", "planar-task", "wam-task"}));
  int horizon = 0;
  app.add_option("--horizon", horizon,
                 "run every configuration with this horizon N instead of its own (0: its own); a shape that is "
                 "not built is refused, naming the built ones")
      ->capture_default_str()
      ->check(CLI::Range(0, gpmpc::core::kMaxHorizon));
  bool beyond_paper = false;
  app.add_flag("--beyond-paper", beyond_paper,
               "also time each configuration with the adaptive model, and with the torque-rate cost and limit "
               "(hot loop, --runs runs each)");
  CLI11_PARSE(app, argc, argv);
  paced.warmup = warmup;
  paced.warm_up = warm_up == "none" ? WarmUp::kNone : warm_up == "one-step" ? WarmUp::kOneStep : WarmUp::kFull;
  paced.thrash_bytes = static_cast<std::size_t>(thrash_mib * static_cast<double>(kMiB));
  try {
    if (cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(cpu, &set);
      if (sched_setaffinity(0, sizeof(set), &set) != 0)
        throw std::runtime_error("cannot pin to CPU " + std::to_string(cpu));
    }
    std::unique_ptr<CacheThrasher> thrasher;
    if (paced.steps > 0 && paced.thrash_bytes > 0) {
      thrasher = std::make_unique<CacheThrasher>(paced.thrash_bytes);
      thrasher->pass();
    }
    const auto wanted = [&](const std::string& name) {
      return only.empty() || std::find(only.begin(), only.end(), name) != only.end();
    };
    std::vector<ex::Experiment> experiments;
    if (wanted("planar-joint")) experiments.push_back(ex::planar_joint_experiment(false));
    if (wanted("planar-task")) experiments.push_back(ex::planar_task_experiment(1.0, false));
    if (wanted("wam-task")) experiments.push_back(wam_task_experiment());
    if (horizon > 0)
      for (ex::Experiment& e : experiments) {
        e.spec.horizon = horizon;
        core::validate(e.spec);  // a shape that is not built is refused here, naming the built ones
      }
    json results = json::array();
    for (const ex::Experiment& e : experiments) {
      // The periodic modes first, while the configuration is new to the process, as in the daemon.
      json paced_result;
      if (paced.steps > 0) paced_result = bench_paced(e, paced, thrasher.get());
      json r = repeats > 0 ? bench(e, repeats, warmup) : json{{"configuration", e.name}};
      const int qp_size = core::joint_count(e.spec.model) * e.spec.horizon;
      r["llt_floor_us"] = llt_floor(qp_size, 400);
      if (r.contains("qp_us")) {
        r["qp_median_over_llt_floor"] = r["qp_us"]["median"].get<double>() / r["llt_floor_us"]["median"].get<double>();
      }
      if (beyond_paper && repeats > 0) r["beyond_paper"] = bench_beyond_paper(e, repeats, warmup);
      if (paced.steps > 0) {
        r["period_s"] = e.spec.period_s;
        r["modes"] = paced_result["modes"];
        r["first_steps"] = paced_result["first_steps"];
      }
      results.push_back(r);
    }
    json out{
        {"benchmark", "gpmpc-bench-step"},
        {"timer", "the controller's own step timing (steady_clock), microseconds"},
        {"wam_task",
         "circle r = 0.1 m in the y-z plane starting at the tool point of q = (0, 0.8, 0, 1.6) rad, 4 s; noise std "
         "0.005 m; torque limits = URDF effort (60, 60, 45, 30) N m; joint limits = Barrett's stops; R_tau = "
         "0.005; joint velocity damping 1e-3"},
        {"cpu", cpu},
        {"periodic_steps", paced.steps},
        {"warm_up", to_string(paced.warm_up)},
        {"touch_schedule", paced.touch_schedule},
        {"llc_bytes_reported", llc_bytes},
        {"thrash_bytes", thrasher ? thrasher->bytes() : 0},
        {"configurations", results}};
    if (thrasher) out["thrash_checksum"] = thrasher->checksum();
    std::cout << out.dump(2) << std::endl;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-bench-step: %s\n", e.what());
    return 1;
  }
  return 0;
}
