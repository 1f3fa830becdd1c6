// Problem generators and an independent KKT check for the QP tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Core>
#include <Eigen/QR>

#include "gpmpc/core/qp/qp_types.hpp"
#include "gpmpc/setup/qpseq_reader.hpp"

namespace gpmpc::test {

using qpseq::QpProblem;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct RandomQpOptions {
  int n = 10;
  int m = 20;
  double equality_fraction = 0.0;     // rows with lbA = ubA
  double duplicate_fraction = 0.0;    // rows copied from an earlier row (same bounds)
  double dependent_fraction = 0.0;    // rows that combine two earlier rows, tight at the feasible point
  double tiny_row_fraction = 0.0;     // rows scaled by 1e-4 (like position rows)
  double equal_bound_fraction = 0.0;  // variables with lb = ub
  double condition = 1e4;             // of H
};

// A feasible, strictly convex QP: rows and bounds are built around a point
// x_feasible with random slacks (some zero), and g pushes the unconstrained
// minimum far outside so that many constraints bind.
inline QpProblem random_qp(std::mt19937& rng, const RandomQpOptions& o, Eigen::VectorXd* x_feasible = nullptr) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int n = o.n;
  const int m = o.m;
  QpProblem p;
  p.n = n;
  p.m = m;
  // H = Q diag(eigenvalues) Q' with log-spaced eigenvalues.
  Eigen::MatrixXd B(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) B(i, j) = normal(rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(B);
  const Eigen::MatrixXd Q = qr.householderQ();
  Eigen::VectorXd eig(n);
  for (int i = 0; i < n; ++i) eig[i] = std::pow(o.condition, n > 1 ? -double(i) / (n - 1) : 0.0);
  p.H = Q * eig.asDiagonal() * Q.transpose();
  p.H = 0.5 * (p.H + p.H.transpose()).eval();

  Eigen::VectorXd xf(n);
  for (int j = 0; j < n; ++j) xf[j] = normal(rng);
  p.g.resize(n);
  for (int j = 0; j < n; ++j) p.g[j] = 10.0 * normal(rng);

  const auto slack = [&]() { return uniform(rng) < 0.3 ? 0.0 : uniform(rng) * 2.0; };
  p.lb.resize(n);
  p.ub.resize(n);
  for (int j = 0; j < n; ++j) {
    p.lb[j] = uniform(rng) < 0.2 ? -kInf : xf[j] - slack();
    p.ub[j] = uniform(rng) < 0.2 ? kInf : xf[j] + slack();
    if (uniform(rng) < o.equal_bound_fraction) p.lb[j] = p.ub[j] = xf[j];
  }
  p.A.resize(m, n);
  p.lbA.resize(m);
  p.ubA.resize(m);
  for (int i = 0; i < m; ++i) {
    const double kind = uniform(rng);
    double threshold = o.duplicate_fraction;
    if (i >= 1 && kind < threshold) {
      const int src = std::uniform_int_distribution<int>(0, i - 1)(rng);
      p.A.row(i) = p.A.row(src);
      p.lbA[i] = p.lbA[src];
      p.ubA[i] = p.ubA[src];
      continue;
    }
    threshold += o.dependent_fraction;
    if (i >= 2 && kind < threshold) {
      const int a = std::uniform_int_distribution<int>(0, i - 1)(rng);
      const int b = std::uniform_int_distribution<int>(0, i - 1)(rng);
      p.A.row(i) = 0.7 * p.A.row(a) + 1.3 * p.A.row(b);
      const double v = p.A.row(i).dot(xf);
      p.lbA[i] = uniform(rng) < 0.5 ? v : -kInf;
      p.ubA[i] = std::isfinite(p.lbA[i]) ? kInf : v;
      continue;
    }
    for (int j = 0; j < n; ++j) p.A(i, j) = normal(rng);
    if (uniform(rng) < o.tiny_row_fraction) p.A.row(i) *= 1e-4;
    const double v = p.A.row(i).dot(xf);
    const double scale = p.A.row(i).norm();
    threshold += o.equality_fraction;
    if (kind < threshold) {
      p.lbA[i] = p.ubA[i] = v;
    } else {
      p.lbA[i] = uniform(rng) < 0.3 ? -kInf : v - scale * slack();
      p.ubA[i] = uniform(rng) < 0.3 ? kInf : v + scale * slack();
    }
  }
  if (x_feasible != nullptr) *x_feasible = xf;
  return p;
}

struct KktCheck {
  double stationarity = 0.0;     // relative to max(1, |g|, |Hx|)
  double primal = 0.0;           // scaled, as qpseq::max_scaled_violation
  double dual = 0.0;             // wrong-sign or unbounded-side multipliers, relative
  double complementarity = 0.0;  // relative, see check_kkt
};

// KKT conditions of (x, lambda) computed from the problem alone.
template <typename Result>
KktCheck check_kkt(const QpProblem& p, const Result& r) {
  KktCheck k;
  const Eigen::VectorXd x = r.x;
  const Eigen::VectorXd lb_mult = r.lambda_bounds;
  const Eigen::VectorXd row_mult = r.lambda_rows;
  const Eigen::VectorXd Hx = p.H * x;
  const double scale = std::max({1.0, p.g.lpNorm<Eigen::Infinity>(), Hx.lpNorm<Eigen::Infinity>()});
  Eigen::VectorXd grad = Hx + p.g - lb_mult;
  if (p.m > 0) grad -= p.A.transpose() * row_mult;
  k.stationarity = grad.lpNorm<Eigen::Infinity>() / scale;
  k.primal = qpseq::max_scaled_violation(p, x);
  // Complementarity is measured on normalised rows, relative to the largest
  // multiplier and the bound's size: |lambda_i s_i| / (max(1, |lambda|_inf)
  // max(1, |b_i|)), so that it reads as a relative slack of the active rows.
  double lambda_scale = 1.0;
  for (int j = 0; j < p.n; ++j) lambda_scale = std::max(lambda_scale, std::abs(lb_mult[j]));
  for (int i = 0; i < p.m; ++i) lambda_scale = std::max(lambda_scale, std::abs(row_mult[i]) * p.A.row(i).norm());
  const auto side = [&](double mult, double value, double lower, double upper, double norm) {
    // mult > 0: lower side active; mult < 0: upper side active.
    const double m_norm = std::abs(mult) * norm;  // multiplier of the normalised row
    const double bound = mult > 0.0 ? lower : upper;
    if (mult == 0.0) return;
    if (!std::isfinite(bound)) {
      k.dual = std::max(k.dual, m_norm / scale);
      return;
    }
    const double slack = std::abs(value - bound) / norm;
    k.complementarity =
        std::max(k.complementarity, m_norm * slack / (lambda_scale * std::max(1.0, std::abs(bound) / norm)));
  };
  for (int j = 0; j < p.n; ++j) side(lb_mult[j], x[j], p.lb[j], p.ub[j], 1.0);
  for (int i = 0; i < p.m; ++i) {
    const double norm = p.A.row(i).norm();
    if (norm > 0.0) side(row_mult[i], p.A.row(i).dot(x), p.lbA[i], p.ubA[i], norm);
  }
  return k;
}

}  // namespace gpmpc::test
