// gpmpc-sweep: a sweep file (config/sweeps/README.md) expanded into one
// gpmpc-experiment run per combination of its axes, run on the local cores
// or on other machines by GNU parallel, or as a Slurm job array, and the
// runs' summaries merged into one table.
//
//   gpmpc-sweep plan SWEEP.toml [--out DIR]       write DIR's plan, print one command line per run
//   gpmpc-sweep run SWEEP.toml [--out DIR] [--jobs N] [--sshlogin S]... [--sshloginfile F] [--return-results]
//   gpmpc-sweep collect DIR                       DIR/results.csv, results.md and plots/
//
// DIR (default out/sweeps/<name>) holds plan.json, commands.txt (the
// printed lines), jobs.tsv (parallel's input), slurm.sh, joblog (parallel's)
// and runs/<id>/ with each run's config.toml, run.log and outputs.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "gpmpc/experiment/lasa_experiment.hpp"
#include "gpmpc/experiment/python_scripts.hpp"
#include "gpmpc/setup/config.hpp"
#include "gpmpc/setup/sweep.hpp"

namespace {

namespace fs = std::filesystem;
using gpmpc::experiment::shell_quoted;
using json = nlohmann::json;

constexpr int kExitInvalid = 2;
constexpr const char* kHugePageTunable = "glibc.malloc.hugetlb=1";

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

// FNV-1a: a fingerprint that stays the same from build to build.
std::uint64_t fingerprint(const std::string& text, std::uint64_t hash = 1469598103934665603ULL) {
  for (unsigned char c : text) hash = (hash ^ c) * 1099511628211ULL;
  return hash;
}

fs::path programs_folder() { return fs::canonical("/proc/self/exe").parent_path(); }

struct Plan {
  gpmpc::setup::Sweep sweep;
  fs::path out;  // absolute
  std::vector<std::string> commands;
  std::string jobs_tsv;
  std::string fingerprint_hex;
};

fs::path run_folder(const Plan& plan, const gpmpc::setup::SweepRun& run) { return plan.out / "runs" / run.id; }

Plan make_plan(const fs::path& sweep_file, const std::string& out_option) {
  Plan plan;
  plan.sweep = gpmpc::setup::load_sweep(sweep_file);
  plan.out = fs::absolute(out_option.empty() ? fs::path("out/sweeps") / plan.sweep.name : fs::path(out_option))
                 .lexically_normal();
  const fs::path experiment = programs_folder() / "gpmpc-experiment";
  if (!fs::is_regular_file(experiment))
    throw std::runtime_error(experiment.string() +
                             " is missing: every run is a gpmpc-experiment beside gpmpc-sweep "
                             "(cmake --build build)");
  // The program's bytes are in the fingerprint: a rebuild that changes
  // what a run computes must not resume on the old build's results.
  std::uint64_t hash = fingerprint(read_text(experiment), fingerprint(plan.out.string()));
  for (const auto& run : plan.sweep.runs) {
    // Each run in its own folder, so that the summary's "config" is the
    // same word in every sweep, and its log beside its outputs.
    const std::string command = "cd " + shell_quoted(run_folder(plan, run).string()) + " && rm -f summary.json && " +
                                shell_quoted(experiment.string()) +
                                (run.experiment == gpmpc::setup::kOwnConfigExperiment ? "" : " " + run.experiment) +
                                " --config config.toml --out . --no-plot > run.log 2>&1";
    plan.commands.push_back(command);
    plan.jobs_tsv += run_folder(plan, run).string() + '\t' + run.id + '\t' + command + '\n';
    hash = fingerprint(run.config_toml, fingerprint(command, hash));
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  plan.fingerprint_hex = hex;
  return plan;
}

std::string slurm_script(const Plan& plan) {
  const std::string n = std::to_string(plan.sweep.runs.size());
  const std::string jobs = shell_quoted((plan.out / "jobs.tsv").string());
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# The " << n << " runs of sweep " << plan.sweep.name << " as a Slurm job array: task K runs the K-th\n"
    << "# run (line K of jobs.tsv: its folder, id and command, line K of commands.txt). Submit with `sbatch "
    << (plan.out / "slurm.sh").string() << "`; cap the tasks running\n"
    << "# at once with `sbatch --array=1-" << n << "%16 …`. A task whose run already has its\n"
    << "# summary.json returns at once, so resubmitting the array finishes an interrupted sweep.\n"
    << "#SBATCH --job-name=gpmpc-" << gpmpc::setup::sweep_label_for_id(plan.sweep.name) << '\n'
    << "#SBATCH --array=1-" << n << '\n'
    << "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n"
    << "#SBATCH --output=" << (plan.out / "slurm-%a.out").string() << '\n'
    << "set -u\n"
    << ": \"${SLURM_ARRAY_TASK_ID:?run by sbatch, or with SLURM_ARRAY_TASK_ID=K for one run}\"\n"
    << "# Huge pages for the run's large allocations, as gpmpc-sweep run gives them (tools/sweep/README.md).\n"
    << "export GLIBC_TUNABLES=\"${GLIBC_TUNABLES-" << kHugePageTunable << "}\"\n"
    << "IFS=$'\\t' read -r dir id line < <(sed -n \"${SLURM_ARRAY_TASK_ID}p\" " << jobs << ")\n"
    << "[ -n \"${line:-}\" ] || { echo \"no run $SLURM_ARRAY_TASK_ID in " << n << "\" >&2; exit 2; }\n"
    << "if [ -f \"$dir/summary.json\" ]; then echo \"$dir: finished before\"; exit 0; fi\n"
    << "eval \"$line\"\n"
    << "status=$?\n"
    << "[ $status -eq 0 ] || { echo \"$id: exit $status\" >&2; tail -n 20 \"$dir/run.log\" >&2; }\n"
    << "exit $status\n";
  return s.str();
}

json plan_json(const Plan& plan) {
  json j;
  j["sweep"] = plan.sweep.name;
  j["sweep_file"] = fs::absolute(plan.sweep.file).lexically_normal().string();
  j["base"] = plan.sweep.base;
  j["fingerprint"] = plan.fingerprint_hex;
  j["axes"] = json::array();
  for (const auto& a : plan.sweep.axes) j["axes"].push_back({{"name", a.name}, {"key", a.key}, {"labels", a.labels}});
  j["runs"] = json::array();
  for (std::size_t i = 0; i < plan.sweep.runs.size(); ++i) {
    const auto& run = plan.sweep.runs[i];
    json axes = json::object();
    for (const auto& [name, label] : run.axis_labels) axes[name] = label;
    json r = {{"seq", i + 1},
              {"id", run.id},
              {"dir", "runs/" + run.id},
              {"experiment", run.experiment},
              {"axes", axes},
              {"command", plan.commands[i]}};
    if (!run.problem.empty()) r["problem"] = run.problem;
    j["runs"].push_back(r);
  }
  return j;
}

// Writes the plan into its folder. A folder that holds another plan is
// refused: resuming it with this one would mix their runs.
void write_plan(const Plan& plan) {
  const fs::path plan_file = plan.out / "plan.json";
  if (fs::exists(plan_file)) {
    std::string theirs;
    try {
      theirs = json::parse(read_text(plan_file)).value("fingerprint", "");
    } catch (const json::exception&) {
    }
    if (theirs != plan.fingerprint_hex)
      throw gpmpc::setup::ConfigError(plan.out.string() +
                                      " holds another plan (the sweep, its base configuration or "
                                      "gpmpc-experiment changed since): give another --out, or remove the "
                                      "folder to start again");
  }
  fs::create_directories(plan.out / "runs");
  for (const auto& run : plan.sweep.runs) {
    fs::create_directories(run_folder(plan, run));
    write_text(run_folder(plan, run) / "config.toml", run.config_toml);
  }
  std::string commands;
  for (const auto& c : plan.commands) commands += c + '\n';
  write_text(plan.out / "commands.txt", commands);
  write_text(plan.out / "jobs.tsv", plan.jobs_tsv);
  write_text(plan.out / "slurm.sh", slurm_script(plan));
  fs::permissions(plan.out / "slurm.sh", fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  write_text(plan_file, plan_json(plan).dump(2) + '\n');
}

void print_problems(const Plan& plan) {
  for (const auto& run : plan.sweep.runs)
    if (!run.problem.empty())
      std::fprintf(stderr, "gpmpc-sweep: warning: run %s will fail on this machine: %s\n", run.id.c_str(),
                   run.problem.c_str());
}

// The last attempt of each job in parallel's joblog, by seq.
struct JobEnd {
  int exit = 0;
  int signal = 0;
  double runtime_s = 0;
};
std::map<int, JobEnd> read_joblog(const fs::path& file) {
  std::map<int, JobEnd> ends;
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, '\t')) fields.push_back(f);
    if (fields.size() < 8) continue;
    try {
      JobEnd e;
      e.runtime_s = std::stod(fields[3]);
      e.exit = std::stoi(fields[6]);
      e.signal = std::stoi(fields[7]);
      ends[std::stoi(fields[0])] = e;
    } catch (const std::exception&) {
    }
  }
  return ends;
}

