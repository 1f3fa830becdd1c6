// A dense, strictly convex QP solver for the controller's step:
//
//   minimize    1/2 x'Hx + g'x
//   subject to  lb  <= x   <= ub       (bounds; +-inf = absent)
//               lbA <= A x <= ubA      (two-sided rows; lbA = ubA: equality)
//
// with H symmetric positive definite. It is a dual active-set method in the
// manner of Goldfarb and Idnani (1983), written on the Cholesky factor of H:
// every iterate minimises the objective on the working set's manifold with
// non-negative multipliers, and the most violated constraint enters until
// none is violated. See README.md in this folder for the method, the
// scaling, and the handling of degeneracy and infeasibility.
//
// Real-time contract: all memory is reserved in the constructor (for
// n <= kMaxN, m <= kMaxM); set_matrices(), set_vectors(), warm_start() and
// solve() allocate nothing, throw nothing and log nothing.
//
// Typical use, once per control step:
//
//   solver.set_matrices(H, A);                 // Cholesky of H, row scaling
//   solver.set_vectors(g, lb, ub, lbA, ubA);   // cheap
//   const auto& r = solver.solve();            // warm from the last solve
//   if (r.status == QpStatus::kOptimal) use(r.x);
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Jacobi>

#include "gpmpc/core/qp/detail/kernels.hpp"
#include "gpmpc/core/qp/qp_types.hpp"

namespace gpmpc::core {

template <int kMaxN, int kMaxM>
class ActiveSetQp {
  static_assert(kMaxN >= 1, "the solver needs room for at least one variable");
  static_assert(kMaxM >= 0, "the row capacity cannot be negative");

 public:
  using Scalar = double;
  using VectorN = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, kMaxN, 1>;
  using VectorM = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, kMaxM, 1>;
  using Result = QpResult<kMaxN, kMaxM>;
  using Working = WorkingSet<kMaxN, kMaxM>;
  static constexpr int kMaxConstraints = kMaxN + kMaxM;

  // Reserves every buffer for the capacities. Invalid settings are replaced
  // by the defaults (check with set_settings() to get an error instead).
  explicit ActiveSetQp(const QpSettings& settings = QpSettings{});

  // Validates and takes new settings; on error the old ones stay.
  QpError set_settings(const QpSettings& settings) noexcept;
  const QpSettings& settings() const noexcept { return settings_; }

  // Loads H (n x n, symmetric; only its lower triangle is read) and A
  // (m x n, any storage order; m may be 0), factorises H and normalises the
  // rows of A. The vectors stay valid if n and m are unchanged.
  template <typename DerivedH, typename DerivedA>
  QpError set_matrices(const Eigen::MatrixBase<DerivedH>& H, const Eigen::MatrixBase<DerivedA>& A) noexcept;
  // The same, for a caller that knows where its rows are zero: row i is
  // zero outside the columns [row_begin[i], row_end[i]) (0 <= begin <= end
  // <= n, else kBadDimension), and those entries are not read. Without
  // spans the solver finds them itself, reading every entry.
  template <typename DerivedH, typename DerivedA>
  QpError set_matrices(const Eigen::MatrixBase<DerivedH>& H, const Eigen::MatrixBase<DerivedA>& A, const int* row_begin,
                       const int* row_end) noexcept;

  // Loads g (n), lb, ub (n) and lbA, ubA (m); +-inf marks an absent bound.
  template <typename DerivedG, typename DerivedLb, typename DerivedUb, typename DerivedLbA, typename DerivedUbA>
  QpError set_vectors(const Eigen::MatrixBase<DerivedG>& g, const Eigen::MatrixBase<DerivedLb>& lb,
                      const Eigen::MatrixBase<DerivedUb>& ub, const Eigen::MatrixBase<DerivedLbA>& lbA,
                      const Eigen::MatrixBase<DerivedUbA>& ubA) noexcept;

  // The next solve() starts from this working set (for example the last
  // result's, shifted one horizon step by the caller). Constraints that are
  // absent in the new problem or linearly dependent are skipped, and those
  // whose multipliers come out negative are removed; if that would remove
  // many of them (judged on their Gram matrix, before they are factorised)
  // the set is stale and the solve starts cold instead
  // (QpSettings::stale_warm_start_fraction, QpResult::warm_start_dropped).
  void warm_start(const Working& working_set) noexcept;
  // The next solve() starts from the constraints active at x (within
  // 1e3 * primal_tolerance, scaled like the violation). A dual method cannot
  // start from a primal point itself; if x is feasible it is also what an
  // iteration or time limit returns.
  template <typename DerivedX>
  void warm_start_from_primal(const Eigen::MatrixBase<DerivedX>& x) noexcept;
  // The next solve() starts from the unconstrained minimum.
  void cold_start() noexcept;

