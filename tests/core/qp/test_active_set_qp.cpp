// Randomised QPs: KKT at every optimum, warm starts, degeneracy and
// infeasibility.
#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/QR>
#include <catch2/catch.hpp>

#include "gpmpc/core/qp/active_set_qp.hpp"
#include "qp_test_support.hpp"

namespace {

using gpmpc::core::ActiveSide;
using gpmpc::core::QpError;
using gpmpc::core::QpStatus;
using gpmpc::test::check_kkt;
using gpmpc::test::random_qp;
using gpmpc::test::RandomQpOptions;
using Solver = gpmpc::core::ActiveSetQp<200, 600>;

constexpr double kKktTolerance = 1e-8;
constexpr double kViolationTolerance = 1e-9;

void load(Solver& solver, const gpmpc::qpseq::QpProblem& p) {
  REQUIRE(solver.set_matrices(p.H, p.A) == QpError::kNone);
  REQUIRE(solver.set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
}

void require_kkt(const gpmpc::qpseq::QpProblem& p, const Solver::Result& r) {
  const auto k = check_kkt(p, r);
  CAPTURE(k.stationarity, k.primal, k.dual, k.complementarity, r.iterations, r.active_count);
  REQUIRE(r.status == QpStatus::kOptimal);
  REQUIRE(r.x_feasible);
  REQUIRE(k.stationarity <= kKktTolerance);
  REQUIRE(k.primal <= kViolationTolerance);
  REQUIRE(k.dual <= kKktTolerance);
  REQUIRE(k.complementarity <= kKktTolerance);
  // The solver's own residuals agree with the independent check.
  REQUIRE(r.kkt.primal <= kViolationTolerance);
  REQUIRE(r.kkt.dual <= kKktTolerance);
}

RandomQpOptions options_for(int n, int m) {
  RandomQpOptions o;
  o.n = n;
  o.m = m;
  return o;
}

}  // namespace

TEST_CASE("Random QPs satisfy KKT and warm start from the optimum needs at most one iteration", "[qp]") {
  const auto n = GENERATE(1, 2, 5, 13, 40, 90, 200);
  const auto rows_per_variable = GENERATE(0, 1, 3);
  const auto seed = GENERATE(1u, 2u, 3u);
  const int m = std::min(600, rows_per_variable * n + (rows_per_variable > 0 ? 1 : 0));
  CAPTURE(n, m, seed);
  std::mt19937 rng(seed * 7919u + static_cast<unsigned>(n));
  RandomQpOptions o = options_for(n, m);
  o.equality_fraction = 0.05;
  o.tiny_row_fraction = 0.2;
  const auto p = random_qp(rng, o);

  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto cold = solver->solve();
  require_kkt(p, cold);

  solver->warm_start(cold.working_set);
  const auto& warm = solver->solve();
  require_kkt(p, warm);
  REQUIRE(warm.iterations <= 1);
  REQUIRE_FALSE(warm.warm_start_dropped);
  REQUIRE((warm.x - cold.x).lpNorm<Eigen::Infinity>() <= 1e-9 * (1.0 + cold.x.lpNorm<Eigen::Infinity>()));
  REQUIRE(std::abs(warm.objective - cold.objective) <= 1e-10 * std::max(1.0, std::abs(cold.objective)));
  REQUIRE(warm.working_set == cold.working_set);
}

TEST_CASE("Warm start from a wrong working set converges to the cold optimum", "[qp]") {
  const auto n = GENERATE(3, 20, 60, 150);
  const auto seed = GENERATE(11u, 12u, 13u);
  CAPTURE(n, seed);
  std::mt19937 rng(seed);
  RandomQpOptions o = options_for(n, 3 * n);
  o.equality_fraction = 0.05;
  const auto p = random_qp(rng, o);
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto cold = solver->solve();
  require_kkt(p, cold);

  // Wrong: random sides of random constraints, including absent sides.
  Solver::Working wrong(p.n, p.m);
  std::uniform_int_distribution<int> pick(0, 3);
  for (int j = 0; j < p.n; ++j) wrong.set_bound(j, static_cast<ActiveSide>(pick(rng) % 3));
  for (int i = 0; i < p.m; ++i) wrong.set_row(i, static_cast<ActiveSide>(pick(rng)));
  // Both when a stale start is dropped (the default) and when it is kept.
  const double stale_fraction = GENERATE(0.25, 1.0);
  CAPTURE(stale_fraction);
  gpmpc::core::QpSettings settings;
  settings.stale_warm_start_fraction = stale_fraction;
  REQUIRE(solver->set_settings(settings) == QpError::kNone);
  solver->warm_start(wrong);
  const auto& warm = solver->solve();
  require_kkt(p, warm);
  REQUIRE(std::abs(warm.objective - cold.objective) <= 1e-9 * std::max(1.0, std::abs(cold.objective)));
  REQUIRE((warm.x - cold.x).lpNorm<Eigen::Infinity>() <= 1e-7 * (1.0 + cold.x.lpNorm<Eigen::Infinity>()));
  if (stale_fraction >= 1.0) REQUIRE_FALSE(warm.warm_start_dropped);
}

TEST_CASE("A warm start that loses most of its constraints is dropped for a cold start", "[qp]") {
  std::mt19937 rng(29);
  const auto p = random_qp(rng, options_for(30, 90));
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto cold = solver->solve();
  require_kkt(p, cold);
  REQUIRE(cold.active_count >= 4);

  // Every optimal inequality on its other side: each gets a negative
  // multiplier (or is absent), so the whole set is stale.
  Solver::Working flipped(p.n, p.m);
  const auto other = [](ActiveSide side) {
    return side == ActiveSide::kLower ? ActiveSide::kUpper : (side == ActiveSide::kUpper ? ActiveSide::kLower : side);
  };
  for (int j = 0; j < p.n; ++j) flipped.set_bound(j, other(cold.working_set.bound(j)));
  for (int i = 0; i < p.m; ++i) flipped.set_row(i, other(cold.working_set.row(i)));

  // Solves from the flipped set with these settings; the optimum is the
  // cold one whether the start is dropped or kept.
  const auto solve_flipped = [&](const gpmpc::core::QpSettings& settings) {
    REQUIRE(solver->set_settings(settings) == QpError::kNone);
    solver->warm_start(flipped);
    const auto result = solver->solve();
    require_kkt(p, result);
    REQUIRE(std::abs(result.objective - cold.objective) <= 1e-9 * std::max(1.0, std::abs(cold.objective)));
    return result.warm_start_dropped;
  };

  REQUIRE(solve_flipped(gpmpc::core::QpSettings{}));

  gpmpc::core::QpSettings keep;
  keep.stale_warm_start_fraction = 1.0;
  REQUIRE_FALSE(solve_flipped(keep));

  // A start that loses fewer than stale_warm_start_min_drops is kept.
  gpmpc::core::QpSettings strict;
  strict.stale_warm_start_min_drops = 1000;
  REQUIRE_FALSE(solve_flipped(strict));
}

TEST_CASE("A warm start is judged stale by the exact count of its negative multipliers", "[qp]") {
  // H = I and orthonormal rows o_i: in the coordinates xi = O x the
  // objective is 1/2 |xi|^2 + c'xi, and with xi_i >= 0 (i < 12) in the
  // working set row i's multiplier is c_i. The warm start holds rows 0..11
  // (and a duplicate of row 0, which is dependent); c_i = -1 for `negative`
  // of them. Row 12 is an equality (xi_12 = 0.5), orthogonal to the rest.
  const int n = 20;
  const int m = 14;
  std::mt19937 rng(43);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd random(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) random(i, j) = normal(rng);
  const Eigen::MatrixXd O = Eigen::HouseholderQR<Eigen::MatrixXd>(random).householderQ();
  const auto negative = GENERATE(0, 3, 4, 6);
  const auto fraction = GENERATE(0.25, 0.34);
  CAPTURE(negative, fraction);

  gpmpc::qpseq::QpProblem p;
  p.n = n;
  p.m = m;
  p.H = Eigen::MatrixXd::Identity(n, n);
  p.lb = Eigen::VectorXd::Constant(n, -gpmpc::test::kInf);
  p.ub = Eigen::VectorXd::Constant(n, gpmpc::test::kInf);
  p.A.resize(m, n);
  p.lbA = Eigen::VectorXd::Zero(m);
  p.ubA = Eigen::VectorXd::Constant(m, gpmpc::test::kInf);
  for (int i = 0; i < 13; ++i) p.A.row(i) = O.row(i);
  p.A.row(13) = O.row(0);
  p.lbA[12] = p.ubA[12] = 0.5;
  Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < 12; ++i) c[i] = i < negative ? -1.0 : 1.0;
  p.g = O.transpose() * c;

