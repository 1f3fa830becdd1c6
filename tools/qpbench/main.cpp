// gpmpc-qpbench: solves a QP sequence file cold (each problem from scratch)
// and warm (each problem from the previous one's working set) and reports
// the time a controller pays per problem (loading H, A and the vectors, the
// factorisation and the solve; not file I/O), iterations, failures and the
// accuracy against the file's reference optimum. It also times Eigen's
// LLT of each H alone, the same way: the floor a dense solver that
// factorises H pays, and each mode's median as a multiple of it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/setup/qpseq_reader.hpp"

namespace {

constexpr int kMaxN = 256;
constexpr int kMaxM = 768;
using Solver = gpmpc::core::ActiveSetQp<kMaxN, kMaxM>;

struct ProblemRecord {
  int index = 0;
  double time_us = 0.0;
  int iterations = 0;
  int active = 0;
  int rows_scanned = 0;
  const char* status = "";
  double objective_error = 0.0;
  double violation = 0.0;
};

struct ModeStats {
  std::string name;
  int problems = 0;
  double median_us = 0.0;
  double p99_us = 0.0;
  double max_us = 0.0;
  double mean_iterations = 0.0;
  int max_iterations = 0;
  double mean_rows_scanned = 0.0;  // rows of A evaluated per solve
  int failures = 0;                // status other than optimal
  double max_objective_error = 0.0;
  double max_violation = 0.0;
  int checked = 0;  // problems with a reference optimum
  std::vector<ProblemRecord> records;
};

double percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  // Nearest rank: the smallest value with at least `fraction` of the samples at or below it.
  const auto rank = static_cast<std::size_t>(std::ceil(fraction * static_cast<double>(values.size())));
  return values[std::min(values.size(), std::max<std::size_t>(rank, 1)) - 1];
}

// The working set moved `shift` indices towards the start (index i takes
// the side of index i + shift; the last `shift` indices become inactive),
// for layouts in which index i + shift is index i one horizon step later.
Solver::Working shifted(const Solver::Working& w, int shift) {
  Solver::Working out(w.n(), w.m());
  for (int j = 0; j + shift < w.n(); ++j) out.set_bound(j, w.bound(j + shift));
  for (int i = 0; i + shift < w.m(); ++i) out.set_row(i, w.row(i + shift));
  return out;
}

ModeStats run_mode(const std::string& name, bool warm, int shift, int repeat,
                   const std::vector<gpmpc::qpseq::QpProblem>& problems, const gpmpc::core::QpSettings& settings,
                   bool verbose) {
  auto solver = std::make_unique<Solver>(settings);
  ModeStats stats;
  stats.name = name;
  std::vector<double> times_us;
  times_us.reserve(problems.size());
  double iteration_sum = 0.0;
  double rows_scanned_sum = 0.0;
  auto previous = std::make_unique<Solver::Working>();
  for (const auto& p : problems) {
    // Every repetition starts from the previous problem's working set.
    *previous = solver->result().working_set;
    double fastest_us = std::numeric_limits<double>::infinity();
    gpmpc::core::QpError matrix_error = gpmpc::core::QpError::kNone;
    gpmpc::core::QpError vector_error = gpmpc::core::QpError::kNone;
    for (int r = 0; r < repeat; ++r) {
      const auto start = std::chrono::steady_clock::now();
      matrix_error = solver->set_matrices(p.H, p.A);
      vector_error = solver->set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA);
      if (!warm) {
        solver->cold_start();
      } else if (shift > 0) {
        solver->warm_start(shifted(*previous, shift));
      } else if (repeat > 1) {
        solver->warm_start(*previous);
      }
      solver->solve();
      const auto stop = std::chrono::steady_clock::now();
      fastest_us = std::min(fastest_us, std::chrono::duration<double, std::micro>(stop - start).count());
    }
    const auto& result = solver->result();
    times_us.push_back(fastest_us);

    const bool optimal = matrix_error == gpmpc::core::QpError::kNone && vector_error == gpmpc::core::QpError::kNone &&
                         result.status == gpmpc::core::QpStatus::kOptimal;
    if (!optimal) {
      ++stats.failures;
      if (verbose) {
        std::cerr << name << ": problem " << p.index << ": "
                  << (matrix_error != gpmpc::core::QpError::kNone ? to_string(matrix_error) : to_string(result.status))
                  << "\n";
      }
    }
    iteration_sum += result.iterations;
    rows_scanned_sum += result.rows_scanned;
    stats.max_iterations = std::max(stats.max_iterations, result.iterations);
    const Eigen::VectorXd x = result.x;
    ProblemRecord record;
    record.index = p.index;
    record.time_us = times_us.back();
    record.iterations = result.iterations;
    record.active = result.active_count;
    record.rows_scanned = result.rows_scanned;
    record.status = to_string(result.status);
    record.violation = gpmpc::qpseq::max_scaled_violation(p, x);
    stats.max_violation = std::max(stats.max_violation, record.violation);
    if (p.has_reference) {
      const double f = gpmpc::qpseq::objective(p, x);
      const double f_ref = gpmpc::qpseq::objective(p, p.x_reference);
      record.objective_error = std::abs(f - f_ref) / std::max(1.0, std::abs(f_ref));
      stats.max_objective_error = std::max(stats.max_objective_error, record.objective_error);
      ++stats.checked;
    }
    stats.records.push_back(record);
  }
  stats.problems = static_cast<int>(problems.size());
  stats.median_us = percentile(times_us, 0.5);
  stats.p99_us = percentile(times_us, 0.99);
  stats.max_us = times_us.empty() ? 0.0 : *std::max_element(times_us.begin(), times_us.end());
  stats.mean_iterations = problems.empty() ? 0.0 : iteration_sum / static_cast<double>(problems.size());
  stats.mean_rows_scanned = problems.empty() ? 0.0 : rows_scanned_sum / static_cast<double>(problems.size());
  return stats;
}