  // Solves the loaded problem. Without a warm_start()/cold_start() call in
  // between, it starts from the previous solve's working set.
  const Result& solve() noexcept;
  const Result& result() const noexcept { return result_; }

  int n() const noexcept { return n_; }
  int m() const noexcept { return m_; }
  bool is_set_up() const noexcept { return matrices_set_ && vectors_set_; }

 private:
  using MatrixMap = Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;
  using ConstMatrixMap = Eigen::Map<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>;
  using RowMatrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using RowMatrixMap = Eigen::Map<RowMatrix>;
  using ConstRowMatrixMap = Eigen::Map<const RowMatrix>;
  using ActiveVector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, kMaxN, 1>;

  enum class StartKind : std::int8_t { kCold, kWorkingSet, kPrimal };

  static constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();

  // Constraint ids: 0..n-1 are the bounds, n..n+m-1 the rows of A.
  bool is_bound(int c) const noexcept { return c < n_; }

  MatrixMap cholesky_storage() noexcept { return MatrixMap(factor_storage_.data(), n_, n_); }
  ConstMatrixMap factor() const noexcept { return ConstMatrixMap(factor_storage_.data(), n_, n_); }
  RowMatrixMap rows_storage() noexcept { return RowMatrixMap(a_storage_.data(), m_, n_); }
  ConstRowMatrixMap rows() const noexcept { return ConstRowMatrixMap(a_storage_.data(), m_, n_); }
  // Orthonormal basis of L^-1 N (N: the working set's normals), n x q.
  MatrixMap basis() noexcept { return MatrixMap(basis_storage_.data(), n_, working_set_size_); }
  ConstMatrixMap basis() const noexcept { return ConstMatrixMap(basis_storage_.data(), n_, working_set_size_); }
  Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> basis_column(int k) noexcept {
    return Eigen::Map<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>>(
        basis_storage_.data() + static_cast<Eigen::Index>(k) * n_, n_);
  }

  // Lower and upper normalised bound of constraint c.
  Scalar lower_of(int c) const noexcept { return is_bound(c) ? lb_[c] : row_lb_[c - n_]; }
  Scalar upper_of(int c) const noexcept { return is_bound(c) ? ub_[c] : row_ub_[c - n_]; }
  // The right-hand side of sign * n_c' x >= rhs: the side's bound, signed.
  Scalar signed_bound(int c, Scalar sign) const noexcept { return sign > 0.0 ? lower_of(c) : -upper_of(c); }
  // n_c' x for the normalised (unsigned) normal of c.
  Scalar normal_dot(int c, const VectorN& v) const noexcept;
  // out = (normalised A) x, each row over its span only.
  void multiply_rows(const VectorN& x, VectorM& out) const noexcept;

