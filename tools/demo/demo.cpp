// gpmpc-demo: what the GP learns from a demonstrated joint-space skill.
//
// Built-in default: the planar arm's joint-space skill in the set-up of the
// paper's first experiment (sigma_f = 30, l = 0.2 s, noise std 1e3 on
// [0, 2) s, 0.75 on [2, 4) s, 0.05 after; 50 Hz training, 100 Hz control,
// horizon N = 20). Trains one GP per joint, precomputes the horizon cost
// schedule the controller reads every step, prints what it learned and
// writes a CSV and a plot of the mean and its ±2σ band.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "gpmpc/core/gp/horizon_schedule.hpp"
#include "gpmpc/core/skill/paper_skills.hpp"
#include "gpmpc/experiment/python_scripts.hpp"

namespace {

namespace core = gpmpc::core;
constexpr int kHorizon = 20;
constexpr int kJoints = 2;

// The demonstrated reference, rad: the built-in planar-joint skill's, the
// paper's eq. (26) after its start value held for 2 s.
double reference(int joint, double t_s) { return core::planar_joint_reference(t_s)[static_cast<std::size_t>(joint)]; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-demo: train the GP cost model on the built-in planar joint-space skill and show what it learned"};
  std::string out_dir = "out/demo";
  double duration_s = 8.0;
  bool diagonal = false;
  bool plot = true;
  app.add_option("--out", out_dir, "folder for gp_demo.csv and gp_demo.png")->capture_default_str();
  app.add_option("--duration", duration_s, "skill duration, s")->capture_default_str()->check(CLI::Range(2.5, 60.0));
  app.add_flag("--diagonal", diagonal, "invert only the diagonal of the horizon covariance");
  app.add_flag("!--no-plot", plot, "write the CSV only");
  CLI11_PARSE(app, argc, argv);

  const double training_period_s = 0.02;
  const std::vector<core::NoiseRegion> regions = {{0.0, 1e3}, {2.0, 0.75}, {4.0, 0.05}};
  core::GpSettings settings;
  settings.sigma_f = 30.0;
  settings.length_scale_s = 0.2;
  core::HorizonGrid grid;
  grid.period_s = 0.01;
  grid.num_steps = static_cast<int>(std::lround(duration_s / grid.period_s)) + 1;
  core::HorizonScheduleOptions options;
  options.covariance = diagonal ? core::HorizonCovariance::kDiagonal : core::HorizonCovariance::kFull;

  std::printf("gpmpc demo: GP cost model of a planar joint-space skill (%d joints, %.1f s)\n", kJoints, duration_s);
  std::printf("  kernel sigma_f = %.1f, l = %.2f s; noise std 1e3 on [0,2) s, 0.75 on [2,4) s, 0.05 after\n",
              settings.sigma_f, settings.length_scale_s);
  std::printf("  training at %.0f Hz, control at %.0f Hz, horizon N = %d, %s covariance\n\n", 1.0 / training_period_s,
              1.0 / grid.period_s, kHorizon, core::to_string(options.covariance));

  std::vector<core::TimeGp> gps;
  std::vector<core::HorizonSchedule<kHorizon>> schedules;
  for (int j = 0; j < kJoints; ++j) {
    core::GpTrainingData data;
    for (int i = 0; i * training_period_s <= duration_s + 1e-9; ++i) data.times_s.push_back(i * training_period_s);
    for (double t : data.times_s) data.targets.push_back(reference(j, t));
    data.noise_variances = core::noise_variances_by_region(data.times_s, regions);
    const auto start = std::chrono::steady_clock::now();
    gps.emplace_back(settings, std::move(data));
    schedules.emplace_back(gps.back(), grid, options);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const auto& c = schedules.back().conditioning();
    std::printf("  joint %d: %d samples trained, %d-step schedule precomputed in %.0f ms (%.1f MiB)\n", j + 1,
                gps.back().num_samples(), schedules.back().num_steps(), ms,
                static_cast<double>(schedules.back().data().memory_bytes()) / (1 << 20));
    std::printf(
        "           condition number of the inverted windows: position %.3g .. %.3g (median %.3g), "
        "velocity %.3g .. %.3g\n",
        c.position.min, c.position.max, c.position.median, c.velocity.min, c.velocity.max);
  }

  std::printf("\n  what the controller reads at the first horizon step of each control step:\n");
  std::printf("  %6s", "t [s]");
  for (int j = 0; j < kJoints; ++j) std::printf(" | q%d ref   mean    2sd    dq mean", j + 1);
  std::printf("\n");
  for (int k = 0; k < grid.num_steps; k += 50) {
    std::printf("  %6.2f", k * grid.period_s);
    for (int j = 0; j < kJoints; ++j) {
      const auto w = schedules[j].window(k);
      const double t = w.time_s + grid.period_s;
      std::printf(" | %6.3f %6.3f %7.3g %8.3f", reference(j, t), w.position_mean(0), 2 * w.position_std(0),
                  w.velocity_mean(0));
    }
    std::printf("\n");
  }

  std::filesystem::create_directories(out_dir);
  const std::string csv = out_dir + "/gp_demo.csv";
  std::ofstream f(csv);
  f << "t_s";
  for (int j = 1; j <= kJoints; ++j)
    f << ",q" << j << "_ref,q" << j << "_mean,q" << j << "_std,q" << j << "_latent_std,dq" << j << "_mean,dq" << j
      << "_std";
  f << "\n";
  for (int k = 0; k < grid.num_steps; ++k) {
    const double t = k * grid.period_s;
    f << t;
    for (int j = 0; j < kJoints; ++j) {
      const auto& gp = gps[j];
      f << "," << reference(j, t) << "," << gp.mean(t) << "," << std::sqrt(gp.variance(t) + gp.noise_variance(t)) << ","
        << std::sqrt(std::max(0.0, gp.variance(t))) << "," << gp.velocity_mean(t) << ","
        << std::sqrt(std::max(0.0, gp.velocity_variance(t)) + gp.velocity_noise_variance(t));
    }
    f << "\n";
  }
  f.close();
  if (!f) {
    std::fprintf(stderr, "gpmpc-demo: could not write %s\n", csv.c_str());
    return 1;
  }
  std::printf("\n  wrote %s\n", csv.c_str());

  if (plot) {
    const std::string png = out_dir + "/gp_demo.png";
    const std::string command = gpmpc::experiment::python_command(GPMPC_PLOT_DIR "/plot_gp_demo.py", {csv, png});
    if (std::system(command.c_str()) == 0) {
      std::printf("  wrote %s\n", png.c_str());
    } else {
      std::fprintf(stderr, "gpmpc-demo: plotting failed (needs python3-matplotlib; the CSV is complete): %s\n",
                   command.c_str());
      return 1;
    }
  }
  return 0;
}
