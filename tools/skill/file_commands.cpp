// gpmpc-skill train and info: skill files written and read, no bus.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gpmpc/core/gp/time_gp.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/skill_file.hpp"
#include "skill_commands.hpp"

namespace gpmpc::tools::skill {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// CPU time of this thread, s: what the work cost on a shared machine, where
// the wall clock also counts the other processes' turns.
double thread_cpu_s() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

std::string fixed(double value, int digits) {
  std::ostringstream text;
  text << std::fixed << std::setprecision(digits) << value;
  return text.str();
}

std::string megabytes(std::uint64_t bytes) { return fixed(static_cast<double>(bytes) / 1e6, 1) + " MB"; }

void progress(const std::string& line) { std::cerr << kProgram << ": " << line << std::endl; }

// ----------------------------------------------------------------- train

struct TrainOptions {
  std::string config;
  std::string out;
  bool force = false;
};

int run_train(const TrainOptions& o) {
  namespace fs = std::filesystem;
  try {
    if (!o.force && fs::symlink_status(o.out).type() != fs::file_type::not_found) {
      std::cerr << kProgram << ": " << o.out << " exists already; --force replaces it\n";
      return kExitFailure;
    }
    Clock::time_point start = Clock::now();
    const setup::SystemConfig config = setup::load_config(o.config);
    for (const std::string& warning : config.warnings) progress("warning: " + warning);
    const core::SkillSpec& spec = config.skill;
    progress("read " + o.config + ": skill '" + spec.name + "' for " + setup::arm_identity(spec.model) + ", " +
             std::to_string(spec.outputs.size()) + " outputs, horizon N = " + std::to_string(spec.horizon) + " (" +
             fixed(seconds_since(start), 3) + " s)");

    // The GPs alone first, so that the line after says what the schedules
    // cost; the controller trains its own from the same data.
    start = Clock::now();
    std::size_t samples = 0;
    for (std::size_t i = 0; i < spec.outputs.size(); ++i) {
      try {
        const core::TimeGp gp(spec.outputs[i].gp, spec.outputs[i].training);
        samples += spec.outputs[i].training.times_s.size();
      } catch (const core::SetupError& e) {
        std::cerr << kProgram << ": output " << i << " (" << spec.outputs[i].name << "): " << e.what() << "\n";
        return kExitFailure;
      }
    }
    progress("trained " + std::to_string(spec.outputs.size()) + " GPs on " + std::to_string(samples) + " samples (" +
             fixed(seconds_since(start), 3) + " s)");

    start = Clock::now();
    const std::unique_ptr<core::SkillController> controller =
        core::make_skill_controller(spec, config.run.hold_damping_nms);
    std::size_t schedule_bytes = 0;
    for (int i = 0; i < controller->num_outputs(); ++i) schedule_bytes += controller->schedule(i).memory_bytes();
    const double train_s = seconds_since(start);
    progress("schedules built: " + std::to_string(controller->num_outputs()) + " x " +
             std::to_string(controller->schedule(0).num_steps()) + " steps, " + megabytes(schedule_bytes) + " (" +
             fixed(train_s, 3) + " s for the controller)");

    start = Clock::now();
    const setup::SkillFileWritten written = setup::write_skill_file(o.out, config, *controller, o.force);
    const double write_s = seconds_since(start);
    // Read back through the loader the programs use: a file they would
    // refuse is not left behind as if it were fine.
    start = Clock::now();
    try {
      (void)setup::read_skill_file(o.out);
    } catch (const setup::SkillFileError&) {
      std::error_code ignored;
      fs::remove(o.out, ignored);
      throw;
    }
    progress("written " + o.out + ": " + megabytes(written.file_bytes) + " in " + fixed(write_s, 3) +
             " s, read back and checked in " + fixed(seconds_since(start), 3) + " s");
    return 0;
  } catch (const setup::ConfigError& e) {
    std::cerr << kProgram << ": " << e.what() << "\n";
  } catch (const setup::SkillFileError& e) {
    std::cerr << kProgram << ": " << e.what() << "\n";
  } catch (const core::SetupError& e) {
    std::cerr << kProgram << ": " << o.config << ": " << e.what() << "\n";
  }
  return kExitFailure;
}

// ------------------------------------------------------------------ info

struct InfoOptions {
  std::string file;
  bool json = false;
  bool toml = false;
  int time_repeats = 0;
};

std::string hex64(std::uint64_t value) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(value));
  return text;
}