  // Sets n_ and m_ and gives the problem vectors those sizes (their
  // capacity is inline: nothing is allocated). Only when they change, so
  // that the set_matrices() of every control step resizes nothing.
  void set_dimensions(int n, int m) noexcept;
  // Copies the lower triangle of H into L's storage and factorises it in
  // place (and 1 / diag(L)), prefetching A's coefficients meanwhile.
  template <typename DerivedH>
  QpError factorize(const Eigen::MatrixBase<DerivedH>& H, qp_detail::ByteSpan prefetch) noexcept;
  // The rows of A scaled to unit norm, into the row-major storage, their
  // norms and spans.
  template <typename DerivedA>
  QpError load_rows(const Eigen::MatrixBase<DerivedA>& A, const int* row_begin, const int* row_end) noexcept;
  bool prepare_problem() noexcept;
  void reset_working_set() noexcept;
  void add_equalities() noexcept;
  // Lists the warm start's constraints (its working set, or those active
  // at its primal point) that are absent from the working set.
  void list_warm_start_candidates() noexcept;
  // Appends the listed candidates unless previewing them finds the set
  // stale; returns whether it was.
  bool add_warm_start_constraints() noexcept;
  // Whether making the multipliers of the listed candidates (with the
  // equalities in the working set) non-negative would remove
  // stale_warm_start_min_drops of them and more than
  // stale_warm_start_fraction. Works on their Gram matrix, not on the
  // factorisation, so that a stale set costs no basis updates. Needs the
  // candidates' L^-1 n in the candidate_count_ basis columns from
  // working_set_size_ on.
  bool warm_start_is_stale() noexcept;
  // Factorisation update: w = L^-1 n for normal n = sign * n_c.
  void transform_normal(int c, Scalar sign) noexcept;
  // Splits w_ (of norm norm_w) into basis coefficients d_ and orthogonal
  // part w2_; returns |w2|.
  Scalar orthogonalize(Scalar norm_w) noexcept;
  // Appends c to the working set (w_, d_, w2_ computed for it). Returns
  // false if its normal is linearly dependent on the working set.
  bool try_append(int c, Scalar sign, bool equality, Scalar multiplier) noexcept;
  // The same, with w_ = L^-1 sign n_c (of norm norm_w) already formed.
  bool try_append_transformed(int c, Scalar sign, bool equality, Scalar multiplier, Scalar norm_w) noexcept;
  void append(int c, Scalar sign, bool equality, Scalar multiplier, Scalar norm_w2) noexcept;
  void remove(int k) noexcept;
  // y = L'x and the multipliers u of the manifold minimum of the working
  // set; x too if with_x (else update_x() computes it when it is needed).
  void solve_on_working_set(bool with_x) noexcept;
  // x = L^-T y unless current, then the refinement step that a new working
  // set solution may need.
  void update_x() noexcept;
  // v = L^-1 v and v = L^-T v.
  void solve_with_factor(VectorN& v) const noexcept {
    qp_detail::solve_lower_in_place(factor_storage_.data(), n_, inverse_diagonal_.data(), n_, v.data());
  }
  void solve_with_factor_transpose(VectorN& v) const noexcept {
    qp_detail::solve_lower_transpose_in_place(factor_storage_.data(), n_, inverse_diagonal_.data(), n_, v.data());
  }
  // Removes inequalities with multipliers below -dual_tolerance, most
  // negative first, re-solving after each; clamps the rest at >= 0.
  // Returns false if a limit was hit (status_ is set).
  bool restore_dual_feasibility() noexcept;
  // The index of the most negative of u[0, size) below -dual_tolerance,
  // equalities (equality[k], if given) aside; -1 if none.
  int most_negative_multiplier(const ActiveVector& u, int size, const bool* equality) const noexcept;
  // The most violated inactive constraint (or -1) and its side; also
  // records the largest scaled violation of x over all constraints.
  int most_violated(Scalar* sign) noexcept;
  Scalar max_scaled_violation(const VectorN& x) noexcept;
  bool limit_reached() noexcept;

  // What bringing a violated constraint into the working set came to.
  enum class Entry : std::int8_t {
    kAdded,    // a full step made it active
    kRecheck,  // no step reaches it, but the iterate came from the steps' updates:
               // re-solve from the factors and scan again
    kStopped,  // infeasible (status_ says so) or a limit was hit
  };
  // Resets the counters and flags of one solve and starts its clock.
  void begin_solve() noexcept;
  // The result of a solve() before the set-up has succeeded.
  void finish_not_set_up() noexcept;
  // The main loop, from a dual feasible working set: brings the most
  // violated constraint in until none is violated, or a limit,
  // infeasibility or a numerical failure ends the solve (status_).
  void iterate() noexcept;
  // Brings the violated constraint p (side sign) in: partial steps drop
  // blocking constraints until the full step makes p active (or no step
  // exists: infeasible).
  Entry bring_in(int p, Scalar sign) noexcept;
  // r_ = R^-1 d_ (the entering normal's basis coefficients) and the dual
  // step length: where the first inequality multiplier reaches zero (inf
  // if none decreases); *blocking is its position, or -1.
  Scalar dual_step_length(int* blocking) noexcept;
  // The primal step length that makes the entering constraint active
  // (w_ = L^-1 sign n_p, rhs_p its signed bound, norm_w2 = |w2_| > 0).
  Scalar primal_step_length(Scalar rhs_p, Scalar norm_w2) const noexcept;
  // Moves y_ by t w2_ (unless the normal is dependent) and the multipliers
  // by -t r_, and counts the step.
  void take_step(Scalar t, bool dependent) noexcept;
  // The working set's minimum recomputed from the factors, then
  // restore_dual_feasibility(); false if a limit was hit.
  bool resolve_from_factors() noexcept;
  void finish() noexcept;

  QpSettings settings_;
  bool matrices_set_ = false;
  bool vectors_set_ = false;
  int n_ = 0;
  int m_ = 0;
  int working_set_size_ = 0;  // q: constraints in the working set

  // Heap buffers sized once in the constructor.
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> factor_storage_;  // n x n: Cholesky factor L (lower)
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> a_storage_;       // m x n, row-major: A with unit rows
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> basis_storage_;   // n x q: Q, orthonormal basis of L^-1 N
  // q x q (ld kMaxN), upper: R, with L^-1 N = Q R.
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> basis_triangle_;

