// The solver's kernels against Eigen: the blocked triangular solves on every
// remainder of the block size and on a trailing block of a larger factor (as
// the solver uses them for a bound's normal), and the dot products of listed rows.
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "gpmpc/core/qp/detail/kernels.hpp"

namespace {

Eigen::MatrixXd random_factor(int n, std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) M(i, j) = normal(rng);
  }
  const Eigen::MatrixXd H = M * M.transpose() + 0.1 * Eigen::MatrixXd::Identity(n, n);
  return H.llt().matrixL();
}

Eigen::VectorXd random_vector(int n, std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = normal(rng);
  return v;
}

}  // namespace

TEST_CASE("blocked triangular solves match Eigen's", "[qp][triangular]") {
  std::mt19937 rng(7);
  for (int n : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 13, 40, 90, 181, 256}) {
    CAPTURE(n);
    const Eigen::MatrixXd L = random_factor(n, rng);
    const Eigen::VectorXd inverse_diagonal = L.diagonal().cwiseInverse();
    const Eigen::VectorXd b = random_vector(n, rng);

    Eigen::VectorXd lower = b;
    gpmpc::core::qp_detail::solve_lower_in_place(L.data(), n, inverse_diagonal.data(), n, lower.data());
    const Eigen::VectorXd lower_reference = L.triangularView<Eigen::Lower>().solve(b);
    CHECK((L * lower - b).norm() <= 1e-12 * (1.0 + b.norm()) * L.norm() * (1.0 + lower.norm()));
    CHECK((lower - lower_reference).norm() <= 1e-9 * (1.0 + lower_reference.norm()));

    Eigen::VectorXd upper = b;
    gpmpc::core::qp_detail::solve_lower_transpose_in_place(L.data(), n, inverse_diagonal.data(), n, upper.data());
    const Eigen::VectorXd upper_reference = L.transpose().triangularView<Eigen::Upper>().solve(b);
    CHECK((L.transpose() * upper - b).norm() <= 1e-12 * (1.0 + b.norm()) * L.norm() * (1.0 + upper.norm()));
    CHECK((upper - upper_reference).norm() <= 1e-9 * (1.0 + upper_reference.norm()));
  }
}

TEST_CASE("the lower solve works on a trailing block with the full leading dimension", "[qp][triangular]") {
  std::mt19937 rng(11);
  const int n = 23;
  const Eigen::MatrixXd L = random_factor(n, rng);
  const Eigen::VectorXd inverse_diagonal = L.diagonal().cwiseInverse();
  for (int start : {0, 1, 5, 18, 22}) {
    CAPTURE(start);
    const int tail = n - start;
    const Eigen::VectorXd b = random_vector(tail, rng);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    x.tail(tail) = b;
    const Eigen::Index corner = static_cast<Eigen::Index>(start) * n + start;
    gpmpc::core::qp_detail::solve_lower_in_place(L.data() + corner, n, inverse_diagonal.data() + start, tail,
                                                 x.data() + start);
    const Eigen::MatrixXd block = L.bottomRightCorner(tail, tail);
    const Eigen::VectorXd reference = block.triangularView<Eigen::Lower>().solve(b);
    CHECK((x.tail(tail) - reference).norm() <= 1e-10 * (1.0 + reference.norm()));
    CHECK(x.head(start).isZero(0.0));
  }
}

TEST_CASE("dot products of listed rows over their spans match Eigen's", "[qp][kernels]") {
  std::mt19937 rng(13);
  for (int n : {1, 3, 4, 5, 8, 11, 40}) {
    const int m = 23;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> A(m, n);
    // Each row zero outside a random span (some empty, some whole).
    std::vector<int> begin(m), end(m);
    for (int i = 0; i < m; ++i) {
      A.row(i) = random_vector(n, rng).transpose();
      std::uniform_int_distribution<int> column(0, n);
      const int a = column(rng), b = column(rng);
      begin[i] = i % 5 == 0 ? 0 : std::min(a, b);
      end[i] = i % 5 == 0 ? n : std::max(a, b);
      for (int j = 0; j < n; ++j)
        if (j < begin[i] || j >= end[i]) A(i, j) = 0.0;
    }
    const Eigen::VectorXd x = random_vector(n, rng);
    for (int count : {0, 1, 3, 4, 5, 9, 23}) {
      CAPTURE(n, count);
      std::vector<int> rows(static_cast<std::size_t>(count));
      std::uniform_int_distribution<int> pick(0, m - 1);
      for (auto& r : rows) r = pick(rng);
      std::vector<double> out(static_cast<std::size_t>(count) + 1, -7.0);  // one guard element
      gpmpc::core::qp_detail::dot_rows(A.data(), n, begin.data(), end.data(), rows.data(), count, x.data(), out.data());
      for (int k = 0; k < count; ++k) {
        const double reference = A.row(rows[static_cast<std::size_t>(k)]).dot(x);
        CHECK(std::abs(out[static_cast<std::size_t>(k)] - reference) <= 1e-12 * (1.0 + std::abs(reference)));
      }
      CHECK(out[static_cast<std::size_t>(count)] == -7.0);
    }
  }
}
