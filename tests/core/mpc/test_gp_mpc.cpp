#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "gpmpc/core/model/model_error.hpp"
#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/mpc/gp_mpc.hpp"
#include "gpmpc/sim/arm_integrator.hpp"
#include "support/allocation_counter.hpp"

namespace core = gpmpc::core;
using core::PlanarTwoLinkArm;
using Vec2 = Eigen::Matrix<double, 2, 1>;

namespace {

constexpr int kN = 20;
constexpr double kDt = 0.01;

// One GP per output from a function of time, noise std per sample.
struct Skill {
  std::vector<core::TimeGp> gps;
  std::vector<std::unique_ptr<core::HorizonSchedule<kN>>> schedules;
  std::array<const core::HorizonSchedule<kN>*, 2> pointers{};

  template <typename Reference>
  Skill(Reference reference, double duration_s, double noise_std, double sigma_f, double length_s) {
    for (int i = 0; i < 2; ++i) {
      core::GpTrainingData d;
      for (int k = 0; k * 0.02 <= duration_s + 1e-9; ++k) {
        d.times_s.push_back(k * 0.02);
        d.targets.push_back(reference(i, k * 0.02));
        d.noise_variances.push_back(noise_std * noise_std);
      }
      core::GpSettings s;
      s.sigma_f = sigma_f;
      s.length_scale_s = length_s;
      gps.emplace_back(s, d);
    }
    core::HorizonGrid grid;
    grid.period_s = kDt;
    grid.num_steps = static_cast<int>(std::lround(duration_s / kDt)) + 1;
    for (int i = 0; i < 2; ++i) {
      schedules.push_back(std::make_unique<core::HorizonSchedule<kN>>(gps[static_cast<std::size_t>(i)], grid));
      pointers[static_cast<std::size_t>(i)] = schedules.back().get();
    }
  }
};

double joint_reference(int joint, double t) {
  return joint == 0 ? -1.0 + 0.4 * std::sin(1.5 * t) : 1.2 + 0.3 * std::cos(2.0 * t);
}

// Task reference: a circle of radius 0.15 m about (0.5, 0.4), in (y, z).
double task_reference(int axis, double t) {
  return axis == 0 ? 0.5 + 0.15 * std::cos(1.2 * t) : 0.4 + 0.15 * std::sin(1.2 * t);
}

core::MpcSettings<2, 2> joint_settings() {
  core::MpcSettings<2, 2> s;
  s.space = core::TrackingSpace::kJoint;
  s.period_s = kDt;
  s.weights.torque_weight = Vec2::Constant(1e-3);
  s.torque_min_nm = Vec2::Constant(-40.0);
  s.torque_max_nm = Vec2::Constant(40.0);
  return s;
}

core::MpcSettings<2, 2> task_settings() {
  core::MpcSettings<2, 2> s = joint_settings();
  s.space = core::TrackingSpace::kTask;
  s.task_rows = core::kPlanarTaskRows;
  s.weights.joint_velocity_damping = 1e-3;
  return s;
}

using PlanarMpc = core::GpMpc<PlanarTwoLinkArm, kN, 2>;
using Integrator = gpmpc::sim::ArmIntegrator<PlanarTwoLinkArm>;

PlanarTwoLinkArm controller_model() {
  return PlanarTwoLinkArm(core::controller_model_parameters(core::PlanarTwoLinkParameters{}, {}));
}

// At rest with the tip at (y, z), elbow up, by inverse kinematics (two 0.5 m links).
void start_at_rest(Integrator& arm, double y, double z) {
  const double q2 = -std::acos((y * y + z * z - 0.5) / 0.5);
  const double q1 = std::atan2(z, y) - std::atan2(0.5 * std::sin(q2), 0.5 + 0.5 * std::cos(q2));
  arm.reset(Vec2(q1, q2), Vec2::Zero());
}

// A solver of the controller's hard QP, loaded with the QP of its last step
// as the controller exposes it (the plan itself is unbounded).
using HardQp = core::ActiveSetQp<PlanarMpc::kNu, PlanarMpc::kMaxHardRows>;
bool load_last_qp(HardQp& qp, const PlanarMpc& mpc) {
  const Eigen::VectorXd free = Eigen::VectorXd::Constant(PlanarMpc::kNu, std::numeric_limits<double>::infinity());
  return qp.set_matrices(mpc.qp_hessian(), mpc.qp_rows()) == core::QpError::kNone &&
         qp.set_vectors(mpc.qp_gradient(), -free, free, mpc.qp_row_lower(), mpc.qp_row_upper()) == core::QpError::kNone;
}

struct LoopStats {
  double max_abs_tau = 0.0;
  double max_error_after = 0.0;  // max |tracking error| after the settle time
  int non_optimal = 0;
  int relaxed = 0;
  int fallback = 0;
  int clipped = 0;  // steps whose torque the final clip changed
  std::int64_t allocations = 0;
  Vec2 final_error = Vec2::Zero();
};

template <typename Reference>
LoopStats run_loop(PlanarMpc& mpc, Integrator& arm, Reference reference, double duration_s, double settle_s,
                   bool task_space) {
  LoopStats stats;
  const PlanarTwoLinkArm truth;
  const int steps = static_cast<int>(std::lround(duration_s / kDt));
  for (int k = 0; k < steps; ++k) {
    const double t = k * kDt;
    const Vec2 q = arm.q(), qd = arm.qd();
    gpmpc::test::NoAllocationGuard guard;
    const auto& r = mpc.step(t, q, qd);
    stats.allocations += guard.stop();
    stats.max_abs_tau = std::max(stats.max_abs_tau, r.torque_nm.cwiseAbs().maxCoeff());
    if (r.qp_status != core::QpStatus::kOptimal) ++stats.non_optimal;
    if (r.relaxed) ++stats.relaxed;
    if (r.fallback != core::MpcFallback::kNone) ++stats.fallback;
    if (r.torque_clipped) ++stats.clipped;
    arm.step(r.torque_nm);
    Vec2 y = arm.q();
    if (task_space) y = truth.tool_position(arm.q()).tail<2>();
    const double t_next = (k + 1) * kDt;
    Vec2 error(y(0) - reference(0, t_next), y(1) - reference(1, t_next));
    if (t_next >= settle_s) stats.max_error_after = std::max(stats.max_error_after, error.cwiseAbs().maxCoeff());
    stats.final_error = error;
  }
  return stats;
}

}  // namespace

