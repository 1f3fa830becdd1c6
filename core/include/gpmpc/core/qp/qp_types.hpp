// Settings, statuses, working sets and results of the dense QP solver
// (active_set_qp.hpp). Everything here is fixed-capacity: copying a result
// or a working set never touches the heap.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

namespace gpmpc::core {

// Outcome of one solve(). Every value is distinct so that a controller can
// map each to its own fallback and count it.
enum class QpStatus : std::int8_t {
  kOptimal,           // KKT conditions hold within the tolerances
  kIterationLimit,    // QpSettings::max_iterations reached
  kTimeLimit,         // QpSettings::time_budget_s exceeded
  kInfeasible,        // the constraints admit no point (a certificate was found)
  kNumericalFailure,  // non-finite values or a breakdown of the factorization
  kNotSetUp,          // set_matrices()/set_vectors() have not succeeded
};

// Outcome of a set-up call (set_matrices, set_vectors, set_settings). A
// failed set_matrices() or set_vectors() leaves the solver not set up, so
// that solve() never runs on half-loaded data; a failed set_settings()
// keeps the previous settings.
enum class QpError : std::int8_t {
  kNone,
  kBadDimension,         // sizes exceed the template capacities or disagree
  kNotFinite,            // NaN or inf where a finite number is required
  kNotPositiveDefinite,  // the Cholesky factorization of H failed
  kNotSetUp,             // set_vectors() before a successful set_matrices()
  kBadSettings,          // a setting out of range
};

// Which side of a constraint is in the working set.
enum class ActiveSide : std::int8_t {
  kInactive,
  kLower,     // x_j = lb_j, or a_i x = lbA_i
  kUpper,     // x_j = ub_j, or a_i x = ubA_i
  kEquality,  // lb = ub (or lbA = ubA): always in the working set
};

const char* to_string(QpStatus status) noexcept;
const char* to_string(QpError error) noexcept;
const char* to_string(ActiveSide side) noexcept;

struct QpSettings {
  // Active-set changes (additions and removals) allowed in one solve(). A
  // cold solve needs at least one per constraint active at the solution.
  int max_iterations = 5000;
  // Wall-clock budget of one solve(), checked once per iteration.
  double time_budget_s = std::numeric_limits<double>::infinity();
  // A constraint counts as violated when its normalised row (unit 2-norm)
  // misses its normalised bound by more than
  // primal_tolerance * max(1, |normalised bound|).
  double primal_tolerance = 1e-10;
  // Inequality multipliers (of normalised rows) down to -dual_tolerance are
  // accepted as zero; more negative ones are removed from the working set.
  double dual_tolerance = 1e-10;
  // A new constraint counts as linearly dependent on the working set when
  // the part of L^-1 n orthogonal to the working set is below this fraction
  // of |L^-1 n|.
  double dependency_tolerance = 1e-10;
  // Fill QpResult::kkt (costs about n^2/2 multiply-adds per solve).
  bool compute_kkt_residuals = true;
  // Evaluate every row of A in every search for the most violated
  // constraint. Off (the default), a scan skips the rows whose distance to
  // their bounds at the last full scan exceeds how far x has moved since,
  // which cannot be violated (rows have unit norm); the choice of
  // constraint and the iterates are the same either way.
  bool full_violation_scan = false;
  // A warm start is stale when making its multipliers non-negative removes
  // at least stale_warm_start_min_drops of its inequalities and more than
  // stale_warm_start_fraction of them (for example the last step's working
  // set, not shifted along the horizon, while the active constraints move
  // one stage per step). It is judged before the set is factorised, and
  // the solve then starts from the equalities alone, as the constraints
  // the stale set keeps lead the dual iterates astray (README.md has the
  // figures the thresholds were chosen on). fraction in [0, 1] (1: keep
  // every warm start), min_drops >= 1.
  double stale_warm_start_fraction = 0.25;
  int stale_warm_start_min_drops = 4;
};

// KKT residuals of the returned point, in the problem's own units:
//   stationarity     max |H x + g - lambda_bounds - A' lambda_rows|
//   primal           max violation of a normalised row or bound, divided by
//                    max(1, |normalised bound|)
//   dual             max wrong-sign part of a multiplier (normalised rows)
//   complementarity  max |multiplier * slack| over the working set
//                    (normalised rows); inactive constraints contribute 0
struct KktResiduals {
  double stationarity = 0.0;
  double primal = 0.0;
  double dual = 0.0;
  double complementarity = 0.0;
};

// The working set: which side of each bound and each row is active. Indexed
// like the problem (bounds 0..n-1, rows 0..m-1), so that a caller can shift
// it along the horizon before handing it back to warm_start().
template <int kMaxN, int kMaxM>
class WorkingSet {
 public:
  WorkingSet() noexcept { clear(0, 0); }
  WorkingSet(int n, int m) noexcept { clear(n, m); }

