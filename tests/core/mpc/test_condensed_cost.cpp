#include <catch2/catch.hpp>

#include <memory>
#include <random>
#include <vector>

#include "gpmpc/core/mpc/condensed_cost.hpp"
#include "support/allocation_counter.hpp"

using gpmpc::core::CondensedCost;
using gpmpc::core::EffortWeights;
using gpmpc::core::HorizonTargets;
using gpmpc::core::TrackedOutputs;

namespace {

template <int N>
Eigen::Matrix<double, N, N> random_spd(std::mt19937& rng, double scale) {
  std::normal_distribution<double> normal;
  Eigen::Matrix<double, N, N> a;
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i) a(i, j) = normal(rng);
  return scale * (a * a.transpose() / N + 0.1 * Eigen::Matrix<double, N, N>::Identity());
}

template <int N, int Ny>
struct RandomTargets {
  std::array<Eigen::Matrix<double, N, 1>, Ny> position_mean, velocity_mean;
  std::array<Eigen::Matrix<double, N, N>, Ny> position_precision, velocity_precision;
  std::array<std::vector<double>, Ny> time_matrices;
  HorizonTargets<N, Ny> view;

  explicit RandomTargets(std::mt19937& rng) {
    std::normal_distribution<double> normal;
    for (int i = 0; i < Ny; ++i) {
      for (int j = 0; j < N; ++j) {
        position_mean[i](j) = normal(rng);
        velocity_mean[i](j) = normal(rng);
        view.velocity_weight_scale(j, i) = (j % 7 == 3) ? 100.0 : 1.0;
      }
      position_precision[i] = random_spd<N>(rng, 50.0);
      velocity_precision[i] = random_spd<N>(rng, 2.0);
      view.position_mean[i] = position_mean[i].data();
      view.velocity_mean[i] = velocity_mean[i].data();
      view.position_precision[i] = position_precision[i].data();
      view.velocity_precision[i] = velocity_precision[i].data();
      view.position_offset[i] = 0.3 * i;
    }
  }

  // The time matrices of these targets for cost's weights (as GpMpc forms
  // them at construction).
  template <int Nq>
  void form_time_matrices(gpmpc::core::CondensedCost<Nq, N, Ny>& cost, const EffortWeights<Nq>& w, bool joint_space) {
    for (int i = 0; i < Ny; ++i) {
      time_matrices[i].assign(static_cast<std::size_t>(gpmpc::core::PackedTimeMatrices<N>::size(joint_space)), 0.0);
      cost.form_time_matrices(view, i, w, joint_space, time_matrices[i].data());
      view.time_matrices[i] = time_matrices[i].data();
    }
  }
};

// The objective by explicit step-by-step rollout of the double integrators,
// written independently of the condensed form.
template <int Nq, int N, int Ny>
double rollout_cost(const TrackedOutputs<Nq, Ny>& out, const RandomTargets<N, Ny>& t,
                    const Eigen::Matrix<double, Nq, 1>& qd0, const Eigen::Matrix<double, Nq, Nq>& M,
                    const Eigen::Matrix<double, Nq, 1>& V, const EffortWeights<Nq>& w, const Eigen::VectorXd& U,
                    double dt) {
  Eigen::Matrix<double, Nq, 1> qd = qd0;
  Eigen::Matrix<double, Ny, 1> y = out.y, yd = out.ydot;
  Eigen::Matrix<double, N, Ny> Y, Yd;
  Eigen::Matrix<double, Nq, 1> previous_tau = out.previous_torque;
  double cost = 0.0;
  for (int k = 0; k < N; ++k) {
    const Eigen::Matrix<double, Nq, 1> u = U.segment<Nq>(k * Nq);
    // The plant accelerates by the commanded u plus the offset d.
    const Eigen::Matrix<double, Nq, 1> plant_u = u + out.acceleration_offset;
    const Eigen::Matrix<double, Ny, 1> a = out.Jdot * qd + out.J * plant_u;
    y += dt * yd + 0.5 * dt * dt * a;
    yd += dt * a;
    qd += dt * plant_u;
    Y.row(k) = y.transpose();
    Yd.row(k) = yd.transpose();
    const Eigen::Matrix<double, Nq, 1> tau = M * u + V;
    cost += tau.dot(w.torque_weight.asDiagonal() * tau);
    if (k > 0 || out.has_previous_torque) {
      const Eigen::Matrix<double, Nq, 1> rate = tau - previous_tau;
      cost += rate.dot(w.torque_rate_weight.asDiagonal() * rate);
    }
    previous_tau = tau;
    cost += 0.5 * w.joint_velocity_damping * qd.squaredNorm();
  }
  for (int i = 0; i < Ny; ++i) {
    Eigen::Matrix<double, N, 1> e = Y.col(i) - t.position_mean[i];
    e.array() -= t.view.position_offset[i];
    cost += 0.5 * w.position_weight * e.dot(t.position_precision[i] * e);
    const Eigen::Matrix<double, N, 1> ev = Yd.col(i) - t.velocity_mean[i];
    const Eigen::Matrix<double, N, 1> s = t.view.velocity_weight_scale.col(i).cwiseSqrt();
    cost += 0.5 * w.velocity_weight * ev.dot(s.asDiagonal() * t.velocity_precision[i] * s.asDiagonal() * ev);
  }
  cost += 0.5 * w.acceleration_regularisation * U.squaredNorm();
  return cost;
}