TEST_CASE("joint-space GP-MPC tracks a low-variance reference with a 10 percent model error", "[mpc]") {
  Skill skill(joint_reference, 6.0, 0.02, 2.0, 0.3);
  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, joint_settings());
  Integrator arm(PlanarTwoLinkArm{}, {});
  arm.reset(Vec2(joint_reference(0, 0.0), joint_reference(1, 0.0)), Vec2::Zero());
  const LoopStats stats = run_loop(*mpc, arm, joint_reference, 6.0, 1.0, false);
  INFO("max error after 1 s: " << stats.max_error_after << " rad, max |tau| " << stats.max_abs_tau);
  CHECK(stats.allocations == 0);
  CHECK(stats.non_optimal == 0);
  CHECK(stats.fallback == 0);
  // The QP's torque rows hold the limits: the final clip never acts (the
  // applied torque is within limits by that clip, which proves nothing).
  CHECK(stats.clipped == 0);
  CHECK(stats.max_abs_tau <= 40.0);
  CHECK(stats.max_error_after < 0.05);
}

TEST_CASE("task-space GP-MPC tracks a circle within torque and task limits", "[mpc]") {
  Skill skill(task_reference, 6.0, 0.01, 0.5, 0.3);
  core::MpcSettings<2, 2> s = task_settings();
  s.output_max(0) = 0.62;  // cuts the circle on the +y side
  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  Integrator arm(PlanarTwoLinkArm{}, {});
  // Start at rest at the circle's start point, moved inside the cut.
  start_at_rest(arm, task_reference(0, 0.0) > 0.62 ? 0.6 : task_reference(0, 0.0), task_reference(1, 0.0));
  const PlanarTwoLinkArm truth;
  double max_y = 0.0, max_abs_tau = 0.0;
  int non_optimal = 0, clipped = 0;
  for (int k = 0; k < 600; ++k) {
    const auto& r = mpc->step(k * kDt, arm.q(), arm.qd());
    if (r.qp_status != core::QpStatus::kOptimal) ++non_optimal;
    if (r.torque_clipped) ++clipped;
    max_abs_tau = std::max(max_abs_tau, r.torque_nm.cwiseAbs().maxCoeff());
    arm.step(r.torque_nm);
    max_y = std::max(max_y, truth.tool_position(arm.q())(1));
  }
  const Eigen::Vector3d tip = truth.tool_position(arm.q());
  INFO("max y " << max_y << ", final tip (" << tip(1) << ", " << tip(2) << ")");
  CHECK(non_optimal == 0);
  CHECK(clipped == 0);  // the QP held the torque limits, not the final clip
  CHECK(max_abs_tau <= 40.0);
  CHECK(max_y <= 0.62 + 1e-3);  // the limit holds to 1 mm with a 10 % model error
  CHECK(std::hypot(tip(1) - task_reference(0, 6.0), tip(2) - task_reference(1, 6.0)) < 0.02);
}

TEST_CASE("the x100 rule raises the velocity weight exactly where the schedule says, in the stored time matrices",
          "[mpc][condense]") {
  // The time matrices are formed for every schedule step at construction.
  // A controller under the rule must build, on each step, the QP of one
  // whose velocity weight is 100 times larger on the raised steps and the
  // same elsewhere: the stored matrices belong to the step being run.
  Skill skill(task_reference, 3.0, 0.01, 0.5, 0.3);
  core::MpcSettings<2, 2> ruled = task_settings();
  ruled.output_max(0) = 0.62;  // the mean leaves it on the +y side
  ruled.velocity_weight_outside_limits = 100.0;
  core::MpcSettings<2, 2> plain = ruled;
  plain.velocity_weight_outside_limits = 1.0;
  core::MpcSettings<2, 2> heavy = plain;
  heavy.weights.velocity_weight *= 100.0;
  auto with_rule = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, ruled);
  auto without = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, plain);
  auto weighted = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, heavy);
  const Vec2 q(0.2, 1.4), qd(0.3, -0.2);
  int raised = 0, not_raised = 0;
  // Every step, and past the end (the last step's matrices).
  for (int k = 0; k <= 330; ++k) {
    const double t = k * kDt;
    const bool up = with_rule->step(t, q, qd).velocity_weight_raised;
    const PlanarMpc& same = up ? *weighted : *without;
    (up ? weighted : without)->step(t, q, qd);
    up ? ++raised : ++not_raised;
    CAPTURE(t, up);
    const double scale = same.qp_hessian().cwiseAbs().maxCoeff();
    CHECK((with_rule->qp_hessian() - same.qp_hessian()).cwiseAbs().maxCoeff() <= 1e-12 * scale);
    CHECK((with_rule->qp_gradient() - same.qp_gradient()).cwiseAbs().maxCoeff() <=
          1e-12 * std::max(1.0, same.qp_gradient().cwiseAbs().maxCoeff()));
    with_rule->reset();
    without->reset();
    weighted->reset();
  }
  // Both kinds of step were met.
  CHECK(raised > 0);
  CHECK(not_raised > 0);
}

