// Iteration and time limits, set-up errors, and the real-time promise that
// loading and solving allocate nothing.
#include <limits>
#include <memory>
#include <random>

#include <catch2/catch.hpp>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "qp_test_support.hpp"
#include "support/allocation_counter.hpp"

namespace {

using gpmpc::core::QpError;
using gpmpc::core::QpSettings;
using gpmpc::core::QpStatus;
using gpmpc::test::random_qp;
using gpmpc::test::RandomQpOptions;

// Loads p, with its A given as `A` (any layout holding the same values).
template <typename Solver, typename Rows>
void load(Solver& solver, const gpmpc::qpseq::QpProblem& p, const Rows& A) {
  REQUIRE(solver.set_matrices(p.H, A) == QpError::kNone);
  REQUIRE(solver.set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
}

template <typename Solver>
void load(Solver& solver, const gpmpc::qpseq::QpProblem& p) {
  load(solver, p, p.A);
}

// A problem whose cold solve needs several iterations.
gpmpc::qpseq::QpProblem busy_problem(Eigen::VectorXd* x_feasible) {
  std::mt19937 rng(71);
  RandomQpOptions o;
  o.n = 40;
  o.m = 120;
  return random_qp(rng, o, x_feasible);
}

}  // namespace

TEST_CASE("The iteration limit is honoured with its own status", "[qp]") {
  using Solver = gpmpc::core::ActiveSetQp<40, 120>;
  const auto p = busy_problem(nullptr);
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const int needed = solver->solve().iterations;
  REQUIRE(needed > 3);

  const auto limit = GENERATE(0, 1, 3);
  QpSettings s;
  s.max_iterations = limit;
  REQUIRE(solver->set_settings(s) == QpError::kNone);
  solver->cold_start();
  const auto& r = solver->solve();
  REQUIRE(r.status == QpStatus::kIterationLimit);
  REQUIRE(r.iterations == limit);
  REQUIRE_FALSE(r.x_from_guess);
}

TEST_CASE("The time limit is honoured with its own status", "[qp]") {
  using Solver = gpmpc::core::ActiveSetQp<40, 120>;
  const auto p = busy_problem(nullptr);
  QpSettings s;
  s.time_budget_s = 1e-12;
  auto solver = std::make_unique<Solver>(s);
  load(*solver, p);
  solver->cold_start();
  const auto& r = solver->solve();
  REQUIRE(r.status == QpStatus::kTimeLimit);
  REQUIRE(r.iterations == 0);
}

TEST_CASE("On a limit a feasible primal guess is returned and flagged", "[qp]") {
  using Solver = gpmpc::core::ActiveSetQp<40, 120>;
  Eigen::VectorXd x_feasible;
  const auto p = busy_problem(&x_feasible);
  QpSettings s;
  s.max_iterations = 1;
  auto solver = std::make_unique<Solver>(s);
  load(*solver, p);
  // A guess that is feasible but activates nothing useful: the cold
  // unconstrained minimum's neighbourhood is far away.
  solver->warm_start_from_primal(x_feasible);
  const auto& r = solver->solve();
  REQUIRE(r.status == QpStatus::kIterationLimit);
  REQUIRE(r.x_from_guess);
  REQUIRE(r.x_feasible);
  REQUIRE(gpmpc::qpseq::max_scaled_violation(p, Eigen::VectorXd(r.x)) <= 1e-9);
  REQUIRE((Eigen::VectorXd(r.x) - x_feasible).norm() == 0.0);
}

TEST_CASE("Set-up errors are reported and solve() says not set up", "[qp]") {
  using Solver = gpmpc::core::ActiveSetQp<8, 8>;
  auto solver = std::make_unique<Solver>();
  REQUIRE(solver->solve().status == QpStatus::kNotSetUp);

  const Eigen::VectorXd v = Eigen::VectorXd::Zero(4);
  REQUIRE(solver->set_vectors(v, v, v, v, v) == QpError::kNotSetUp);

  const Eigen::MatrixXd too_big = Eigen::MatrixXd::Identity(9, 9);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Ones(2, 4);
  REQUIRE(solver->set_matrices(too_big, Eigen::MatrixXd(0, 9)) == QpError::kBadDimension);
  REQUIRE(solver->set_matrices(Eigen::MatrixXd::Identity(4, 4), Eigen::MatrixXd::Ones(2, 3)) == QpError::kBadDimension);

  Eigen::MatrixXd indefinite = Eigen::MatrixXd::Identity(4, 4);
  indefinite(2, 2) = -1.0;
  REQUIRE(solver->set_matrices(indefinite, A) == QpError::kNotPositiveDefinite);
  REQUIRE(solver->solve().status == QpStatus::kNotSetUp);

  Eigen::MatrixXd not_finite = Eigen::MatrixXd::Identity(4, 4);
  not_finite(3, 1) = std::numeric_limits<double>::quiet_NaN();
  REQUIRE(solver->set_matrices(not_finite, A) == QpError::kNotFinite);

  REQUIRE(solver->set_matrices(Eigen::MatrixXd::Identity(4, 4), A) == QpError::kNone);
  REQUIRE(solver->solve().status == QpStatus::kNotSetUp);  // vectors missing
  const Eigen::VectorXd lbA = Eigen::VectorXd::Constant(2, -1.0);
  const Eigen::VectorXd ubA = Eigen::VectorXd::Constant(2, 1.0);
  REQUIRE(solver->set_vectors(v, v, v, lbA, v) == QpError::kBadDimension);
  Eigen::VectorXd g_nan = v;
  g_nan[0] = std::numeric_limits<double>::quiet_NaN();
  REQUIRE(solver->set_vectors(g_nan, v, v, lbA, ubA) == QpError::kNotFinite);
  const Eigen::VectorXd lb = Eigen::VectorXd::Constant(4, -2.0);
  const Eigen::VectorXd ub = Eigen::VectorXd::Constant(4, 2.0);
  REQUIRE(solver->set_vectors(v, lb, ub, lbA, ubA) == QpError::kNone);
  REQUIRE(solver->solve().status == QpStatus::kOptimal);

  QpSettings bad;
  bad.primal_tolerance = -1.0;
  REQUIRE(solver->set_settings(bad) == QpError::kBadSettings);
  bad = QpSettings{};
  bad.max_iterations = -1;
  REQUIRE(solver->set_settings(bad) == QpError::kBadSettings);
  bad = QpSettings{};
  bad.stale_warm_start_fraction = 1.5;
  REQUIRE(solver->set_settings(bad) == QpError::kBadSettings);
  bad = QpSettings{};
  bad.stale_warm_start_fraction = -0.1;
  REQUIRE(solver->set_settings(bad) == QpError::kBadSettings);
  bad = QpSettings{};
  bad.stale_warm_start_min_drops = 0;
  REQUIRE(solver->set_settings(bad) == QpError::kBadSettings);
}

TEST_CASE("Statuses and errors have distinct names", "[qp]") {
  using gpmpc::core::to_string;
  const QpStatus statuses[] = {QpStatus::kOptimal,    QpStatus::kIterationLimit,   QpStatus::kTimeLimit,
                               QpStatus::kInfeasible, QpStatus::kNumericalFailure, QpStatus::kNotSetUp};
  for (const auto a : statuses) {
    for (const auto b : statuses) {
      if (a != b) REQUIRE(std::string(to_string(a)) != std::string(to_string(b)));
    }
  }
  REQUIRE(std::string(to_string(QpError::kNotPositiveDefinite)) == "not positive definite");
}

TEST_CASE("set_matrices, set_vectors and solve allocate nothing", "[qp][alloc]") {
  // At the full capacity of the controller's largest configuration, so that
  // Eigen's blocked kernels run at their biggest block sizes.
  using Solver = gpmpc::core::ActiveSetQp<256, 768>;
  const auto n = GENERATE(40, 256);
  CAPTURE(n);
  std::mt19937 rng(81);
  RandomQpOptions o;
  o.n = n;
  o.m = 3 * n;
  o.equality_fraction = 0.02;
  o.duplicate_fraction = 0.05;
  const auto p = random_qp(rng, o);
  Eigen::VectorXd x_feasible;
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  solver->solve();  // first touch of every buffer outside the guard

  auto perturbed = p;
  perturbed.g *= 1.1;
  gpmpc::test::NoAllocationGuard guard;
  const auto e1 = solver->set_matrices(perturbed.H, perturbed.A);
  const auto e2 = solver->set_vectors(perturbed.g, perturbed.lb, perturbed.ub, perturbed.lbA, perturbed.ubA);
  solver->cold_start();
  const auto cold_status = solver->solve().status;
  const auto warm_status = solver->solve().status;
  solver->warm_start(solver->result().working_set);
  const auto warm_again = solver->solve().status;
  const auto allocations = guard.stop();
  REQUIRE(allocations == 0);
  REQUIRE(e1 == QpError::kNone);
  REQUIRE(e2 == QpError::kNone);
  REQUIRE(cold_status == QpStatus::kOptimal);
  REQUIRE(warm_status == QpStatus::kOptimal);
  REQUIRE(warm_again == QpStatus::kOptimal);
}

TEST_CASE("A given in any layout, strided or not, gives the same solution", "[qp]") {
  using Solver = gpmpc::core::ActiveSetQp<40, 120>;
  const auto p = busy_problem(nullptr);
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const Eigen::VectorXd reference = solver->solve().x;
  REQUIRE(solver->result().status == QpStatus::kOptimal);

  const auto solve_with = [&](const auto& A) {
    load(*solver, p, A);
    solver->cold_start();
    const auto& r = solver->solve();
    REQUIRE(r.status == QpStatus::kOptimal);
    CHECK((r.x - reference).norm() <= 1e-12 * (1.0 + reference.norm()));
  };
  const Eigen::MatrixXd column_major = p.A;
  solve_with(column_major);
  // Blocks of larger matrices: rows (or columns) further apart than A's.
  gpmpc::qpseq::RowMatrix wide_rows = gpmpc::qpseq::RowMatrix::Zero(p.m + 3, p.n + 5);
  wide_rows.block(2, 3, p.m, p.n) = p.A;
  solve_with(wide_rows.block(2, 3, p.m, p.n));
  Eigen::MatrixXd tall_columns = Eigen::MatrixXd::Zero(p.m + 7, p.n + 1);
  tall_columns.block(4, 1, p.m, p.n) = p.A;
  solve_with(tall_columns.block(4, 1, p.m, p.n));
}