  // Empties the set and sets its dimensions (clamped to the capacities).
  void clear(int n, int m) noexcept {
    n_ = n < 0 ? 0 : (n > kMaxN ? kMaxN : n);
    m_ = m < 0 ? 0 : (m > kMaxM ? kMaxM : m);
    bounds_.fill(ActiveSide::kInactive);
    rows_.fill(ActiveSide::kInactive);
  }

  int n() const noexcept { return n_; }
  int m() const noexcept { return m_; }
  ActiveSide bound(int j) const noexcept { return bounds_[static_cast<std::size_t>(j)]; }
  ActiveSide row(int i) const noexcept { return rows_[static_cast<std::size_t>(i)]; }
  void set_bound(int j, ActiveSide side) noexcept { bounds_[static_cast<std::size_t>(j)] = side; }
  void set_row(int i, ActiveSide side) noexcept { rows_[static_cast<std::size_t>(i)] = side; }

  // Number of active bounds and rows.
  int size() const noexcept {
    int count = 0;
    for (int j = 0; j < n_; ++j) count += bound(j) != ActiveSide::kInactive ? 1 : 0;
    for (int i = 0; i < m_; ++i) count += row(i) != ActiveSide::kInactive ? 1 : 0;
    return count;
  }

  friend bool operator==(const WorkingSet& a, const WorkingSet& b) noexcept {
    if (a.n_ != b.n_ || a.m_ != b.m_) return false;
    for (int j = 0; j < a.n_; ++j)
      if (a.bound(j) != b.bound(j)) return false;
    for (int i = 0; i < a.m_; ++i)
      if (a.row(i) != b.row(i)) return false;
    return true;
  }
  friend bool operator!=(const WorkingSet& a, const WorkingSet& b) noexcept { return !(a == b); }

 private:
  int n_ = 0;
  int m_ = 0;
  std::array<ActiveSide, kMaxN> bounds_{};
  std::array<ActiveSide, kMaxM> rows_{};
};

template <int kMaxN, int kMaxM>
struct QpResult {
  using Scalar = double;
  using VectorN = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, kMaxN, 1>;
  using VectorM = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, kMaxM, 1>;

  QpStatus status = QpStatus::kNotSetUp;
  VectorN x;              // n: the solution (see x_feasible)
  VectorN lambda_bounds;  // n: > 0 at an active lower bound, < 0 at an upper
  VectorM lambda_rows;    // m: same sign convention, for the rows of A
                          // (H x + g = lambda_bounds + A' lambda_rows)
  WorkingSet<kMaxN, kMaxM> working_set;
  Scalar objective = 0.0;  // 1/2 x'Hx + g'x at x
  // x satisfies every constraint within QpSettings::primal_tolerance. On an
  // iteration or time limit the dual method's iterate is in general not
  // feasible; x is then the caller's primal guess if that is feasible
  // (x_from_guess), else the last iterate (x_feasible false).
  bool x_feasible = false;
  bool x_from_guess = false;
  // The warm start was judged stale and dropped
  // (QpSettings::stale_warm_start_fraction).
  bool warm_start_dropped = false;
  KktResiduals kkt;
  int iterations = 0;    // active-set changes in this solve
  int active_count = 0;  // constraints in the working set
  // Rows of A evaluated by the searches for the most violated constraint
  // (m per scan with QpSettings::full_violation_scan).
  int rows_scanned = 0;
  double solve_time_s = 0.0;  // wall-clock time of solve()
};

}  // namespace gpmpc::core