TEST_CASE("each step's QP is the condensed cost of that step's own schedule window", "[mpc][condense]") {
  // Joint space, where the linearisation is y = q, J = I: the QP must be
  // that of a cost formed here from the schedule's window of the step the
  // controller runs (round(t / Δt), the last one past the end).
  Skill skill(joint_reference, 2.0, 0.02, 2.0, 0.3);
  const core::MpcSettings<2, 2> s = joint_settings();
  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  auto cost = std::make_unique<core::CondensedCost<2, kN, 2>>(kDt);
  const PlanarTwoLinkArm model = controller_model();
  const Vec2 q(-0.9, 1.3), qd(0.4, -0.1);
  core::TrackedOutputs<2, 2> out;
  out.joint_space = true;
  out.y = q;
  out.ydot = qd;
  out.J.setIdentity();
  out.Jdot.setZero();
  out.Jdot_qd.setZero();
  std::array<std::vector<double>, 2> packed;
  for (auto& p : packed) p.resize(static_cast<std::size_t>(core::PackedTimeMatrices<kN>::size(true)));
  for (int k = 0; k <= 230; k += 7) {
    CAPTURE(k);
    mpc->step(k * kDt, q, qd);
    const int step = std::min(k, skill.schedules[0]->data().num_steps() - 1);
    core::HorizonTargets<kN, 2> targets;
    for (std::size_t i = 0; i < 2; ++i) {
      const core::HorizonScheduleData& data = skill.schedules[i]->data();
      targets.position_mean[i] = data.position_mean(step);
      targets.position_precision[i] = data.position_precision(step);
      targets.velocity_mean[i] = data.velocity_mean(step);
      targets.velocity_precision[i] = data.velocity_precision(step);
    }
    for (std::size_t i = 0; i < 2; ++i) {
      cost->form_time_matrices(targets, static_cast<int>(i), s.weights, true, packed[i].data());
      targets.time_matrices[i] = packed[i].data();
    }
    cost->build(out, targets, qd, model.mass_matrix(q), model.bias_forces(q, qd), s.weights);
    CHECK((mpc->qp_hessian() - cost->H()).cwiseAbs().maxCoeff() == 0.0);
    CHECK((mpc->qp_gradient() - cost->g()).cwiseAbs().maxCoeff() == 0.0);
    mpc->reset();
  }
}

TEST_CASE("the rows the controller gives the QP are zero outside the spans it states", "[mpc]") {
  // ActiveSetQp reads each row only inside its span: a span too narrow
  // would drop coefficients. Task space, with joint and output limits, so
  // that every kind of row is there.
  Skill skill(task_reference, 2.0, 0.01, 0.5, 0.3);
  core::MpcSettings<2, 2> s = task_settings();
  s.joint_min_rad = Vec2(-3.0, -3.0);
  s.joint_max_rad = Vec2(3.0, 3.0);
  s.output_max(0) = 0.62;
  s.output_min(1) = 0.1;
  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  REQUIRE(mpc->num_hard_rows() == 2 * kN + 2 * kN + 2 * kN);
  for (const double t : {0.0, 0.7, 1.9}) {
    mpc->step(t, Vec2(0.2, 1.4), Vec2(0.5, -0.3));
    const auto& A = mpc->qp_rows();
    int outside = 0, inside = 0;
    for (int r = 0; r < mpc->num_hard_rows(); ++r) {
      REQUIRE(0 <= mpc->qp_row_begin()[r]);
      REQUIRE(mpc->qp_row_begin()[r] <= mpc->qp_row_end()[r]);
      REQUIRE(mpc->qp_row_end()[r] <= PlanarMpc::kNu);
      for (int c = 0; c < PlanarMpc::kNu; ++c) {
        const bool in = c >= mpc->qp_row_begin()[r] && c < mpc->qp_row_end()[r];
        if (!in && A(r, c) != 0.0) ++outside;
        if (in && A(r, c) != 0.0) ++inside;
      }
    }
    CAPTURE(t);
    CHECK(outside == 0);
    CHECK(inside > 0);
  }
}