// The end of a failed run's log: what it said before it stopped.
std::string log_tail(const fs::path& log, std::size_t lines) {
  std::ifstream in(log);
  std::vector<std::string> all;
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) all.push_back(line);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i)
    out += (out.empty() ? "" : "\n") + all[i];
  return out.empty() ? std::string("(run.log is empty or missing)") : out;
}

volatile sig_atomic_t g_child = 0;

void forward_signal(int signal_number) {
  if (g_child > 0) kill(g_child, signal_number);
}

int run_child(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    execvp(args[0], args.data());
    std::fprintf(stderr, "gpmpc-sweep: cannot start %s: %s (Debian package parallel; tools/install-deps.sh)\n", args[0],
                 std::strerror(errno));
    _exit(127);
  }
  g_child = pid;
  struct sigaction forward {};
  forward.sa_handler = forward_signal;
  sigaction(SIGINT, &forward, nullptr);
  sigaction(SIGTERM, &forward, nullptr);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  g_child = 0;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + WTERMSIG(status);
}

struct RunOptions {
  int jobs = 0;  // 0: one per core
  std::vector<std::string> sshlogins;
  std::string sshloginfile;
  bool return_results = false;
  bool dry_run = false;
};

int run_sweep(const Plan& plan, const RunOptions& o) {
  const fs::path joblog = plan.out / "joblog";
  const auto before = read_joblog(joblog);
  int finished_before = 0;
  for (const auto& [seq, end] : before) finished_before += end.exit == 0 && end.signal == 0;
  const int total = static_cast<int>(plan.sweep.runs.size());
  // Transparent huge pages for the runs' large allocations: building a WAM
  // controller touches some 160 MB, and a fresh process faults it in 4 KiB
  // at a time (a quarter of a LASA run). The user's own GLIBC_TUNABLES,
  // even empty, wins.
  setenv("GLIBC_TUNABLES", kHugePageTunable, 0);
  std::vector<std::string> argv = {
      "parallel", "--will-cite", "--joblog", joblog.string(), "--resume-failed", "--retries", "2", "--colsep", "\t"};
  argv.insert(argv.end(), {"--jobs", o.jobs > 0 ? std::to_string(o.jobs) : std::string("100%")});
  if (isatty(STDERR_FILENO)) argv.push_back("--bar");
  if (!o.sshlogins.empty() || !o.sshloginfile.empty()) argv.insert(argv.end(), {"--env", "GLIBC_TUNABLES"});
  for (const auto& login : o.sshlogins) argv.insert(argv.end(), {"--sshlogin", login});
  if (!o.sshloginfile.empty()) argv.insert(argv.end(), {"--sshloginfile", o.sshloginfile});
  if (o.return_results) {
    // parallel moves the files with rsync, which must be on every host.
    if (std::system("command -v rsync > /dev/null 2>&1") != 0)
      throw std::runtime_error("--return-results needs rsync here and on every host (Debian package rsync)");
    argv.insert(argv.end(), {"--transferfile", "{1}/config.toml", "--return", "{1}"});
  }
  // Column 3 is the command, unquoted; a line per finished run for logs
  // that are not a terminal.
  argv.push_back("{=3 uq() =}; status=$?; echo \"finished {2} (exit $status)\"; exit $status");
  argv.insert(argv.end(), {"::::", (plan.out / "jobs.tsv").string()});
  if (o.dry_run) {
    for (const auto& a : argv) std::printf("%s ", shell_quoted(a).c_str());
    std::printf("\n");
    return 0;
  }
  std::fprintf(stderr, "gpmpc-sweep: %s: %d runs into %s, %d finished before; joblog %s\n", plan.sweep.name.c_str(),
               total, plan.out.string().c_str(), finished_before, joblog.string().c_str());
  const int parallel_status = run_child(argv);

  const auto ends = read_joblog(joblog);
  int ok = 0;
  std::vector<std::string> failed, not_run;
  for (int seq = 1; seq <= total; ++seq) {
    const auto& run = plan.sweep.runs[static_cast<std::size_t>(seq - 1)];
    const auto it = ends.find(seq);
    if (it == ends.end()) {
      not_run.push_back(run.id);
    } else if (it->second.exit == 0 && it->second.signal == 0) {
      ++ok;
    } else {
      failed.push_back(run.id);
      std::fprintf(stderr, "gpmpc-sweep: run %s failed (exit %d%s, tried twice); the end of its log:\n%s\n",
                   run.id.c_str(), it->second.exit,
                   it->second.signal ? (", signal " + std::to_string(it->second.signal)).c_str() : "",
                   log_tail(run_folder(plan, run) / "run.log", 5).c_str());
    }
  }
  std::fprintf(stderr,
               "gpmpc-sweep: %d of %d runs finished, %zu failed, %zu not run; `gpmpc-sweep collect %s` "
               "merges their summaries\n",
               ok, total, failed.size(), not_run.size(), plan.out.string().c_str());
  if (!not_run.empty() && parallel_status > 128)
    std::fprintf(stderr, "gpmpc-sweep: interrupted; the same command resumes it\n");
  if (failed.empty() && not_run.empty()) return 0;
  // Interrupted, or parallel not started (127): its own status says which.
  return parallel_status > 128 || parallel_status == 127 ? parallel_status : 1;
}

