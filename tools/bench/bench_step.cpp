// gpmpc-bench-step: time of the full control step in closed loop, and of its
// parts (GP read, condensing, QP), for three configurations:
//   planar-joint  the paper's IV.A.1 skill, N = 20
//   planar-task   the paper's IV.A.2 skill, N = 20
//   wam-task      the 4-DOF WAM tracking a 3-D tool-point circle, N = 45
// Each runs the whole skill against the simulated true arm (the experiment
// runner's closed loop); the first --warmup steps of each run are left out
// (caches, first cold QP). Prints JSON; the times are the controller's own
// (SkillStepOutput: gp_read_us, condense_us, qp_us, total_us).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "gpmpc/experiment/closed_loop.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/experiment/metrics.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"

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
              {"p99", ex::percentile(v, 99.0)},
              {"max", *std::max_element(v.begin(), v.end())}};
}

json bench(const ex::Experiment& e, int repeats, int warmup) {
  std::vector<double> total, gp_read, condense, qp;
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
      iterations += s.qp_iterations;
      iterations_max = std::max(iterations_max, s.qp_iterations);
      relaxed += s.relaxed ? 1 : 0;
      fallback += s.fallback != core::MpcFallback::kNone ? 1 : 0;
    }
  }
  if (total.empty()) throw std::runtime_error("no steps left after the warm-up");
  return json{{"configuration", e.name},
              {"joints", core::joint_count(e.spec.model.kind)},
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
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-bench-step: closed-loop timing of the control step and its parts, as JSON"};
  int repeats = 3, warmup = 10;
  app.add_option("--runs", repeats, "closed-loop runs per configuration")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  app.add_option("--warmup", warmup, "steps left out at the start of each run")
      ->capture_default_str()
      ->check(CLI::Range(0, 300));
  CLI11_PARSE(app, argc, argv);
  try {
    json results = json::array();
    results.push_back(bench(ex::planar_joint_experiment(false), repeats, warmup));
    results.push_back(bench(ex::planar_task_experiment(1.0, false), repeats, warmup));
    results.push_back(bench(wam_task_experiment(), repeats, warmup));
    json out{
        {"benchmark", "gpmpc-bench-step"},
        {"timer", "the controller's own step timing (steady_clock), microseconds"},
        {"wam_task",
         "circle r = 0.1 m in the y-z plane starting at the tool point of q = (0, 0.8, 0, 1.6) rad, 4 s; noise std "
         "0.005 m; torque limits = URDF effort (60, 60, 45, 30) N m; joint limits = Barrett's stops; R_tau = "
         "0.005; joint velocity damping 1e-3"},
        {"configurations", results}};
    std::cout << out.dump(2) << std::endl;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-bench-step: %s\n", e.what());
    return 1;
  }
  return 0;
}