TEST_CASE("the task-space prediction agrees with a rollout of the true kinematics", "[mpc]") {
  // Integrate the joints' double integrator for a plan, evaluate the tip's
  // forward kinematics along it, and compare with the condensed prediction:
  // the consistent form (J̇ q̇_k + J q̈_k) drifts far less than the paper's
  // first-order y_{k+1} = y_k + Δt J q̇_k.
  const PlanarTwoLinkArm arm;
  const Vec2 q0(0.3, 1.1), qd0(1.0, -1.2);
  core::TaskKinematics<2, 2> task;
  arm.task_kinematics(q0, qd0, task);
  core::TrackedOutputs<2, 2> out;
  out.y = task.position_m;
  out.ydot = task.velocity_mps;
  out.J = task.jacobian;
  out.Jdot_qd = task.jacobian_dot_qd_mps2;
  out.Jdot = task.jacobian_dot;

  Eigen::VectorXd U(2 * kN);
  for (int l = 0; l < kN; ++l) U.segment<2>(2 * l) = Vec2(3.0 * std::sin(0.3 * l), -2.0 + 0.1 * l);
  Eigen::Matrix<double, kN, 2> predicted, predicted_rate;
  core::CondensedCost<2, kN, 2>::predict(out, U, kDt, predicted, predicted_rate);

  Vec2 q = q0, qd = qd0;
  Vec2 first_order_y = out.y;  // y_{k+1} = y_k + Δt J(q_0) q̇_k
  double max_error = 0.0, max_first_order_error = 0.0;
  for (int j = 0; j < kN; ++j) {
    const Vec2 u = U.segment<2>(2 * j);
    first_order_y += kDt * out.J * qd;
    q += kDt * qd + 0.5 * kDt * kDt * u;
    qd += kDt * u;
    const Vec2 truth = arm.tool_position(q).tail<2>();
    max_error = std::max(max_error, (predicted.row(j).transpose() - truth).norm());
    max_first_order_error = std::max(max_first_order_error, (first_order_y - truth).norm());
  }
  INFO("consistent form " << max_error << " m, first-order form " << max_first_order_error << " m");
  CHECK(max_error < 2e-3);
  CHECK(max_error < 0.2 * max_first_order_error);
}

TEST_CASE("a state outside a limit relaxes the step and the torque stays within limits", "[mpc]") {
  Skill skill(joint_reference, 3.0, 0.02, 2.0, 0.3);
  core::MpcSettings<2, 2> s = joint_settings();
  s.joint_max_rad(1) = 1.0;  // the arm starts at q2 = 1.5 > 1.0
  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  const auto& r = mpc->step(0.0, Vec2(-1.0, 1.5), Vec2::Zero());
  CHECK(r.relaxed);
  CHECK(r.qp_status == core::QpStatus::kOptimal);
  CHECK(r.max_slack > 0.4);
  CHECK(r.torque_nm.cwiseAbs().maxCoeff() <= 40.0);
  // The plan heads back inside: the predicted q2 falls over the horizon.
  CHECK(r.predicted_q(kN - 1, 1) < r.predicted_q(0, 1));
}

TEST_CASE("torque and state limits that cannot both hold relax the state rows", "[mpc]") {
  Skill skill(joint_reference, 3.0, 0.02, 2.0, 0.3);
  core::MpcSettings<2, 2> s = joint_settings();
  s.joint_max_rad(0) = 0.0;
  s.torque_min_nm = Vec2::Constant(-5.0);
  s.torque_max_nm = Vec2::Constant(5.0);
  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  // Rushing at 8 rad/s toward a limit 0.05 rad away, with 5 N·m to brake.
  const auto& r = mpc->step(0.0, Vec2(-0.05, 1.2), Vec2(8.0, 0.0));
  CHECK(r.relaxed);
  CHECK(r.qp_status == core::QpStatus::kOptimal);
  CHECK(r.max_slack > 0.0);
  CHECK(r.torque_nm.cwiseAbs().maxCoeff() <= 5.0 + 1e-12);
}

TEST_CASE("a QP that is not solved still yields a torque within limits, counted as a fallback", "[mpc]") {
  Skill skill(joint_reference, 3.0, 0.02, 2.0, 0.3);
  core::MpcSettings<2, 2> s = joint_settings();
  s.joint_max_rad(0) = -0.9;
  s.torque_min_nm = Vec2::Constant(-10.0);
  s.torque_max_nm = Vec2::Constant(10.0);
  s.qp.max_iterations = 1;
  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  int fallbacks = 0;
  Integrator arm(PlanarTwoLinkArm{}, {});
  arm.reset(Vec2(-1.0, 1.5), Vec2(2.0, 0.0));
  for (int k = 0; k < 50; ++k) {
    const auto& r = mpc->step(k * kDt, arm.q(), arm.qd());
    if (r.fallback != core::MpcFallback::kNone) ++fallbacks;
    REQUIRE(r.torque_nm.cwiseAbs().maxCoeff() <= 10.0 + 1e-12);
    REQUIRE(r.torque_nm.allFinite());
    arm.step(r.torque_nm);
  }
  CHECK(fallbacks > 0);
}