struct LoadTiming {
  double read_min_s = 0.0, read_median_s = 0.0;    // read_skill_file
  double build_min_s = 0.0, build_median_s = 0.0;  // setup::make_skill_controller
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

LoadTiming time_load(const std::string& file, int repeats) {
  std::vector<double> read, build;
  for (int i = 0; i < repeats; ++i) {
    Clock::time_point start = Clock::now();
    setup::SkillFile skill = setup::read_skill_file(file);
    read.push_back(seconds_since(start));
    start = Clock::now();
    const std::unique_ptr<core::SkillController> controller = setup::make_skill_controller(std::move(skill));
    build.push_back(seconds_since(start));
  }
  return {*std::min_element(read.begin(), read.end()), median(read), *std::min_element(build.begin(), build.end()),
          median(build)};
}

nlohmann::json to_json(const setup::SkillFile& f) {
  const core::SkillSpec& s = f.spec;
  nlohmann::json outputs = nlohmann::json::array();
  for (const setup::TrainingSummary::Output& o : f.summary.outputs)
    outputs.push_back({{"name", o.name},
                       {"samples", o.samples},
                       {"sigma_f", o.sigma_f},
                       {"length_scale_s", o.length_scale_s},
                       {"noise_std_min", o.noise_std_min},
                       {"noise_std_max", o.noise_std_max}});
  std::uint64_t schedule_bytes = 0;
  for (const core::HorizonScheduleData& d : f.schedules) schedule_bytes += d.memory_bytes();
  nlohmann::json j = {
      {"file", f.path},
      {"file_bytes", f.file_bytes},
      {"format_version", f.header.format_version},
      {"payload_bytes", f.header.payload_bytes},
      {"checksum_xxh3_64", hex64(f.header.checksum)},
      {"checksum_verified", true},
      {"name", f.name},
      {"arm", f.arm},
      {"config_source", f.config_source},
      {"joints", core::joint_count(s.model)},
      {"outputs", s.outputs.size()},
      {"space", core::to_string(s.space)},
      {"horizon", s.horizon},
      {"period_s", s.period_s},
      {"duration_s", s.duration_s},
      {"steps", f.schedules.empty() ? 0 : f.schedules.front().num_steps()},
      {"covariance", core::to_string(s.covariance)},
      {"schedule_bytes", schedule_bytes},
      {"training", {{"from_demonstrations", f.summary.from_demonstrations}, {"outputs", outputs}}},
  };
  if (f.summary.from_demonstrations) {
    j["training"]["demonstrations_file"] = f.summary.demonstrations_file;
    j["training"]["demonstrations"] = f.summary.demonstration_count;
    j["training"]["duration_s"] = f.summary.demonstration_duration_s;
    j["training"]["alignment"] = f.summary.alignment;
  }
  return j;
}

void print_text(const setup::SkillFile& f, std::ostream& out) {
  const core::SkillSpec& s = f.spec;
  const int steps = f.schedules.empty() ? 0 : f.schedules.front().num_steps();
  std::uint64_t schedule_bytes = 0;
  for (const core::HorizonScheduleData& d : f.schedules) schedule_bytes += d.memory_bytes();
  out << "file          " << f.path << " (" << megabytes(f.file_bytes) << ")\n"
      << "format        version " << f.header.format_version << ", payload " << f.header.payload_bytes
      << " bytes, XXH3-64 " << hex64(f.header.checksum) << " (verified)\n"
      << "skill         " << f.name << "\n"
      << "arm           " << f.arm << "\n"
      << "trained from  " << f.config_source << "\n"
      << "shape         " << core::joint_count(s.model) << " joints, " << s.outputs.size() << " outputs ("
      << core::to_string(s.space) << " space), horizon N = " << s.horizon << ", period " << s.period_s
      << " s, duration " << s.duration_s << " s, " << steps << " steps, " << core::to_string(s.covariance)
      << " covariance\n"
      << "schedules     " << f.schedules.size() << " x " << steps << " steps, " << megabytes(schedule_bytes) << "\n";
  if (f.summary.from_demonstrations)
    out << "demonstrations " << f.summary.demonstration_count << " from " << f.summary.demonstrations_file << ", "
        << f.summary.demonstration_duration_s << " s after " << f.summary.alignment << " alignment\n";
  else
    out << "demonstrations none (a built-in skill's targets)\n";
  for (const setup::TrainingSummary::Output& o : f.summary.outputs)
    out << "output        " << o.name << ": " << o.samples << " samples, sigma_f " << o.sigma_f << ", l "
        << o.length_scale_s << " s, noise std " << o.noise_std_min << " to " << o.noise_std_max << "\n";
}

int run_info(const InfoOptions& o) {
  try {
    const setup::SkillFile f = setup::read_skill_file(o.file);
    LoadTiming timing;
    if (o.time_repeats > 0) timing = time_load(o.file, o.time_repeats);
    if (o.json) {
      nlohmann::json j = to_json(f);
      if (o.time_repeats > 0)
        j["load_time"] = {{"repeats", o.time_repeats},
                          {"read_min_s", timing.read_min_s},
                          {"read_median_s", timing.read_median_s},
                          {"controller_min_s", timing.build_min_s},
                          {"controller_median_s", timing.build_median_s}};
      if (o.toml) j["config_toml"] = f.config_toml;
      // A path or configuration source that is not UTF-8 is shown with replacements.
      std::cout << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
      return 0;
    }
    print_text(f, std::cout);
    if (o.time_repeats > 0)
      std::cout << "load time     read and checked " << fixed(timing.read_min_s, 4) << " s (median "
                << fixed(timing.read_median_s, 4) << "), controller built " << fixed(timing.build_min_s, 4)
                << " s (median " << fixed(timing.build_median_s, 4) << "), best and median of " << o.time_repeats
                << "\n";
    if (o.toml) std::cout << "\n" << f.config_toml;
    return 0;
  } catch (const setup::SkillFileError& e) {
    std::cerr << kProgram << ": " << e.what() << "\n";
  }
  return kExitFailure;
}

// ----------------------------------------------------------------- bench

struct BenchOptions {
  std::vector<std::string> configs;
  std::string folder = ".";
  int repeats = 5;
};

// Training against loading, alternated in one process so that both meet
// the same machine: per configuration, `repeats` rounds of (train the
// controller; read the file written in round 0 and build its controller).
int run_bench(const BenchOptions& o) {
  namespace fs = std::filesystem;
  try {
    std::cout << "config,file_mb,train_min_s,train_median_s,load_min_s,load_median_s,read_min_s,build_min_s,"
                 "train_cpu_min_s,load_cpu_min_s\n";
    for (const std::string& path : o.configs) {
      const setup::SystemConfig config = setup::load_config(path);
      const fs::path file =
          fs::path(o.folder) / (fs::path(path).stem().string() + ".bench" + setup::kSkillFileExtension);
      std::vector<double> train, load, read, build, train_cpu, load_cpu;
      std::uint64_t bytes = 0;
      for (int round = 0; round < o.repeats; ++round) {
        Clock::time_point start = Clock::now();
        double cpu = thread_cpu_s();
        const std::unique_ptr<core::SkillController> trained =
            core::make_skill_controller(config.skill, config.run.hold_damping_nms);
        train.push_back(seconds_since(start));
        train_cpu.push_back(thread_cpu_s() - cpu);
        if (round == 0) bytes = setup::write_skill_file(file.string(), config, *trained, true).file_bytes;
        start = Clock::now();
        cpu = thread_cpu_s();
        setup::SkillFile skill = setup::read_skill_file(file.string());
        read.push_back(seconds_since(start));
        const Clock::time_point built = Clock::now();
        const std::unique_ptr<core::SkillController> loaded = setup::make_skill_controller(std::move(skill));
        build.push_back(seconds_since(built));
        load.push_back(seconds_since(start));
        load_cpu.push_back(thread_cpu_s() - cpu);
      }
      fs::remove(file);
      std::cout << path << "," << fixed(static_cast<double>(bytes) / 1e6, 2) << ","
                << fixed(*std::min_element(train.begin(), train.end()), 4) << "," << fixed(median(train), 4) << ","
                << fixed(*std::min_element(load.begin(), load.end()), 4) << "," << fixed(median(load), 4) << ","
                << fixed(*std::min_element(read.begin(), read.end()), 4) << ","
                << fixed(*std::min_element(build.begin(), build.end()), 4) << ","
                << fixed(*std::min_element(train_cpu.begin(), train_cpu.end()), 4) << ","
                << fixed(*std::min_element(load_cpu.begin(), load_cpu.end()), 4) << std::endl;
    }
    return 0;
  } catch (const setup::ConfigError& e) {
    std::cerr << kProgram << ": " << e.what() << "\n";
  } catch (const setup::SkillFileError& e) {
    std::cerr << kProgram << ": " << e.what() << "\n";
  } catch (const core::SetupError& e) {
    std::cerr << kProgram << ": " << e.what() << "\n";
  }
  return kExitFailure;
}

}  // namespace