  Solver::Working start(n, m);
  for (int i = 0; i < 12; ++i) start.set_row(i, ActiveSide::kLower);
  start.set_row(13, ActiveSide::kLower);

  gpmpc::core::QpSettings settings;
  settings.stale_warm_start_fraction = fraction;
  auto solver = std::make_unique<Solver>(settings);
  load(*solver, p);
  solver->warm_start(start);
  const auto& r = solver->solve();
  require_kkt(p, r);
  // Stale: at least 4 negatives and more than fraction * 12 of them.
  const bool stale = negative >= 4 && negative > static_cast<int>(std::floor(fraction * 12.0));
  REQUIRE(r.warm_start_dropped == stale);
  // Kept, the negatives leave one by one; dropped, the 12 - negative rows
  // with positive multipliers enter one by one.
  REQUIRE(r.iterations == (stale ? 12 - negative : negative));
  REQUIRE(r.active_count == 12 - negative + 1);
}

TEST_CASE("Warm start from a primal point converges to the cold optimum", "[qp]") {
  std::mt19937 rng(5);
  const auto p = random_qp(rng, options_for(50, 150));
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto cold = solver->solve();
  require_kkt(p, cold);
  solver->warm_start_from_primal(cold.x);
  const auto& warm = solver->solve();
  require_kkt(p, warm);
  REQUIRE(warm.iterations <= 1);
  REQUIRE(std::abs(warm.objective - cold.objective) <= 1e-10 * std::max(1.0, std::abs(cold.objective)));
}