// The fallback that ran: without a previous plan the hold (the model's
// gravity with damping); after a solved step that plan, one step on. A QP
// allowed no iteration is solved only where its unconstrained optimum is
// feasible, so the two steps below are solved and unsolved by construction.
TEST_CASE("an unsolved step applies the previous plan one step on, or the hold when there is none", "[mpc]") {
  Skill skill(joint_reference, 3.0, 0.02, 2.0, 0.3);
  core::MpcSettings<2, 2> s = joint_settings();
  s.qp.max_iterations = 0;
  s.torque_min_nm = Vec2::Constant(-500.0);  // no torque row binds
  s.torque_max_nm = Vec2::Constant(500.0);
  s.joint_min_rad(1) = 0.85;
  const Vec2 on_reference(joint_reference(0, 0.0), joint_reference(1, 0.0));  // q2 = 1.5, far above
  // Just above the q2 limit and falling at 6 rad/s: the unconstrained plan crosses it.
  const Vec2 far_q(on_reference(0) + 0.8, 0.9), far_qd(6.0, -6.0);

  auto mpc = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  const auto& solved = mpc->step(0.0, on_reference, Vec2::Zero());
  REQUIRE(solved.qp_status == core::QpStatus::kOptimal);
  REQUIRE(solved.fallback == core::MpcFallback::kNone);
  // The plan's second acceleration, from its predicted velocities (no observer).
  const Vec2 second_u = (solved.predicted_qd.row(1) - solved.predicted_qd.row(0)).transpose() / kDt;
  const Vec2 first_u = solved.planned_acceleration;
  REQUIRE((second_u - first_u).norm() > 1e-3);  // one step on is distinguishable from the same step

  const auto& shifted = mpc->step(kDt, far_q, far_qd);
  CHECK(shifted.qp_status == core::QpStatus::kIterationLimit);
  CHECK(shifted.fallback == core::MpcFallback::kShiftedPlan);
  CHECK((shifted.planned_acceleration - second_u).cwiseAbs().maxCoeff() <= 1e-9);

  // Without a plan to shift, the damped hold, with the damping it is given
  // ([run] hold_damping_nms), not the default.
  auto fresh = std::make_unique<PlanarMpc>(controller_model(), skill.pointers, s);
  fresh->set_hold_damping(5.0);
  const auto& held = fresh->step(kDt, far_q, far_qd);
  CHECK(held.fallback == core::MpcFallback::kHold);
  const Vec2 hold = controller_model().gravity_torques(far_q) - 5.0 * far_qd;
  CAPTURE(held.torque_nm.transpose(), hold.transpose());
  CHECK((held.torque_nm - hold).cwiseAbs().maxCoeff() <= 1e-9);
}

// The warm start, adaptive by default: each step's QP starts from the last
// step's working set, moved one horizon step (GpMpc's row layout: torque
// rows l·Nq + k, then blocks of N per-step state rows) where that move
// would have turned the set before it into the last one with no more
// differing rows than keeping it, else kept as it is. A replay of the loaded
// QPs with a solver of its own, started by that rule, must take exactly the
// controller's iterations and find its plan, and controllers set to always
// move or always keep must take what the replays of those starts take. On
// this loop (the circle cut by a limit: the active rows travel along the
// horizon as the limit comes closer, then sit while the path rides it)
// the rule must beat always moving, the start it replaced; keeping alone
// does better here, which is reported, not asserted (core/mpc/README.md
// has the rule against both on the controller's skills).
TEST_CASE("each step's QP starts from the last working set, moved one horizon step or kept", "[mpc]") {
  constexpr int kNq = 2;
  CHECK(core::MpcSettings<2, 2>{}.warm_start_shift == core::WarmStartShift::kAdaptive);
  Skill skill(task_reference, 6.0, 0.01, 0.5, 0.3);
  core::MpcSettings<2, 2> s = task_settings();
  s.output_max(0) = 0.62;  // the circle is cut: limit rows enter and leave the working set
  // The true model: no step starts outside the limit, so every step solves
  // the hard QP that the controller exposes.
  auto mpc = std::make_unique<PlanarMpc>(PlanarTwoLinkArm{}, skill.pointers, s);
  core::MpcSettings<2, 2> moving = s, keeping = s;
  moving.warm_start_shift = core::WarmStartShift::kShifted;
  keeping.warm_start_shift = core::WarmStartShift::kUnshifted;
  auto moving_mpc = std::make_unique<PlanarMpc>(PlanarTwoLinkArm{}, skill.pointers, moving);
  auto keeping_mpc = std::make_unique<PlanarMpc>(PlanarTwoLinkArm{}, skill.pointers, keeping);
  // Row i of `w` moved `shift` horizon steps (0 or 1), the last step empty.
  const auto moved = [&](const HardQp::Working& w, int shift) {
    HardQp::Working out(w.n(), w.m());
    for (int l = 0; l + 1 < kN; ++l)
      for (int k = 0; k < kNq; ++k) out.set_row(l * kNq + k, w.row((l + shift) * kNq + k));
    const int rows = std::min(w.m(), PlanarMpc::kMaxHardRows);  // w.m() never exceeds it
    for (int start = kNq * kN; start + kN <= rows; start += kN)
      for (int j = 0; j + 1 < kN; ++j) out.set_row(start + j, w.row(start + j + shift));
    return out;
  };
  const auto differing = [&](const HardQp::Working& a, const HardQp::Working& b) {
    int count = 0;
    for (int i = 0; i < a.m(); ++i) {
      const bool last_step = i < kNq * kN ? i / kNq == kN - 1 : (i - kNq * kN) % kN == kN - 1;
      if (!last_step && a.row(i) != b.row(i)) ++count;
    }
    return count;
  };
  auto replay = std::make_unique<HardQp>(s.qp);
  // The same QPs from each start alone, and from none, for the comparison.
  auto always_moved = std::make_unique<HardQp>(s.qp);
  auto always_kept = std::make_unique<HardQp>(s.qp);
  auto cold = std::make_unique<HardQp>(s.qp);
  Integrator arm(PlanarTwoLinkArm{}, {});
  start_at_rest(arm, 0.6, task_reference(1, 0.0));
  long controller_iterations = 0, moved_iterations = 0, kept_iterations = 0, cold_iterations = 0;
  long moving_controller_iterations = 0, keeping_controller_iterations = 0;
  int mismatched = 0, active_steps = 0, moves = 0, keeps = 0;
  HardQp::Working before_last;
  for (int k = 0; k < 600; ++k) {
    const auto& r = mpc->step(k * kDt, arm.q(), arm.qd());
    REQUIRE_FALSE(r.relaxed);  // the hard QP is the one exposed
    REQUIRE(r.qp_status == core::QpStatus::kOptimal);
    moving_controller_iterations += moving_mpc->step(k * kDt, arm.q(), arm.qd()).qp_iterations;
    keeping_controller_iterations += keeping_mpc->step(k * kDt, arm.q(), arm.qd()).qp_iterations;
    if (k > 0) {
      const HardQp::Working last = replay->result().working_set;
      const bool move = k == 1 || differing(moved(before_last, 1), last) <= differing(moved(before_last, 0), last);
      (move ? moves : keeps) += 1;
      before_last = last;
      replay->warm_start(move ? moved(last, 1) : last);
      always_moved->warm_start(moved(always_moved->result().working_set, 1));
    }
    for (HardQp* qp : {replay.get(), always_moved.get(), always_kept.get(), cold.get()})
      REQUIRE(load_last_qp(*qp, *mpc));
    cold->cold_start();
    const auto& expected = replay->solve();
    CAPTURE(k, r.qp_iterations, expected.iterations);
    mismatched += expected.iterations != r.qp_iterations ? 1 : 0;
    CHECK((expected.x.head(kNq) - r.planned_acceleration).cwiseAbs().maxCoeff() <= 1e-9);
    active_steps += r.active_set_size > 0 ? 1 : 0;
    controller_iterations += r.qp_iterations;
    moved_iterations += always_moved->solve().iterations;
    kept_iterations += always_kept->solve().iterations;
    cold_iterations += cold->solve().iterations;
    arm.step(r.torque_nm);
  }
  WARN("iterations over 600 steps: adaptive " << controller_iterations << " (" << moves << " moved, " << keeps
                                              << " kept), always moved " << moved_iterations << ", always kept "
                                              << kept_iterations << ", cold " << cold_iterations);
  CHECK(mismatched == 0);
  CHECK(active_steps > 100);  // the working set is not empty most of the time: the start matters
  CHECK(moves > 0);
  CHECK(keeps > 0);
  CHECK(moving_controller_iterations == moved_iterations);
  CHECK(keeping_controller_iterations == kept_iterations);
  CHECK(controller_iterations < moved_iterations);
  CHECK(controller_iterations < cold_iterations);
}