template <int Nq, int N, int Ny>
void check_condensed_equals_rollout(bool joint_space, unsigned seed, bool torque_rate = false,
                                    bool previous_torque = false) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  const double dt = 0.01;
  TrackedOutputs<Nq, Ny> out;
  out.joint_space = joint_space;
  Eigen::Matrix<double, Nq, 1> qd0;
  for (int k = 0; k < Nq; ++k) qd0(k) = normal(rng);
  if (joint_space) {
    static_assert(Nq == Ny || Nq != Ny, "");
    out.J.setIdentity();
    out.Jdot.setZero();
  } else {
    for (int i = 0; i < Ny; ++i)
      for (int k = 0; k < Nq; ++k) {
        out.J(i, k) = normal(rng);
        out.Jdot(i, k) = normal(rng);
      }
  }
  for (int i = 0; i < Ny; ++i) out.y(i) = normal(rng);
  out.ydot = out.J * qd0;
  for (int k = 0; k < Nq; ++k) out.acceleration_offset(k) = 0.7 * normal(rng);
  out.Jdot_qd = out.Jdot * qd0;
  const Eigen::Matrix<double, Nq, Nq> M = random_spd<Nq>(rng, 1.0);
  Eigen::Matrix<double, Nq, 1> V;
  for (int k = 0; k < Nq; ++k) V(k) = 5.0 * normal(rng);
  EffortWeights<Nq> w;
  w.position_weight = 1.7;
  w.velocity_weight = 0.4;
  for (int k = 0; k < Nq; ++k) w.torque_weight(k) = 1e-3 * (k + 1);
  w.joint_velocity_damping = 0.05;
  w.acceleration_regularisation = 1e-6;
  if (torque_rate)
    for (int k = 0; k < Nq; ++k) w.torque_rate_weight(k) = 2e-3 * (Nq - k);
  out.has_previous_torque = previous_torque;
  for (int k = 0; k < Nq; ++k) out.previous_torque(k) = 4.0 * normal(rng);

  auto targets = std::make_unique<RandomTargets<N, Ny>>(rng);
  auto cost = std::make_unique<CondensedCost<Nq, N, Ny>>(dt);
  targets->form_time_matrices(*cost, w, joint_space);
  cost->build(out, targets->view, qd0, M, V, w);

  // Only the lower triangle is kept (CondensedCost::H).
  const Eigen::MatrixXd H = cost->H().template selfadjointView<Eigen::Lower>();
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd U(Nq * N);
    for (int i = 0; i < U.size(); ++i) U(i) = 10.0 * normal(rng);
    if (trial == 0) U.setZero();
    const double condensed = 0.5 * U.dot(H * U) + cost->g().dot(U) + cost->c();
    const double explicit_cost = rollout_cost<Nq, N, Ny>(out, *targets, qd0, M, V, w, U, dt);
    CAPTURE(trial, condensed, explicit_cost);
    CHECK(condensed == Approx(explicit_cost).epsilon(1e-9));
  }
}

}  // namespace

TEST_CASE("the condensed cost equals the rollout cost in joint space", "[mpc][condense]") {
  check_condensed_equals_rollout<2, 20, 2>(true, 1);
  check_condensed_equals_rollout<4, 45, 4>(true, 2);
}

TEST_CASE("with a torque-rate weight the condensed cost equals the rollout cost", "[mpc][condense][rate]") {
  // From the last applied torque, and without one (the first step).
  check_condensed_equals_rollout<2, 20, 2>(true, 11, true, true);
  check_condensed_equals_rollout<2, 20, 2>(true, 12, true, false);
  check_condensed_equals_rollout<4, 45, 4>(true, 13, true, true);
  check_condensed_equals_rollout<2, 20, 2>(false, 14, true, true);
  check_condensed_equals_rollout<4, 45, 3>(false, 15, true, true);
  check_condensed_equals_rollout<4, 45, 3>(false, 16, true, false);
}

TEST_CASE("the condensed cost equals the rollout cost in task space", "[mpc][condense]") {
  check_condensed_equals_rollout<2, 20, 2>(false, 3);
  check_condensed_equals_rollout<4, 45, 3>(false, 4);
  check_condensed_equals_rollout<3, 7, 1>(false, 5);
}

TEST_CASE("forming the condensed cost allocates nothing", "[mpc][alloc]") {
  std::mt19937 rng(9);
  auto targets = std::make_unique<RandomTargets<45, 3>>(rng);
  auto cost = std::make_unique<CondensedCost<4, 45, 3>>(0.01);
  auto out = std::make_unique<TrackedOutputs<4, 3>>();
  out->y.setZero();
  out->ydot.setZero();
  out->J.setOnes();
  out->Jdot.setOnes();
  out->Jdot_qd.setZero();
  const Eigen::Matrix<double, 4, 4> M = Eigen::Matrix<double, 4, 4>::Identity();
  const Eigen::Matrix<double, 4, 1> V = Eigen::Matrix<double, 4, 1>::Ones();
  const EffortWeights<4> w;
  targets->form_time_matrices(*cost, w, false);
  gpmpc::test::NoAllocationGuard guard;
  cost->build(*out, targets->view, V, M, V, w);
  const auto allocations = guard.stop();
  CHECK(allocations == 0);
}