// ---- collect ----

// Numbers and booleans of a summary, by dotted path. A summary of one
// LASA setting keeps its metrics under runs.<setting>: they are lifted to
// the top, so that every run of a sweep fills the same columns.
void flatten(const json& tree, const std::string& path, std::vector<std::pair<std::string, json>>& out) {
  if (tree.is_object()) {
    for (const auto& [key, value] : tree.items()) flatten(value, path.empty() ? key : path + "." + key, out);
  } else if (tree.is_array()) {
    for (std::size_t i = 0; i < tree.size(); ++i) flatten(tree[i], path + "." + std::to_string(i), out);
  } else if (tree.is_number() || tree.is_boolean()) {
    out.emplace_back(path, tree);
  }
}

json lift_single_run(json summary) {
  if (summary.contains("runs") && summary["runs"].is_object() && summary["runs"].size() == 1) {
    const json metrics = summary["runs"].begin().value();
    summary.erase("runs");
    for (const auto& [key, value] : metrics.items()) summary[key] = value;
  }
  return summary;
}

// The figures a table of runs shows first, in this order, where present
// (rmse_rad.all: a joint skill of one's own, which has no regions).
const std::vector<std::string> kHeadline = {
    "goal_error_m",           "max_err_over_std",       "mean_abs_tau",      "rmse_m",          "max_task_violation_m",
    "rmse_rad.low_steady.q1", "rmse_rad.low_steady.q2", "rmse_rad.all.q1",   "rmse_rad.all.q2", "rmse_rad.all.q3",
    "free_swing_max_abs_tau", "rmse_pos_m.norm",        "rmse_vel_mps.norm", "max_abs_tau",     "relaxed_steps",
    "fallback_steps",         "qp_iterations.mean"};

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string number_text(const json& v, int precision) {
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", precision, v.get<double>());
  return buffer;
}