TEST_CASE("Degenerate rows: duplicates, dependent rows, tiny rows, equal bounds", "[qp]") {
  const auto n = GENERATE(4, 30, 100, 200);
  const auto seed = GENERATE(21u, 22u, 23u, 24u);
  CAPTURE(n, seed);
  std::mt19937 rng(seed + static_cast<unsigned>(n));
  RandomQpOptions o = options_for(n, std::min(600, 3 * n));
  o.duplicate_fraction = 0.15;
  o.dependent_fraction = 0.15;
  o.equality_fraction = 0.05;
  o.tiny_row_fraction = 0.3;
  o.equal_bound_fraction = 0.05;
  const auto p = random_qp(rng, o);
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto cold = solver->solve();
  require_kkt(p, cold);
  solver->warm_start(cold.working_set);
  const auto& warm = solver->solve();
  require_kkt(p, warm);
  REQUIRE(warm.iterations <= 1);
}

TEST_CASE("Ill-conditioned Hessians still give KKT points", "[qp]") {
  const auto condition = GENERATE(1e6, 1e8);
  const auto seed = GENERATE(31u, 32u);
  CAPTURE(condition, seed);
  std::mt19937 rng(seed);
  RandomQpOptions o = options_for(60, 180);
  o.condition = condition;
  const auto p = random_qp(rng, o);
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto& r = solver->solve();
  require_kkt(p, r);
}

