// The AVX2 Cholesky kernel (detail/cholesky.hpp) against Eigen's LLT: every
// remainder of its block and tile sizes, a leading dimension larger than n,
// an upper triangle it must leave alone, and the pivots it must refuse.
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "gpmpc/core/qp/detail/cholesky.hpp"

namespace {

Eigen::MatrixXd random_spd(int n, std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd M(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) M(i, j) = normal(rng);
  return M * M.transpose() / n + 0.05 * Eigen::MatrixXd::Identity(n, n);
}

constexpr double kUpperMark = -12345.0;

// H's lower triangle in an lda × n buffer, the rest marked.
Eigen::MatrixXd stored(const Eigen::MatrixXd& H, int lda) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Constant(lda, H.cols(), kUpperMark);
  a.topRows(H.rows()).triangularView<Eigen::Lower>() = H.triangularView<Eigen::Lower>();
  return a;
}

}  // namespace

TEST_CASE("the vector Cholesky kernel equals Eigen's LLT and writes only the lower triangle", "[qp][cholesky]") {
  if (!gpmpc::core::qp_detail::vector_cholesky_available()) {
    WARN("this processor has no AVX2 and FMA: the solver uses Eigen's factorisation, the kernel is not run");
    return;
  }
  std::mt19937 rng(11);
  for (int n : {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15, 16, 17, 19, 20, 23, 40, 45, 90, 127, 128, 180, 181}) {
    for (int extra_rows : {0, 3}) {
      CAPTURE(n, extra_rows);
      const Eigen::MatrixXd H = random_spd(n, rng);
      const int lda = n + extra_rows;
      Eigen::MatrixXd a = stored(H, lda);
      REQUIRE(gpmpc::core::qp_detail::cholesky_lower_in_place(a.data(), n, lda) == n);
      const Eigen::MatrixXd expected = H.llt().matrixL();
      const Eigen::MatrixXd L = a.topRows(n).triangularView<Eigen::Lower>();
      CHECK((L - expected).cwiseAbs().maxCoeff() <= 1e-12 * expected.cwiseAbs().maxCoeff());
      CHECK((L * L.transpose() - H).cwiseAbs().maxCoeff() <= 1e-13 * H.cwiseAbs().maxCoeff());
      // Nothing above the diagonal, and nothing past row n, was written.
      bool untouched = true;
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < j; ++i) untouched = untouched && a(i, j) == kUpperMark;
        for (int i = n; i < lda; ++i) untouched = untouched && a(i, j) == kUpperMark;
      }
      CHECK(untouched);
    }
  }
}

TEST_CASE("the vector Cholesky kernel names the first column that is not positive definite", "[qp][cholesky]") {
  if (!gpmpc::core::qp_detail::vector_cholesky_available()) {
    WARN("this processor has no AVX2 and FMA: the kernel is not run");
    return;
  }
  std::mt19937 rng(12);
  for (int n : {5, 37, 180}) {
    for (int bad : {0, n / 2, n - 1}) {
      for (const char* kind : {"negative pivot", "NaN", "infinity"}) {
        CAPTURE(n, bad, kind);
        Eigen::MatrixXd H = random_spd(n, rng);
        if (kind[0] == 'n') {
          // Row and column `bad` zero but a negative diagonal: the pivot of
          // column `bad` is −1, the ones before it are untouched.
          H.row(bad).setZero();
          H.col(bad).setZero();
          H(bad, bad) = -1.0;
        } else {
          H(bad, bad) =
              kind[0] == 'N' ? std::numeric_limits<double>::quiet_NaN() : std::numeric_limits<double>::infinity();
        }
        Eigen::MatrixXd a = stored(H, n);
        CHECK(gpmpc::core::qp_detail::cholesky_lower_in_place(a.data(), n, n) == bad);
      }
    }
  }
}