void add_file_commands(CLI::App& program, Commands& commands) {
  const auto train = std::make_shared<TrainOptions>();
  CLI::App* t = program.add_subcommand("train", "train a configuration's skill and write it to a skill file");
  t->add_option("config", train->config, "the configuration (TOML) whose skill is trained")->required();
  t->add_option("--out,-o", train->out, "the skill file to write (.gpskill)")->required();
  t->add_flag("--force", train->force, "replace an existing file");
  commands.push_back({t, [train] { return run_train(*train); }});

  const auto info = std::make_shared<InfoOptions>();
  CLI::App* i = program.add_subcommand("info", "show a skill file's header, skill, arm and training, checked");
  i->add_option("file", info->file, "the skill file")->required();
  i->add_flag("--json", info->json, "print JSON instead of text");
  i->add_flag("--toml", info->toml, "also print the configuration it was trained from");
  i->add_option("--time", info->time_repeats,
                "also time loading (reading, checking, building the controller), best and median of this many")
      ->check(CLI::Range(1, 1000));
  commands.push_back({i, [info] { return run_info(*info); }});

  const auto bench = std::make_shared<BenchOptions>();
  CLI::App* b = program.add_subcommand(
      "bench", "time training against loading from a skill file, alternated, and print CSV (min and median)");
  b->add_option("configs", bench->configs, "the configurations (TOML)")->required();
  b->add_option("--folder", bench->folder, "where the skill files are written (and removed after)");
  b->add_option("--repeats", bench->repeats, "rounds per configuration")->check(CLI::Range(1, 100));
  commands.push_back({b, [bench] { return run_bench(*bench); }});
}

}  // namespace gpmpc::tools::skill
