// The blocked triangular solves against Eigen's, on every remainder of the
// block size, and on a trailing block of a larger factor (as the solver
// uses them for a bound's normal).
#include <random>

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
    gpmpc::core::qp_detail::solve_lower_transpose_in_place(L.data(), n, inverse_diagonal.data(), n,
                                                           upper.data());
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