TEST_CASE("A constraint through the unconstrained minimum is weakly active", "[qp]") {
  // min 1/2 |x|^2 - x0  s.t.  x0 <= 1 (active, multiplier 0), x0 + x1 >= 1.
  gpmpc::qpseq::QpProblem p;
  p.n = 2;
  p.m = 1;
  p.H = Eigen::MatrixXd::Identity(2, 2);
  p.g = Eigen::Vector2d(-1.0, 0.0);
  p.lb = Eigen::Vector2d(-gpmpc::test::kInf, -gpmpc::test::kInf);
  p.ub = Eigen::Vector2d(1.0, gpmpc::test::kInf);
  p.A = gpmpc::qpseq::RowMatrix::Ones(1, 2);
  p.lbA = Eigen::VectorXd::Constant(1, 1.0);
  p.ubA = Eigen::VectorXd::Constant(1, gpmpc::test::kInf);
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  const auto& r = solver->solve();
  require_kkt(p, r);
  REQUIRE(r.x[0] == Approx(1.0).margin(1e-12));
  REQUIRE(r.x[1] == Approx(0.0).margin(1e-12));
}

TEST_CASE("Infeasible problems are detected", "[qp]") {
  const auto n = GENERATE(2, 10, 60);
  const auto kind = GENERATE(0, 1, 2, 3);
  CAPTURE(n, kind);
  std::mt19937 rng(static_cast<unsigned>(41 + n + kind));
  auto p = random_qp(rng, options_for(n, 2 * n));
  const int m = p.m;
  p.m = m + 3;
  p.A.conservativeResize(p.m, p.n);
  p.lbA.conservativeResize(p.m);
  p.ubA.conservativeResize(p.m);
  const Eigen::RowVectorXd a0 = p.A.row(0);
  const Eigen::RowVectorXd a1 = p.A.row(1);
  switch (kind) {
    case 0:  // a0 x >= 5 and a0 x <= 4 on two rows
      p.A.row(m) = a0;
      p.lbA[m] = 5.0;
      p.ubA[m] = gpmpc::test::kInf;
      p.A.row(m + 1) = -2.0 * a0;
      p.lbA[m + 1] = -8.0;
      p.ubA[m + 1] = gpmpc::test::kInf;
      p.A.row(m + 2) = a1;
      p.lbA[m + 2] = -gpmpc::test::kInf;
      p.ubA[m + 2] = gpmpc::test::kInf;
      break;
    case 1:  // a0 x >= 1, a1 x >= 1, (a0 + a1) x <= 1
      p.A.row(m) = a0;
      p.lbA[m] = 1.0;
      p.ubA[m] = gpmpc::test::kInf;
      p.A.row(m + 1) = a1;
      p.lbA[m + 1] = 1.0;
      p.ubA[m + 1] = gpmpc::test::kInf;
      p.A.row(m + 2) = a0 + a1;
      p.lbA[m + 2] = -gpmpc::test::kInf;
      p.ubA[m + 2] = 1.0;
      break;
    case 2:  // inconsistent equalities
      p.A.row(m) = a0;
      p.lbA[m] = p.ubA[m] = 1.0;
      p.A.row(m + 1) = 3.0 * a0;
      p.lbA[m + 1] = p.ubA[m + 1] = 2.0;
      p.A.row(m + 2) = a1;
      p.lbA[m + 2] = p.ubA[m + 2] = 0.5;
      break;
    default:  // bounds against a row: x0 >= 1, x1 >= 1, x0 + x1 <= 1
      p.lb[0] = 1.0;
      p.lb[1 % n] = 1.0;
      p.ub[0] = p.ub[1 % n] = gpmpc::test::kInf;
      p.A.row(m).setZero();
      p.A(m, 0) += 1.0;
      p.A(m, 1 % n) += 1.0;
      p.lbA[m] = -gpmpc::test::kInf;
      p.ubA[m] = n == 1 ? 0.5 : 1.0;
      p.A.row(m + 1) = a0;
      p.lbA[m + 1] = -gpmpc::test::kInf;
      p.ubA[m + 1] = gpmpc::test::kInf;
      p.A.row(m + 2) = a1;
      p.lbA[m + 2] = -gpmpc::test::kInf;
      p.ubA[m + 2] = gpmpc::test::kInf;
      break;
  }
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto cold_status = solver->solve().status;
  REQUIRE(cold_status == QpStatus::kInfeasible);
  REQUIRE_FALSE(solver->result().x_feasible);
  // Warm from the infeasible end state it is detected again.
  REQUIRE(solver->solve().status == QpStatus::kInfeasible);
}