  // Problem vectors (bounds of rows divided by the row norms) and the
  // iterates below: n or m long, set by set_dimensions().
  VectorN g_, lb_, ub_;
  VectorN inverse_diagonal_;  // n: 1 / diag(L)
  VectorM lba_, uba_;         // m: as given
  VectorM row_norm_;          // m: 2-norm of each row of A (0 for a zero row)
  VectorM row_inverse_norm_;  // m: 1 / row_norm_ (0 for a zero row)
  VectorM row_lb_, row_ub_;   // m: normalised row bounds
  VectorM row_values_;        // m: normalised A x (a partial scan: its rows' values, in order)
  // m: a lower bound on the distance of each row's value to its nearer
  // bound at any x within |x - x_scan_| of x_scan_, minus that distance
  // (negative or zero: the row must be evaluated in the next scan).
  VectorM row_margin_;
  VectorN x_scan_;                      // n: x at the last full scan
  std::array<int, kMaxM> scan_rows_{};  // the rows a partial scan evaluates
  // Row i of A is zero outside the columns [row_begin_[i], row_end_[i]):
  // an MPC's rows are (a torque row touches one horizon step's columns, a
  // state row those up to its step), and products, norms and solves with a
  // row need only its span. The storage is kept zero outside it.
  std::array<int, kMaxM> row_begin_{};
  std::array<int, kMaxM> row_end_{};
  Scalar x_scan_norm_ = 0.0;  // |x_scan_|
  bool scan_reference_valid_ = false;
  // The iterate is y_ = L'x; x_ = L^-T y_ only when x_current_.
  bool x_current_ = false;
  // The working set was re-solved and its residual not yet checked.
  bool refinement_pending_ = false;
  // y_ and u_ come from the factors (solve_on_working_set) rather than
  // from the steps' updates.
  bool from_factors_ = false;
  bool warm_start_dropped_ = false;

  // Iterates and work vectors.
  VectorN y0_;           // n: -L^-1 g, so that x0 = L^-T y0 is the unconstrained minimum
  VectorN x_;            // n: iterate
  VectorN y_;            // n: L'x
  VectorN w_;            // n: L^-1 n_p of the entering constraint
  VectorN w2_;           // n: part of w_ orthogonal to the basis
  VectorN z_;            // n: scratch (the stationarity residual)
  VectorN work_n_;       // n: scratch
  ActiveVector d_;       // q: basis coefficients of w_
  ActiveVector r_;       // q: dual step direction R^-1 d
  ActiveVector u_;       // q: multipliers of the working set (normalised rows)
  ActiveVector v_;       // q: scratch
  ActiveVector work_q_;  // q: scratch

  // Working set, in order of entry (equalities first).
  std::array<int, kMaxN> active_id_{};
  std::array<Scalar, kMaxN> active_sign_{};  // +1: lower side, -1: upper side
  std::array<Scalar, kMaxN> active_rhs_{};   // sign * normalised bound
  std::array<bool, kMaxN> active_equality_{};
  std::array<ActiveSide, kMaxConstraints> side_of_{};  // per constraint id

  // Warm start candidates, and the norms of their L^-1 n.
  int candidate_count_ = 0;
  std::array<int, kMaxConstraints> candidate_id_{};
  std::array<Scalar, kMaxConstraints> candidate_sign_{};
  std::array<Scalar, kMaxN> candidate_norm_{};
  // The preview's triangular factor of the candidates' Gram matrix
  // (kMaxN x kMaxN, upper), its right-hand side and multipliers, and the
  // candidate each of its columns stands for.
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> preview_r_;
  ActiveVector preview_rhs_;
  ActiveVector preview_u_;
  std::array<int, kMaxN> preview_candidate_{};

  StartKind start_kind_ = StartKind::kCold;
  Working start_set_;
  VectorN primal_guess_;
  bool have_primal_guess_ = false;

  QpStatus status_ = QpStatus::kNotSetUp;
  Scalar last_scan_violation_ = 0.0;
  bool last_scan_current_ = false;
  int iterations_ = 0;
  int rows_scanned_ = 0;
  double start_time_s_ = 0.0;
  Result result_;
};

}  // namespace gpmpc::core

// The template bodies, one file per phase of the solver.
#include "gpmpc/core/qp/detail/active_set_qp_setup-inl.hpp"
#include "gpmpc/core/qp/detail/active_set_qp_working_set-inl.hpp"
#include "gpmpc/core/qp/detail/active_set_qp_warm_start-inl.hpp"
#include "gpmpc/core/qp/detail/active_set_qp_scan-inl.hpp"
#include "gpmpc/core/qp/detail/active_set_qp_solve-inl.hpp"
