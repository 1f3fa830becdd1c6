// Every shared QP sequence, cold and warm along the sequence, against the
// files' reference optima and the KKT conditions.
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "qp_test_support.hpp"

namespace {

using gpmpc::core::QpError;
using gpmpc::core::QpStatus;
using Solver = gpmpc::core::ActiveSetQp<180, 630>;

constexpr double kObjectiveTolerance = 1e-8;
constexpr double kViolationTolerance = 1e-9;
constexpr double kKktTolerance = 1e-8;

std::string shared_file(const std::string& name) { return std::string(GPMPC_SHARED_DIR) + "/qp/" + name; }

struct SequenceSummary {
  int problems = 0;
  long cold_iterations = 0;
  long warm_iterations = 0;
};

// Checks one solution; returns false (after recording a failed CHECK with
// the details) if anything is off.
bool check_solution(const gpmpc::qpseq::QpProblem& p, const Solver::Result& r, const char* mode) {
  const Eigen::VectorXd x = r.x;
  const double f = gpmpc::qpseq::objective(p, x);
  const double f_ref = gpmpc::qpseq::objective(p, p.x_reference);
  const double objective_error = std::abs(f - f_ref) / std::max(1.0, std::abs(f_ref));
  const auto k = gpmpc::test::check_kkt(p, r);
  const bool ok = r.status == QpStatus::kOptimal && objective_error <= kObjectiveTolerance &&
                  k.primal <= kViolationTolerance && k.stationarity <= kKktTolerance && k.dual <= kKktTolerance &&
                  k.complementarity <= kKktTolerance;
  if (!ok) {
    INFO("problem " << p.index << " (" << mode << "): status " << gpmpc::core::to_string(r.status)
                    << ", objective error " << objective_error << ", violation " << k.primal << ", stationarity "
                    << k.stationarity << ", dual " << k.dual << ", complementarity " << k.complementarity);
    CHECK(ok);
  }
  return ok;
}

SequenceSummary check_sequence(const std::string& path) {
  gpmpc::qpseq::QpseqReader reader(path);
  auto cold = std::make_unique<Solver>();
  auto warm = std::make_unique<Solver>();
  SequenceSummary summary;
  gpmpc::qpseq::QpProblem p;
  int failures = 0;
  while (reader.next(p) && failures < 5) {
    REQUIRE(p.has_reference);
    REQUIRE(cold->set_matrices(p.H, p.A) == QpError::kNone);
    REQUIRE(cold->set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
    REQUIRE(warm->set_matrices(p.H, p.A) == QpError::kNone);
    REQUIRE(warm->set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
    cold->cold_start();
    const auto& rc = cold->solve();
    const auto& rw = warm->solve();  // from the previous problem's working set
    failures += check_solution(p, rc, "cold") ? 0 : 1;
    failures += check_solution(p, rw, "warm") ? 0 : 1;
    summary.cold_iterations += rc.iterations;
    summary.warm_iterations += rw.iterations;

    // Re-solving from the optimal working set is at most one iteration
    // and lands on the same point.
    cold->warm_start(rc.working_set);
    const auto& again = cold->solve();
    const bool same =
        again.status == QpStatus::kOptimal && again.iterations <= 1 && !again.warm_start_dropped &&
        std::abs(again.objective - rw.objective) <= kObjectiveTolerance * std::max(1.0, std::abs(rw.objective));
    if (!same) {
      INFO("problem " << p.index << ": re-solve from the optimal working set took " << again.iterations
                      << " iterations, status " << gpmpc::core::to_string(again.status));
      CHECK(same);
      ++failures;
    }
    ++summary.problems;
  }
  REQUIRE(failures == 0);
  return summary;
}

}  // namespace

TEST_CASE("Shared sequence small: every problem matches its reference optimum", "[qp][qpseq]") {
  const auto s = check_sequence(shared_file("small.qpseq.gz"));
  REQUIRE(s.problems == 600);
}

TEST_CASE("Shared sequence medium: every problem matches its reference optimum", "[qp][qpseq]") {
  const auto s = check_sequence(shared_file("medium.qpseq.gz"));
  REQUIRE(s.problems == 200);
}

TEST_CASE("Shared sequence large: every problem matches its reference optimum", "[qp][qpseq]") {
  const auto s = check_sequence(shared_file("large.qpseq.gz"));
  REQUIRE(s.problems == 100);
}

TEST_CASE("Shared gpmpc windows: every problem matches its reference optimum", "[qp][qpseq]") {
  const auto name = GENERATE(as<std::string>{}, "A_main_steps370-399", "A_tau40_steps184-203",
                             "B_L0.5_wv1_steps579-598", "B_L1.0_wv1_steps417-436");
  CAPTURE(name);
  const auto s = check_sequence(shared_file("gpmpc/" + name + ".qpseq.gz"));
  REQUIRE(s.problems >= 20);
  // The windows with many active rows show what warm starting buys.
  if (name == "A_tau40_steps184-203" || name == "B_L1.0_wv1_steps417-436") {
    CAPTURE(s.cold_iterations, s.warm_iterations);
    REQUIRE(s.warm_iterations < s.cold_iterations);
  }
}

TEST_CASE("Shared sequence small: stale unshifted warm starts are dropped, and that pays", "[qp][qpseq]") {
  // Unshifted, the previous working set is stale where the active
  // constraints move one stage per step (problems 216-230).
  const auto problems = gpmpc::qpseq::read_qpseq_file(shared_file("small.qpseq.gz"));
  gpmpc::core::QpSettings keep_all;
  keep_all.stale_warm_start_fraction = 1.0;
  auto dropping = std::make_unique<Solver>();
  auto keeping = std::make_unique<Solver>(keep_all);
  int dropped = 0;
  long dropping_iterations = 0;  // over the problems where a start was dropped
  long keeping_iterations = 0;
  std::vector<int> dropping_counts;
  std::vector<int> keeping_counts;
  for (const auto& p : problems) {
    for (auto* solver : {dropping.get(), keeping.get()}) {
      REQUIRE(solver->set_matrices(p.H, p.A) == QpError::kNone);
      REQUIRE(solver->set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
    }
    const auto& d = dropping->solve();
    const auto& k = keeping->solve();
    REQUIRE(check_solution(p, d, "dropping stale starts"));
    REQUIRE(check_solution(p, k, "keeping every start"));
    REQUIRE_FALSE(k.warm_start_dropped);
    dropping_counts.push_back(d.iterations);
    keeping_counts.push_back(k.iterations);
    if (d.warm_start_dropped) {
      ++dropped;
      dropping_iterations += d.iterations;
      keeping_iterations += k.iterations;
    }
  }
  const auto p99 = [](std::vector<int> counts) {
    std::sort(counts.begin(), counts.end());
    return counts[static_cast<std::size_t>(0.99 * static_cast<double>(counts.size() - 1))];
  };
  CAPTURE(dropped, dropping_iterations, keeping_iterations, p99(dropping_counts), p99(keeping_counts));
  REQUIRE(dropped > 0);
  REQUIRE(dropping_iterations < keeping_iterations);
  REQUIRE(p99(dropping_counts) < p99(keeping_counts));
}