// The stale-warm-start rule (drop a start that would lose at least 4 and
// more than 1/4 of its inequalities) was tuned on the shared sequences; this
// loop's QPs were not among them. Held out, the rule must still fire and
// give the optimum a kept start gives. Whether it pays is reported, not
// asserted: here it does not (core/qp/README.md, "Warm start").
TEST_CASE("held out: on a loop of its own, a dropped stale warm start gives the kept start's optimum", "[mpc][qp]") {
  Skill skill(task_reference, 6.0, 0.01, 0.5, 0.3);
  core::MpcSettings<2, 2> s = task_settings();
  s.output_max(0) = 0.58;
  s.output_min(1) = 0.3;  // the circle is cut on two sides
  auto mpc = std::make_unique<PlanarMpc>(PlanarTwoLinkArm{}, skill.pointers, s);
  core::QpSettings keep_all = s.qp;
  keep_all.stale_warm_start_fraction = 1.0;
  auto dropping = std::make_unique<HardQp>(s.qp);
  auto keeping = std::make_unique<HardQp>(keep_all);
  Integrator arm(PlanarTwoLinkArm{}, {});
  start_at_rest(arm, 0.58, task_reference(1, 0.0));
  int dropped = 0, problems = 0;
  long dropping_iterations = 0, keeping_iterations = 0;  // where a start was dropped
  for (int k = 0; k < 600; ++k) {
    const auto& r = mpc->step(k * kDt, arm.q(), arm.qd());
    arm.step(r.torque_nm);
    if (r.relaxed) continue;  // the soft QP is not exposed
    ++problems;
    for (HardQp* qp : {dropping.get(), keeping.get()}) REQUIRE(load_last_qp(*qp, *mpc));
    const auto& d = dropping->solve();
    const auto& kept = keeping->solve();
    CAPTURE(k);
    REQUIRE(d.status == core::QpStatus::kOptimal);
    REQUIRE(kept.status == core::QpStatus::kOptimal);
    REQUIRE((d.x - kept.x).cwiseAbs().maxCoeff() <= 1e-8);
    REQUIRE_FALSE(kept.warm_start_dropped);
    if (d.warm_start_dropped) {
      ++dropped;
      dropping_iterations += d.iterations;
      keeping_iterations += kept.iterations;
    }
  }
  WARN(problems << " problems, " << dropped << " unshifted starts dropped; on those, " << dropping_iterations
                << " iterations, " << keeping_iterations << " with the starts kept");
  CHECK(problems > 500);
  CHECK(dropped > 0);  // the rule fires on data it was not tuned on
}