TEST_CASE("Crossed bounds are infeasible without iterating", "[qp]") {
  std::mt19937 rng(51);
  auto p = random_qp(rng, options_for(5, 5));
  p.lb[2] = 1.0;
  p.ub[2] = 0.0;
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  REQUIRE(solver->solve().status == QpStatus::kInfeasible);
  REQUIRE(solver->result().iterations == 0);
}

TEST_CASE("Warm starts along a perturbed sequence take fewer iterations than cold starts", "[qp]") {
  // A sequence like a controller's: the same problem with slowly moving g.
  std::mt19937 rng(61);
  auto p = random_qp(rng, options_for(60, 180));
  std::normal_distribution<double> normal(0.0, 1.0);
  auto warm_solver = std::make_unique<Solver>();
  auto cold_solver = std::make_unique<Solver>();
  int warm_iterations = 0;
  int cold_iterations = 0;
  for (int step = 0; step < 30; ++step) {
    for (int j = 0; j < p.n; ++j) p.g[j] += 0.05 * normal(rng);
    load(*warm_solver, p);
    load(*cold_solver, p);
    cold_solver->cold_start();
    const auto& warm = warm_solver->solve();
    const auto& cold = cold_solver->solve();
    require_kkt(p, warm);
    require_kkt(p, cold);
    REQUIRE(std::abs(warm.objective - cold.objective) <= 1e-9 * std::max(1.0, std::abs(cold.objective)));
    if (step > 0) {
      warm_iterations += warm.iterations;
      cold_iterations += cold.iterations;
    }
  }
  CAPTURE(warm_iterations, cold_iterations);
  REQUIRE(warm_iterations < cold_iterations);
}

TEST_CASE("Violation scans that skip rows choose as full scans do", "[qp]") {
  // With skipping, a scan evaluates only the rows that x may have moved
  // across; a skipped violated row would change the entering constraint
  // and so the iterations, the working set or x.
  const auto n = GENERATE(5, 40, 90);
  const auto degenerate = GENERATE(false, true);
  const auto seed = GENERATE(1u, 2u, 3u, 4u);
  CAPTURE(n, degenerate, seed);
  std::mt19937 rng(seed * 104729u + static_cast<unsigned>(n));
  RandomQpOptions o = options_for(n, 4 * n);
  o.tiny_row_fraction = 0.2;
  if (degenerate) {
    o.equality_fraction = 0.05;
    o.duplicate_fraction = 0.1;
    o.dependent_fraction = 0.1;
  }
  auto p = random_qp(rng, o);
  // As in a controller's problem, many rows are far from their bounds
  // (those a scan can skip), others about as far as x moves in a step.
  for (int i = 0; i < p.m; ++i) {
    const double widening = std::array<double, 4>{0.0, 1e8, 1.0, 0.1}[static_cast<std::size_t>(i % 4)];
    p.lbA[i] -= widening;
    p.ubA[i] += widening;
  }
  gpmpc::core::QpSettings full_settings;
  full_settings.full_violation_scan = true;
  auto skipping = std::make_unique<Solver>();
  auto full = std::make_unique<Solver>(full_settings);
  std::normal_distribution<double> normal(0.0, 1.0);
  long skipping_rows = 0;
  long full_rows = 0;
  // Cold, then warm along a sequence with moving g (as a controller's).
  for (int step = 0; step < 6; ++step) {
    CAPTURE(step);
    if (step > 0) {
      for (int j = 0; j < p.n; ++j) p.g[j] += 2.0 * normal(rng);
    }
    load(*skipping, p);
    load(*full, p);
    const auto& a = skipping->solve();
    const auto& b = full->solve();
    REQUIRE(a.status == b.status);
    REQUIRE(a.iterations == b.iterations);
    REQUIRE(a.working_set == b.working_set);
    REQUIRE((a.x - b.x).lpNorm<Eigen::Infinity>() <= 1e-12 * (1.0 + b.x.lpNorm<Eigen::Infinity>()));
    REQUIRE(std::abs(a.kkt.primal - b.kkt.primal) <= 1e-14);
    REQUIRE(a.rows_scanned <= b.rows_scanned);
    if (a.status == QpStatus::kOptimal) require_kkt(p, a);
    skipping_rows += a.rows_scanned;
    full_rows += b.rows_scanned;
  }
  // The comparison has to exercise the skipping at all.
  CAPTURE(skipping_rows, full_rows);
  REQUIRE(skipping_rows < full_rows);
}