// A sweep of LASA settings also gets the serial batch runner's outputs
// (`gpmpc-experiment lasa --all`), made by the same code from its runs'
// summaries regrouped by shape: DIR/lasa/summary.json, table.md and
// <Shape>/summary.json.
void write_lasa_batch_if_lasa(const fs::path& dir, const json& plan) {
  std::vector<json> settings;
  std::vector<fs::path> configs;
  for (const auto& r : plan["runs"]) {
    if (r["experiment"] != "lasa") return;
    const fs::path run_dir = dir / r["dir"].get<std::string>();
    if (!fs::exists(run_dir / "summary.json")) continue;
    settings.push_back(json::parse(read_text(run_dir / "summary.json")));
    configs.push_back(run_dir / "config.toml");
  }
  if (settings.empty()) return;
  try {
    // Each shape described once, from the configuration of its first run.
    const auto describe = [&](std::size_t i) {
      return gpmpc::experiment::lasa::lasa_shape_description(gpmpc::setup::load_config(configs[i].string()));
    };
    const std::vector<json> shapes = gpmpc::experiment::lasa::shape_summaries_from_settings(settings, describe);
    const fs::path out = dir / "lasa";
    gpmpc::experiment::lasa::write_lasa_batch(out, shapes);
    for (const json& shape : shapes) {
      fs::create_directories(out / shape["shape"].get<std::string>());
      write_text(out / shape["shape"].get<std::string>() / "summary.json", shape.dump(2) + '\n');
    }
    std::fprintf(stderr,
                 "gpmpc-sweep collect: the LASA batch of %zu shapes in %s (table.md, as lasa --all writes it)\n",
                 shapes.size(), out.string().c_str());
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "gpmpc-sweep collect: no LASA batch table: %s\n", e.what());
  } catch (const gpmpc::setup::ConfigError& e) {
    std::fprintf(stderr, "gpmpc-sweep collect: no LASA batch table: %s\n", e.what());
  }
}