// Eigen's LLT of each problem's H, timed like a solve (the fastest of
// `repeat`), into a ModeStats of times alone.
ModeStats llt_floor(int repeat, const std::vector<gpmpc::qpseq::QpProblem>& problems) {
  ModeStats stats;
  stats.name = "llt";
  std::vector<double> times_us;
  times_us.reserve(problems.size());
  Eigen::LLT<Eigen::MatrixXd> llt(kMaxN);
  for (const auto& p : problems) {
    double fastest_us = std::numeric_limits<double>::infinity();
    for (int r = 0; r < repeat; ++r) {
      const auto start = std::chrono::steady_clock::now();
      llt.compute(p.H);
      const auto stop = std::chrono::steady_clock::now();
      fastest_us = std::min(fastest_us, std::chrono::duration<double, std::micro>(stop - start).count());
    }
    if (llt.info() != Eigen::Success) ++stats.failures;
    times_us.push_back(fastest_us);
  }
  stats.problems = static_cast<int>(problems.size());
  stats.median_us = percentile(times_us, 0.5);
  stats.p99_us = percentile(times_us, 0.99);
  stats.max_us = times_us.empty() ? 0.0 : *std::max_element(times_us.begin(), times_us.end());
  return stats;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Times gpmpc's active-set QP solver on a QP sequence file (.qpseq or .qpseq.gz), cold and\n"
      "warm-started along the sequence. Times cover what a controller pays per problem:\n"
      "set_matrices (copy, Cholesky, row scaling), set_vectors and solve; not file I/O."};
  std::string path;
  bool json = false;
  std::string mode = "both";
  int limit = 0;
  int max_iterations = gpmpc::core::QpSettings{}.max_iterations;
  double time_budget_us = 0.0;
  bool verbose = false;
  std::string csv_path;
  int shift = 0;
  int repeat = 1;
  app.add_option("file", path, "QP sequence file (.qpseq or .qpseq.gz)")->required();
  app.add_flag("--json", json, "Print JSON instead of a table");
  app.add_option("--mode", mode, "cold, warm or both")
      ->check(CLI::IsMember({"cold", "warm", "both"}))
      ->capture_default_str();
  app.add_option("--limit", limit, "Use only the first N problems (0: all)")->check(CLI::NonNegativeNumber);
  app.add_option("--max-iterations", max_iterations, "Solver iteration limit")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--time-budget-us", time_budget_us, "Solver time budget per solve in us (0: none)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("-v,--verbose", verbose, "Report every failed problem on stderr");
  app.add_option("--shift", shift,
                 "Also solve warm from the previous working set shifted by this many indices (the caller's\n"
                 "one-step shift when bounds and rows are ordered by horizon step, S per step)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--repeat", repeat,
                 "Solve each problem this many times from the same start and keep the fastest time (separates\n"
                 "the solver's cost from preemption on a loaded machine)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--csv", csv_path, "Also write one line per problem and mode to this CSV file");
  CLI11_PARSE(app, argc, argv);

  std::vector<gpmpc::qpseq::QpProblem> problems;
  try {
    gpmpc::qpseq::QpseqReader reader(path);
    gpmpc::qpseq::QpProblem problem;
    while ((limit == 0 || static_cast<int>(problems.size()) < limit) && reader.next(problem)) {
      if (problem.n > kMaxN || problem.m > kMaxM) {
        std::cerr << path << ": problem " << problem.index << " has n = " << problem.n << ", m = " << problem.m
                  << "; this build handles n <= " << kMaxN << ", m <= " << kMaxM << "\n";
        return 1;
      }
      problems.push_back(std::move(problem));
      if (problems.size() % 50 == 0) std::cerr << "\rread " << problems.size() << " problems" << std::flush;
    }
    std::cerr << "\rread " << problems.size() << " problems\n";
  } catch (const gpmpc::qpseq::FormatError& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  if (problems.empty()) {
    std::cerr << path << ": no problems\n";
    return 1;
  }

  gpmpc::core::QpSettings settings;
  settings.max_iterations = max_iterations;
  if (time_budget_us > 0.0) settings.time_budget_s = time_budget_us * 1e-6;

  std::vector<ModeStats> results;
  if (mode == "cold" || mode == "both") {
    std::cerr << "solving cold\n";
    results.push_back(run_mode("cold", false, 0, repeat, problems, settings, verbose));
  }
  if (mode == "warm" || mode == "both") {
    std::cerr << "solving warm\n";
    results.push_back(run_mode("warm", true, 0, repeat, problems, settings, verbose));
    if (shift > 0) {
      std::cerr << "solving warm, shifted by " << shift << "\n";
      results.push_back(run_mode("shift", true, shift, repeat, problems, settings, verbose));
    }
  }

  std::cerr << "timing Eigen's LLT of each H alone\n";
  const ModeStats floor = llt_floor(repeat, problems);
  const auto floor_ratio = [&floor](double median_us) {
    return floor.median_us > 0.0 ? median_us / floor.median_us : 0.0;
  };

  if (!csv_path.empty()) {
    std::FILE* csv = std::fopen(csv_path.c_str(), "w");
    if (csv == nullptr) {
      std::cerr << csv_path << ": cannot write\n";
      return 1;
    }
    std::fprintf(csv, "mode,problem,time_us,iterations,active,rows_scanned,status,objective_error,violation\n");
    for (const auto& s : results) {
      for (const auto& r : s.records) {
        std::fprintf(csv, "%s,%d,%.3f,%d,%d,%d,%s,%.3e,%.3e\n", s.name.c_str(), r.index, r.time_us, r.iterations,
                     r.active, r.rows_scanned, r.status, r.objective_error, r.violation);
      }
    }
    std::fclose(csv);
  }

  const int n_max =
      std::max_element(problems.begin(), problems.end(), [](const auto& a, const auto& b) { return a.n < b.n; })->n;
  const int m_max =
      std::max_element(problems.begin(), problems.end(), [](const auto& a, const auto& b) { return a.m < b.m; })->m;
  if (json) {
    nlohmann::json out;
    out["file"] = path;
    out["problems"] = problems.size();
    out["n_max"] = n_max;
    out["m_max"] = m_max;
    for (const auto& s : results) {
      out["modes"][s.name] = {{"median_us", s.median_us},
                              {"p99_us", s.p99_us},
                              {"max_us", s.max_us},
                              {"mean_iterations", s.mean_iterations},
                              {"max_iterations", s.max_iterations},
                              {"mean_rows_scanned", s.mean_rows_scanned},
                              {"failures", s.failures},
                              {"checked_against_reference", s.checked},
                              {"max_relative_objective_error", s.max_objective_error},
                              {"max_scaled_violation", s.max_violation},
                              {"median_over_llt_floor", floor_ratio(s.median_us)}};
    }
    out["llt_floor"] = {{"median_us", floor.median_us},
                        {"p99_us", floor.p99_us},
                        {"max_us", floor.max_us},
                        {"note", "Eigen::LLT<MatrixXd>::compute(H) alone, timed like a solve"}};
    std::cout << out.dump(2) << "\n";
  } else {
    std::printf("%s: %zu problems, n <= %d, m <= %d\n", path.c_str(), problems.size(), n_max, m_max);
    std::printf("%-5s %10s %10s %10s %9s %8s %8s %11s %11s %9s\n", "mode", "median_us", "p99_us", "max_us", "mean_it",
                "max_it", "failures", "max_obj_err", "max_viol", "x_floor");
    for (const auto& s : results) {
      std::printf("%-5s %10.1f %10.1f %10.1f %9.2f %8d %8d %11.2e %11.2e %9.2f\n", s.name.c_str(), s.median_us,
                  s.p99_us, s.max_us, s.mean_iterations, s.max_iterations, s.failures, s.max_objective_error,
                  s.max_violation, floor_ratio(s.median_us));
    }
    std::printf("%-5s %10.1f %10.1f %10.1f   (Eigen's LLT of H alone: the floor)\n", floor.name.c_str(),
                floor.median_us, floor.p99_us, floor.max_us);
    std::printf(
        "objective error: |f - f_ref| / max(1, |f_ref|) against the file's x; violation: per\n"
        "normalised row, / max(1, |normalised bound|); x_floor: median / the LLT floor's median\n");
  }
  int failures = 0;
  for (const auto& s : results) failures += s.failures;
  return failures == 0 ? 0 : 2;
}