TEST_CASE("A zero row whose bounds exclude 0 is infeasible without iterating", "[qp]") {
  std::mt19937 rng(52);
  auto p = random_qp(rng, options_for(5, 6));
  p.A.row(3).setZero();
  SECTION("excluded from below") {
    p.lbA[3] = 0.5;
    p.ubA[3] = gpmpc::test::kInf;
  }
  SECTION("excluded from above") {
    p.lbA[3] = -gpmpc::test::kInf;
    p.ubA[3] = -0.5;
  }
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto& r = solver->solve();
  REQUIRE(r.status == QpStatus::kInfeasible);
  REQUIRE(r.iterations == 0);
  REQUIRE_FALSE(r.x_feasible);
}

TEST_CASE("A zero row whose bounds contain 0 constrains nothing", "[qp]") {
  std::mt19937 rng(53);
  auto p = random_qp(rng, options_for(5, 6));
  p.A.row(3).setZero();
  p.lbA[3] = -1.0;
  p.ubA[3] = 1.0;
  auto zero = std::make_unique<Solver>();
  load(*zero, p);
  zero->cold_start();
  const auto& r = zero->solve();
  require_kkt(p, r);
  REQUIRE(r.working_set.row(3) == ActiveSide::kInactive);
}

TEST_CASE("An iterate that overflows is reported as a numerical failure", "[qp]") {
  // H = 1e-300 I and g = 1e10: the unconstrained minimum -H^-1 g is -1e310,
  // beyond double; no bound or row holds x back.
  const int n = 3;
  gpmpc::qpseq::QpProblem p;
  p.n = n;
  p.m = 0;
  p.H = 1e-300 * Eigen::MatrixXd::Identity(n, n);
  p.g = Eigen::VectorXd::Constant(n, 1e10);
  p.lb = Eigen::VectorXd::Constant(n, -gpmpc::test::kInf);
  p.ub = Eigen::VectorXd::Constant(n, gpmpc::test::kInf);
  p.A.resize(0, n);
  p.lbA.resize(0);
  p.ubA.resize(0);
  auto solver = std::make_unique<gpmpc::core::ActiveSetQp<3, 1>>();
  REQUIRE(solver->set_matrices(p.H, p.A) == QpError::kNone);  // positive definite, if barely
  REQUIRE(solver->set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
  solver->cold_start();
  REQUIRE(solver->solve().status == QpStatus::kNumericalFailure);
}

TEST_CASE("A warm start with more constraints than free dimensions is kept and solved", "[qp]") {
  std::mt19937 rng(54);
  const int n = 6, m = 20;
  const auto p = random_qp(rng, options_for(n, m));
  auto solver = std::make_unique<Solver>();
  load(*solver, p);
  solver->cold_start();
  const auto cold = solver->solve();
  require_kkt(p, cold);
  // Every row with a finite side at that side: more constraints than unknowns.
  Solver::Working crowded(n, m);
  for (int i = 0; i < m; ++i) {
    if (std::isfinite(p.lbA[i]))
      crowded.set_row(i, ActiveSide::kLower);
    else if (std::isfinite(p.ubA[i]))
      crowded.set_row(i, ActiveSide::kUpper);
  }
  REQUIRE(crowded.size() > n);
  solver->warm_start(crowded);
  const auto& warm = solver->solve();
  require_kkt(p, warm);
  REQUIRE_FALSE(warm.warm_start_dropped);  // the preview is skipped for such a set
  REQUIRE(std::abs(warm.objective - cold.objective) <= 1e-9 * std::max(1.0, std::abs(cold.objective)));
}

TEST_CASE("Rows zero outside a span: the same optimum, whatever the spans of the problem before", "[qp]") {
  // MPC rows touch only some columns (a torque row one horizon step's, a
  // state row those up to its step), and the solver works on each row's
  // span. A row-major A is read in place; one solver object takes the
  // problems in turn, so stale entries outside a narrower span would show.
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const int n = 40, m = 90;
  auto reused = std::make_unique<Solver>();
  for (unsigned seed = 1; seed <= 6; ++seed) {
    CAPTURE(seed);
    std::mt19937 rng(seed);
    auto p = random_qp(rng, options_for(n, m));
    // Odd seeds: lower-triangular spans [0, e) and one-block spans, like
    // the controller's; even seeds: whole rows.
    if (seed % 2 == 1) {
      std::uniform_int_distribution<int> column(1, n);
      for (int i = 0; i < m; ++i) {
        const int a = column(rng), b = column(rng);
        const int begin = i % 3 == 0 ? std::min(a, b) - 1 : 0;
        const int end = i % 3 == 0 ? std::min(begin + 4, n) : std::max(a, b);
        for (int j = 0; j < n; ++j)
          if (j < begin || j >= end) p.A(i, j) = 0.0;
      }
      // Bounds around 0 stay feasible for x = 0 whatever the rows: keep
      // the problem feasible after zeroing.
      for (int i = 0; i < m; ++i) {
        p.lbA[i] = std::min(p.lbA[i], -0.1);
        p.ubA[i] = std::max(p.ubA[i], 0.1);
      }
      for (int j = 0; j < n; ++j) {
        p.lb[j] = std::min(p.lb[j], -0.1);
        p.ub[j] = std::max(p.ub[j], 0.1);
      }
    }
    const RowMajor rows = p.A;
    REQUIRE(reused->set_matrices(p.H, rows) == QpError::kNone);
    REQUIRE(reused->set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
    reused->cold_start();
    const auto again = reused->solve();
    require_kkt(p, again);

    auto fresh = std::make_unique<Solver>();
    load(*fresh, p);  // column-major: copied, then normalised
    fresh->cold_start();
    const auto& first = fresh->solve();
    require_kkt(p, first);
    CHECK((again.x - first.x).lpNorm<Eigen::Infinity>() <= 1e-12 * (1.0 + first.x.lpNorm<Eigen::Infinity>()));
    CHECK(again.iterations == first.iterations);

    // The caller's spans (here: the whole row where it is not known to be
    // narrower, the nonzero columns' range otherwise) give the same.
    std::vector<int> begin(m, 0), end(m, n);
    for (int i = 0; i < m; ++i) {
      while (begin[i] < n && rows(i, begin[i]) == 0.0) ++begin[i];
      while (end[i] > begin[i] && rows(i, end[i] - 1) == 0.0) --end[i];
    }
    auto told = std::make_unique<Solver>();
    REQUIRE(told->set_matrices(p.H, rows, begin.data(), end.data()) == QpError::kNone);
    REQUIRE(told->set_vectors(p.g, p.lb, p.ub, p.lbA, p.ubA) == QpError::kNone);
    told->cold_start();
    const auto& given = told->solve();
    require_kkt(p, given);
    CHECK((given.x - first.x).lpNorm<Eigen::Infinity>() <= 1e-12 * (1.0 + first.x.lpNorm<Eigen::Infinity>()));
  }
}

TEST_CASE("Row spans outside the columns are refused", "[qp]") {
  std::mt19937 rng(5);
  const auto p = random_qp(rng, options_for(6, 4));
  auto solver = std::make_unique<Solver>();
  std::vector<int> begin(4, 0), end(4, 6);
  for (const auto& [b, e] : std::vector<std::pair<int, int>>{{-1, 6}, {3, 2}, {0, 7}}) {
    CAPTURE(b, e);
    begin[2] = b;
    end[2] = e;
    CHECK(solver->set_matrices(p.H, p.A, begin.data(), end.data()) == QpError::kBadDimension);
  }
  CHECK(solver->set_matrices(p.H, p.A, begin.data(), nullptr) == QpError::kBadDimension);
  begin[2] = 0;
  end[2] = 6;
  CHECK(solver->set_matrices(p.H, p.A, begin.data(), end.data()) == QpError::kNone);
}