TEST_CASE("the disturbance observer removes the steady offset of a model error", "[mpc]") {
  // Hold a static pose against gravity with a 10 % model error.
  auto hold = [](int joint, double) { return joint == 0 ? 0.3 : 0.5; };
  Skill skill(hold, 4.0, 0.02, 2.0, 0.3);
  auto final_error = [&](bool observer, const PlanarTwoLinkArm& model) {
    core::MpcSettings<2, 2> s = joint_settings();
    s.disturbance_observer = observer;
    auto mpc = std::make_unique<PlanarMpc>(model, skill.pointers, s);
    Integrator arm(PlanarTwoLinkArm{}, {});
    arm.reset(Vec2(0.3, 0.5), Vec2::Zero());
    return run_loop(*mpc, arm, hold, 4.0, 3.0, false).final_error.cwiseAbs().maxCoeff();
  };
  // The torque cost alone leaves an offset (holding against gravity costs
  // torque): what the exact model reaches is the observer's target.
  const double exact = final_error(false, PlanarTwoLinkArm{});
  const double without = final_error(false, controller_model());
  const double with = final_error(true, controller_model());
  INFO("steady error: exact model " << exact << " rad, 10 % error " << without << " rad, with the observer " << with
                                    << " rad");
  CHECK(without > exact + 1e-3);
  CHECK(std::abs(with - exact) < 0.1 * (without - exact));
}

TEST_CASE("the adaptive model learns a 20 percent model error and tracks as the exact model does", "[mpc][adaptive]") {
  using ChainArm = core::SerialArm<2>;
  using ChainMpc = core::GpMpc<ChainArm, kN, 2>;
  const core::JointChain truth = core::planar_two_link_chain(core::PlanarTwoLinkParameters{});
  const ChainArm wrong(core::controller_model_chain(truth, {0.2, core::ModelErrorPattern::kAlternating}));
  Skill skill(joint_reference, 8.0, 0.02, 2.0, 0.3);
  struct Outcome {
    double rms_error = 0.0;  // over the last 4 s
    std::int64_t allocations = 0;
    int adapted = 0;
    double mass_matrix_error = 0.0;  // |M_model − M_true| / |M_true| at the end
    core::ParameterEstimatorCounters counters;
  };
  const auto run = [&](const ChainArm& model, bool adaptive) {
    core::MpcSettings<2, 2> s = joint_settings();
    s.adaptive_model = adaptive;
    auto mpc = std::make_unique<ChainMpc>(model, skill.pointers, s);
    gpmpc::sim::ArmIntegrator<ChainArm> arm(ChainArm(truth), {});
    arm.reset(Vec2(joint_reference(0, 0.0), joint_reference(1, 0.0)), Vec2::Zero());
    Outcome outcome;
    double sum = 0.0;
    int counted = 0;
    for (int k = 0; k < 800; ++k) {
      gpmpc::test::NoAllocationGuard guard;
      const auto& r = mpc->step(k * kDt, arm.q(), arm.qd());
      outcome.allocations += guard.stop();
      outcome.adapted += r.model_adapted ? 1 : 0;
      arm.step(r.torque_nm);
      const double t = (k + 1) * kDt;
      if (t > 4.0) {
        sum += (arm.q() - Vec2(joint_reference(0, t), joint_reference(1, t))).squaredNorm();
        ++counted;
      }
    }
    outcome.rms_error = std::sqrt(sum / (2 * counted));
    const Vec2 q = arm.q();
    const ChainArm real(truth);
    outcome.mass_matrix_error = (mpc->model().mass_matrix(q) - real.mass_matrix(q)).norm() / real.mass_matrix(q).norm();
    if (mpc->parameter_estimator() != nullptr) outcome.counters = mpc->parameter_estimator()->counters();
    return outcome;
  };
  const Outcome exact = run(ChainArm(truth), false);
  const Outcome nominal = run(wrong, false);
  const Outcome adaptive = run(wrong, true);
  INFO("RMS error over the last 4 s: exact " << exact.rms_error << " rad, 20 % error " << nominal.rms_error
                                             << " rad, adaptive " << adaptive.rms_error << " rad; M error "
                                             << nominal.mass_matrix_error << " -> " << adaptive.mass_matrix_error);
  CHECK(nominal.rms_error > 1.2 * exact.rms_error);
  CHECK(std::abs(adaptive.rms_error - exact.rms_error) < 0.25 * (nominal.rms_error - exact.rms_error));
  CHECK(adaptive.mass_matrix_error < 0.25 * nominal.mass_matrix_error);
  CHECK(adaptive.allocations == 0);
  CHECK(adaptive.adapted > 400);
  CHECK(adaptive.counters.updates > 700);
  CHECK(adaptive.counters.fallbacks == 0);
  CHECK(nominal.adapted == 0);
}

TEST_CASE("the adaptive model is refused for the planar closed form, and warm-up forgets its estimate",
          "[mpc][adaptive]") {
  Skill skill(joint_reference, 2.0, 0.02, 2.0, 0.3);
  core::MpcSettings<2, 2> s = joint_settings();
  s.adaptive_model = true;
  CHECK_THROWS_WITH(PlanarMpc(controller_model(), skill.pointers, s),
                    Catch::Matchers::Contains("adaptive model needs the arm as a joint chain"));
  s.adaptive.forgetting = 2.0;
  using ChainMpc = core::GpMpc<core::SerialArm<2>, kN, 2>;
  const core::SerialArm<2> arm(core::planar_two_link_chain(core::PlanarTwoLinkParameters{}));
  CHECK_THROWS_WITH(ChainMpc(arm, skill.pointers, s), Catch::Matchers::Contains("forgetting"));
  s.adaptive = {};
  auto mpc = std::make_unique<ChainMpc>(arm, skill.pointers, s);
  const Vec2 q(joint_reference(0, 0.0), joint_reference(1, 0.0));
  mpc->warm_up(q, Vec2::Zero());
  CHECK(mpc->parameter_estimator()->estimate() == mpc->parameter_estimator()->nominal());
  CHECK(mpc->model().mass_matrix(q) == arm.mass_matrix(q));  // restored exactly, not through the parameters
}