int collect(const fs::path& dir, bool plot) {
  const fs::path plan_file = dir / "plan.json";
  if (!fs::exists(plan_file)) {
    std::fprintf(stderr, "gpmpc-sweep collect: %s has no plan.json (not a sweep's folder?)\n", dir.string().c_str());
    return kExitInvalid;
  }
  const json plan = json::parse(read_text(plan_file));
  const auto ends = read_joblog(dir / "joblog");
  std::vector<std::string> axes;
  for (const auto& a : plan["axes"]) axes.push_back(a["name"].get<std::string>());

  struct Row {
    std::string id, status, error;
    std::map<std::string, std::string> axes;
    std::map<std::string, json> values;
  };
  std::vector<Row> rows;
  std::vector<std::string> columns;  // every metric, in order of first appearance
  std::set<std::string> known;
  for (const auto& r : plan["runs"]) {
    Row row;
    row.id = r["id"].get<std::string>();
    for (const auto& a : axes) row.axes[a] = r["axes"][a].get<std::string>();
    const fs::path run_dir = dir / r["dir"].get<std::string>();
    const int seq = r["seq"].get<int>();
    const auto end = ends.find(seq);
    if (fs::exists(run_dir / "summary.json")) {
      row.status = "ok";
      std::vector<std::pair<std::string, json>> leaves;
      flatten(lift_single_run(json::parse(read_text(run_dir / "summary.json"))), "", leaves);
      for (auto& [path, value] : leaves) {
        if (known.insert(path).second) columns.push_back(path);
        row.values[path] = value;
      }
    } else if (end != ends.end()) {
      row.status = "failed (exit " + std::to_string(end->second.exit) + ")";
      row.error = log_tail(run_dir / "run.log", 1);
    } else {
      row.status = "not run";
    }
    rows.push_back(std::move(row));
  }

  std::ofstream csv(dir / "results.csv");
  csv << "id,status";
  for (const auto& a : axes) csv << ',' << csv_field(a);
  for (const auto& c : columns) csv << ',' << csv_field(c);
  csv << '\n';
  for (const auto& row : rows) {
    csv << csv_field(row.id) << ',' << csv_field(row.status);
    for (const auto& a : axes) csv << ',' << csv_field(row.axes.at(a));
    for (const auto& c : columns) {
      const auto it = row.values.find(c);
      csv << ',' << (it == row.values.end() ? std::string() : number_text(it->second, 17));
    }
    csv << '\n';
  }
  csv.close();  // the plotter reads it
  if (!csv) throw std::runtime_error("cannot write " + (dir / "results.csv").string());

  std::vector<std::string> headline;
  for (const auto& h : kHeadline)
    if (known.count(h)) headline.push_back(h);
  // The whole run's joint RMSE only where no run has the paper's low_steady region.
  if (known.count("rmse_rad.low_steady.q1"))
    headline.erase(std::remove_if(headline.begin(), headline.end(),
                                  [](const std::string& h) { return h.rfind("rmse_rad.all.", 0) == 0; }),
                   headline.end());
  std::ofstream md(dir / "results.md");
  md << "# Sweep " << plan["sweep"].get<std::string>() << "\n\n"
     << rows.size() << " runs of `" << plan["sweep_file"].get<std::string>() << "` (base `"
     << plan["base"].get<std::string>() << "`); every figure of every summary is in results.csv.\n\n|";
  for (const auto& a : axes) md << ' ' << a << " |";
  md << " status |";
  for (const auto& h : headline) md << ' ' << h << " |";
  md << "\n|";
  for (std::size_t i = 0; i < axes.size() + 1 + headline.size(); ++i) md << (i < axes.size() + 1 ? "---|" : "---:|");
  md << '\n';
  int ok = 0;
  for (const auto& row : rows) {
    md << '|';
    for (const auto& a : axes) md << ' ' << row.axes.at(a) << " |";
    md << ' ' << row.status << " |";
    ok += row.status == "ok";
    for (const auto& h : headline) {
      const auto it = row.values.find(h);
      md << ' ' << (it == row.values.end() ? std::string("–") : number_text(it->second, 4)) << " |";
    }
    md << '\n';
  }
  bool any_failed = false;
  for (const auto& row : rows)
    if (!row.error.empty()) {
      if (!any_failed) md << "\n## Failed runs\n\n";
      any_failed = true;
      md << "- `" << row.id << "`: " << row.status << ": " << row.error << '\n';
    }
  md.close();
  std::fprintf(stderr, "gpmpc-sweep collect: %d of %zu runs have a summary; wrote %s and %s\n", ok, rows.size(),
               (dir / "results.csv").string().c_str(), (dir / "results.md").string().c_str());

  write_lasa_batch_if_lasa(dir, plan);

  if (plot && ok > 0 && !headline.empty() && !axes.empty()) {
    std::vector<std::string> arguments = {(dir / "results.csv").string(), (dir / "plots").string()};
    for (const auto& a : axes) arguments.insert(arguments.end(), {"--axis", a});
    for (const auto& h : headline) arguments.insert(arguments.end(), {"--metric", h});
    const std::string command = gpmpc::experiment::python_command(GPMPC_SWEEP_PLOT_SCRIPT, arguments);
    if (std::system(command.c_str()) != 0) {
      std::fprintf(stderr, "gpmpc-sweep collect: plotting failed (%s)\n", command.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"gpmpc-sweep: a sweep of experiment runs, planned, run with GNU parallel, collected"};
  app.require_subcommand(1);
  std::string sweep_file, out;
  RunOptions run_options;
  std::string collect_dir;
  bool no_plot = false;

  CLI::App* plan_cmd = app.add_subcommand("plan", "write the plan into --out and print one command line per run");
  plan_cmd->add_option("sweep", sweep_file, "the sweep file (config/sweeps/README.md)")
      ->required()
      ->check(CLI::ExistingFile);
  plan_cmd->add_option("--out", out, "the sweep's folder (default: out/sweeps/<name>)");

  CLI::App* run_cmd = app.add_subcommand("run", "plan, then run every run not finished yet with GNU parallel");
  run_cmd->add_option("sweep", sweep_file, "the sweep file")->required()->check(CLI::ExistingFile);
  run_cmd->add_option("--out", out, "the sweep's folder (default: out/sweeps/<name>)");
  run_cmd->add_option("--jobs,-j", run_options.jobs, "runs at once per machine (default: one per core)")
      ->check(CLI::PositiveNumber);
  run_cmd->add_option("--sshlogin,-S", run_options.sshlogins,
                      "run on this host too, as GNU parallel's --sshlogin (\":\" is this machine); repeatable");
  run_cmd->add_option("--sshloginfile", run_options.sshloginfile, "hosts, one per line, as parallel's --sshloginfile")
      ->check(CLI::ExistingFile);
  run_cmd->add_flag("--return-results", run_options.return_results,
                    "hosts without a shared folder: send each run's config.toml and bring its folder back");
  run_cmd->add_flag("--dry-run", run_options.dry_run, "write the plan, print the parallel command, run nothing");

  CLI::App* collect_cmd = app.add_subcommand("collect", "merge the runs' summary.json into results.csv / .md, plots");
  collect_cmd->add_option("dir", collect_dir, "the sweep's folder")->required()->check(CLI::ExistingDirectory);
  collect_cmd->add_flag("--no-plot", no_plot, "tables only");

  CLI11_PARSE(app, argc, argv);
  try {
    if (collect_cmd->parsed()) return collect(collect_dir, !no_plot);
    const Plan plan = make_plan(sweep_file, out);
    print_problems(plan);
    write_plan(plan);
    if (plan_cmd->parsed()) {
      for (const auto& c : plan.commands) std::printf("%s\n", c.c_str());
      std::fprintf(stderr, "gpmpc-sweep: %zu runs; plan in %s (slurm.sh for a Slurm array)\n", plan.sweep.runs.size(),
                   plan.out.string().c_str());
      return 0;
    }
    return run_sweep(plan, run_options);
  } catch (const gpmpc::setup::ConfigError& e) {
    std::fprintf(stderr, "gpmpc-sweep: %s\n", e.what());
    return kExitInvalid;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gpmpc-sweep: %s\n", e.what());
    return 1;
  }
}