TEST_CASE("a torque-rate weight smooths the jump to a distant reference", "[mpc][rate]") {
  // Start 0.4 rad from the reference: the plain objective jumps towards
  // the torque limit at once (the paper's Fig. 1).
  Skill skill(joint_reference, 3.0, 0.02, 2.0, 0.3);
  struct Smoothness {
    double peak_rate = 0.0;  // largest |Δτ| between consecutive steps, N·m
    double rms_rate = 0.0;
    double rms_error = 0.0;  // joint error over the run, rad
    std::int64_t allocations = 0;
  };
  const auto run = [&](double rate_weight, double rate_limit_nmps = core::MpcSettings<2, 2>::kInf) {
    core::MpcSettings<2, 2> s = joint_settings();
    s.weights.torque_rate_weight = Vec2::Constant(rate_weight);
    s.torque_rate_limit_nmps = Vec2::Constant(rate_limit_nmps);
    auto mpc = std::make_unique<PlanarMpc>(PlanarTwoLinkArm{}, skill.pointers, s);
    Integrator arm(PlanarTwoLinkArm{}, {});
    arm.reset(Vec2(joint_reference(0, 0.0) + 0.4, joint_reference(1, 0.0) - 0.4), Vec2::Zero());
    Smoothness out;
    Vec2 previous = PlanarTwoLinkArm{}.gravity_torques(arm.q());
    double rate_sum = 0.0, error_sum = 0.0;
    const int steps = 300;
    for (int k = 0; k < steps; ++k) {
      gpmpc::test::NoAllocationGuard guard;
      const auto& r = mpc->step(k * kDt, arm.q(), arm.qd());
      out.allocations += guard.stop();
      if (k > 0) {
        const Vec2 rate = r.torque_nm - previous;
        out.peak_rate = std::max(out.peak_rate, rate.cwiseAbs().maxCoeff());
        rate_sum += rate.squaredNorm();
      }
      previous = r.torque_nm;
      arm.step(r.torque_nm);
      const double t = (k + 1) * kDt;
      error_sum += (arm.q() - Vec2(joint_reference(0, t), joint_reference(1, t))).squaredNorm();
    }
    out.rms_rate = std::sqrt(rate_sum / (2 * (steps - 1)));
    out.rms_error = std::sqrt(error_sum / (2 * steps));
    return out;
  };
  const Smoothness plain = run(0.0);
  const Smoothness smooth = run(1e-1);
  INFO("peak |dtau| " << plain.peak_rate << " -> " << smooth.peak_rate << " N m per step, RMS " << plain.rms_rate
                      << " -> " << smooth.rms_rate << ", RMS error " << plain.rms_error << " -> " << smooth.rms_error
                      << " rad");
  CHECK(smooth.peak_rate < 0.5 * plain.peak_rate);
  CHECK(smooth.rms_rate < plain.rms_rate);
  CHECK(smooth.rms_error < 2.0 * plain.rms_error);  // smoothing costs some tracking, not the skill
  CHECK(smooth.allocations == 0);

  // A hard limit of 500 N·m/s: 5 N·m per 10 ms step, from the first
  // step on (the first has no applied torque before it to start from).
  // The plan knows it over the whole horizon, so the arm is not pushed by
  // plans it cannot follow: limiting the first step alone gave 0.27 rad.
  const Smoothness limited = run(0.0, 500.0);
  INFO("limited: peak |dtau| " << limited.peak_rate << " N m per step, RMS error " << limited.rms_error << " rad");
  CHECK(plain.peak_rate > 5.0 * 2.0);
  CHECK(limited.peak_rate <= 5.0 + 1e-9);
  CHECK(limited.rms_error < 1.25 * plain.rms_error);
  CHECK(limited.allocations == 0);
}

TEST_CASE("bad controller settings are rejected with a message", "[mpc]") {
  Skill skill(joint_reference, 2.0, 0.02, 2.0, 0.3);
  using Catch::Matchers::Contains;
  auto with = [](auto change) {
    core::MpcSettings<2, 2> s = joint_settings();
    change(s);
    return s;
  };
  const PlanarTwoLinkArm model;
  CHECK_THROWS_WITH(PlanarMpc(model, skill.pointers, with([](auto& s) { s.period_s = 0.02; })), Contains("period"));
  CHECK_THROWS_WITH(PlanarMpc(model, skill.pointers, with([](auto& s) { s.torque_rate_limit_nmps(0) = 0.0; })),
                    Contains("torque-rate limit"));
  CHECK_THROWS_WITH(PlanarMpc(model, skill.pointers, with([](auto& s) { s.torque_max_nm(1) = -50.0; })),
                    Contains("torque limits"));
  CHECK_THROWS_WITH(PlanarMpc(model, {skill.pointers[0], nullptr}, joint_settings()), Contains("no GP schedule"));
  CHECK_THROWS_WITH(PlanarMpc(model, skill.pointers, with([](auto& s) { s.weights.velocity_weight = -1.0; })),
                    Contains("weights"));
}
