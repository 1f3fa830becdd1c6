// The GP-MPC controller: one step() per control period turns the measured
// state into a torque (README.md at the top of the repository places it
// among the other components, under "Components").
//
// Each step:
//   1. read the GP schedule's window for this step (means, precisions) and
//      the condensed cost's time matrices of that window, formed for every
//      schedule step at construction (condensed_cost.hpp, "Structure");
//   2. linearise at the measured state: M, V from the controller's model,
//      and the tracked outputs y with J, J̇ (task space) or y = q (joint
//      space);
//   3. condense the cost (condensed_cost.hpp) and the limits into a dense QP
//      in U = [q̈_0; …; q̈_{N-1}]:
//        torque rows   τ_min − V ≤ M q̈_k ≤ τ_max − V        (always hard)
//        joint rows    q_min ≤ q_{k+1} ≤ q_max               (state rows)
//        output rows   y_min ≤ y_{k+1} ≤ y_max (task space)  (state rows)
//   4. solve it (ActiveSetQp, warm-started from the previous step's working
//      set, moved one horizon step or kept as it is: WarmStartShift);
//   5. τ = M q̈_0 + V, clipped to the torque limits.
//
// Torque rate (beyond the paper). weights.torque_rate_weight > 0 adds the
// cost of each step's torque change, the first from the torque this
// controller applied last (condensed_cost.hpp); 0 (the default) is the
// paper's objective.
//
// Relaxation. When the measured state already violates a state limit, or
// the hard QP is infeasible (torque and state limits cannot all hold), the
// step is solved again with the state rows softened: one slack s_j ≥ 0 per
// horizon step, shared by that step's state rows (in their own units, rad or
// m), with the exact L1 penalty ρ Σ s_j plus ½ μ Σ s_j². Torque rows stay
// hard. Such a step is reported as relaxed.
//
// Fallback. A step whose QP is not optimal still yields a torque within
// limits, and is counted: the iterate if the solver says it is feasible
// (iteration or time limit), else the previous plan shifted one step, else
// gravity compensation with joint damping.
//
// Offset-free option (beyond the paper). With disturbance_observer on, the
// controller estimates a constant joint-acceleration disturbance from the
// last step, d ← (1 − β) d + β (q̇_meas − q̇_prev)/Δt − q̈_applied, where
// q̈_applied is the model acceleration of the torque actually applied, and
// adds it to the prediction. It removes the steady offset a model error
// leaves (on the WAM, gravity-model mismatch). Off by default.
//
// Adaptive model (beyond the paper). With adaptive_model on (SerialArm
// models only), each step first feeds the last period, its start and end
// states and the torque this controller applied, to a ParameterEstimator
// (model/parameter_estimator.hpp), and the model's links and rotors take
// its parameters (the nominal ones while it has fallen back): M, V and the
// torque rows of this step follow the estimate, and V includes the
// estimated friction when that is estimated. reset() keeps the estimate
// (it describes the arm, not the skill); warm_up() forgets it.
//
// Torque rate (beyond the paper). weights.torque_rate_weight costs the
// change of torque between horizon steps and from the torque applied over
// the last period to the first (condensed_cost.hpp). torque_rate_limit_nmps
// bounds the change: from the last applied torque to the first step as a
// narrowing of that step's torque rows, and between horizon steps l − 1
// and l as rows M (q̈_l − q̈_(l−1)) within ±rate·Δt (M and V frozen over the
// horizon, as everywhere), so that the plan knows the limit it will meet.
// Without a limit those rows are not there.
//
// Velocity weight near the limits (the paper's rule for its constrained
// LASA run, IV.B / Fig. 5). On every control step whose horizon, forward or
// backward in time, sees the GP position mean outside a task-space limit,
// the velocity weight of every tracked output over the whole horizon is
// multiplied by velocity_weight_outside_limits, so that the arm keeps the
// demonstrated velocity profile (the shape) where the mean path is
// unreachable. Forward is this step's horizon t + Δt … t + NΔt; backward
// the N control times up to t (t − (N − 1)Δt … t; near the start, the
// first horizon). The GP mean, not the controller's own prediction, is
// judged: the prediction is held inside the limits by the QP, while the
// mean says where the demonstration cannot be followed. Depends only on
// the schedule step, so it is decided for every step at construction.
//
// step() allocates nothing, throws nothing and logs nothing.
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "gpmpc/core/model/damped_hold.hpp"
#include "gpmpc/core/gp/horizon_schedule.hpp"
#include "gpmpc/core/memory/prefault.hpp"
#include "gpmpc/core/model/arm_types.hpp"
#include "gpmpc/core/model/parameter_estimator.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/mpc/condensed_cost.hpp"
#include "gpmpc/core/qp/active_set_qp.hpp"
#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

enum class TrackingSpace { kJoint, kTask };

// What a step did when its QP was not optimal.
enum class MpcFallback : std::int8_t {
  kNone,             // the QP's optimum was applied
  kFeasibleIterate,  // iteration/time limit: the solver's feasible point
  kShiftedPlan,      // the previous plan, one step on
  kHold,             // gravity compensation with damping
};

// Where each step's QP starts: the last step's working set moved one
// horizon step (each block of per-step rows, row j taking the side of row
// j + 1), or kept as it is. The move is right while the active rows travel
// towards the start of the horizon with time (a limit ahead coming
// closer); kept is right while they sit at the same horizon steps (a limit
// held along the whole horizon, a torque saturating at its first steps).
enum class WarmStartShift : std::int8_t {
  kAdaptive,   // whichever of the two would have started the last step
               // nearer its final working set, from the one before (ties: moved)
  kShifted,    // always moved
  kUnshifted,  // always kept
};

const char* to_string(TrackingSpace s) noexcept;
const char* to_string(MpcFallback f) noexcept;
const char* to_string(WarmStartShift w) noexcept;

template <int Nq, int Ny>
struct MpcSettings {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  using JointVec = Eigen::Matrix<double, Nq, 1>;
  using OutputVec = Eigen::Matrix<double, Ny, 1>;

  TrackingSpace space = TrackingSpace::kJoint;
  TaskRows<Ny> task_rows{};  // task space: which tool-point coordinates are y
  double period_s = 0.01;    // Δt; must equal the schedules' period
  EffortWeights<Nq> weights;
  JointVec torque_min_nm = JointVec::Constant(-50.0);
  JointVec torque_max_nm = JointVec::Constant(50.0);
  // The most the torque may change per second, N·m/s (inf: no limit):
  // from the last applied torque to the first step, and between the
  // horizon's steps.
  JointVec torque_rate_limit_nmps = JointVec::Constant(kInf);
  JointVec joint_min_rad = JointVec::Constant(-kInf);
  JointVec joint_max_rad = JointVec::Constant(kInf);
  OutputVec output_min = OutputVec::Constant(-kInf);  // task space, m
  OutputVec output_max = OutputVec::Constant(kInf);
  double velocity_weight_outside_limits = 1.0;  // the paper's Fig. 5 ×100 rule; 1 = off
  // Joint space: joints that turn freely; their angle error is wrapped to
  // (−π, π] and they have no joint limits.
  std::array<bool, Ny> wrap_angle{};
  double slack_linear_weight = 1e4;     // ρ, per unit of violation (rad or m)
  double slack_quadratic_weight = 1e2;  // μ
  bool disturbance_observer = false;
  double disturbance_gain = 0.5;                     // β in (0, 1]
  bool adaptive_model = false;                       // SerialArm models only
  ParameterEstimatorSettings adaptive;               // its period_s is taken from period_s
  double hold_damping_nms = kDefaultHoldDampingNms;  // fallback hold (model/damped_hold.hpp)
  WarmStartShift warm_start_shift = WarmStartShift::kAdaptive;
  QpSettings qp;
};

// A step's result without its arrays: the same for every shape.
struct MpcStepStatus {
  int step = 0;  // schedule step used
  bool torque_clipped = false;
  QpStatus qp_status = QpStatus::kNotSetUp;
  int qp_iterations = 0;
  int active_set_size = 0;
  bool relaxed = false;
  double max_slack = 0.0;  // largest state-row violation allowed, rad or m
  MpcFallback fallback = MpcFallback::kNone;
  bool velocity_weight_raised = false;  // velocity_weight_outside_limits applied this step
  bool model_adapted = false;           // the adaptive model changed the model this step
  bool adaptive_fallback = false;       // the adaptive model is on the nominal parameters
  double adapt_us = 0.0;                // the estimator's update and the model's change
  double gp_read_us = 0.0, condense_us = 0.0, qp_us = 0.0, total_us = 0.0;
};

template <int Nq, int N, int Ny>
struct MpcStepResult : MpcStepStatus {
  using JointVec = Eigen::Matrix<double, Nq, 1>;
  using OutputVec = Eigen::Matrix<double, Ny, 1>;

  JointVec torque_nm = JointVec::Zero();             // applied, within limits
  JointVec planned_acceleration = JointVec::Zero();  // q̈_0 of the plan
  Eigen::Matrix<double, N, Nq> predicted_q;          // horizon steps 1..N
  Eigen::Matrix<double, N, Nq> predicted_qd;
  Eigen::Matrix<double, N, Ny> predicted_y;   // outputs (task space: m)
  Eigen::Matrix<double, N, Ny> predicted_yd;  // their rates
  OutputVec gp_mean = OutputVec::Zero();      // GP mean and std at the current time
  OutputVec gp_std = OutputVec::Zero();
  OutputVec tracking_error = OutputVec::Zero();  // y − mean (wrapped where set)
  JointVec disturbance = JointVec::Zero();       // estimated q̈ disturbance

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

// Model: SerialArm<Nq> or PlanarTwoLinkArm (the concept in serial_arm.hpp).
template <class Model, int N, int Ny>
class GpMpc {
 public:
  static constexpr int kNq = Model::kNq;
  static constexpr int kNu = kNq * N;
  static constexpr int kMaxStateRows = N * (kNq + Ny);
  static constexpr int kMaxRateRows = kNq * (N - 1);  // torque_rate_limit_nmps: steps 1 … N − 1
  static constexpr int kMaxHardRows = kNq * N + kMaxRateRows + kMaxStateRows;
  static constexpr int kMaxSoftRows = kNq * N + kMaxRateRows + 2 * kMaxStateRows;
  using JointVec = Eigen::Matrix<double, kNq, 1>;
  using JointMat = Eigen::Matrix<double, kNq, kNq>;
  using Settings = MpcSettings<kNq, Ny>;
  using Result = MpcStepResult<kNq, N, Ny>;
  using Schedules = std::array<const HorizonSchedule<N>*, Ny>;
  // The QP's rows, row-major: ActiveSetQp reads them in place.
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using QpWorkingSet = typename ActiveSetQp<kNu, kMaxHardRows>::Working;

  // schedules[i] is the GP schedule of output i (joint i, or task row i);
  // they must outlive the controller. Throws SetupError on bad settings.
  GpMpc(const Model& model, const Schedules& schedules, const Settings& settings);

  // One control step at skill time t_s (seconds since the schedule's
  // start) from the measured state. Allocation-free, noexcept.
  const Result& step(double t_s, const JointVec& q, const JointVec& qd) noexcept;
  const Result& last_result() const noexcept { return result_; }

  // Forgets the previous plan, working sets and disturbance estimate.
  void reset() noexcept;

  // Start-up, from the start state (q, qd): takes every path a step can
  // take once, so that their first-time costs (code and stack pages, Eigen's
  // lazily queried cache sizes, cold predictors and caches) fall here and
  // not on a real step, then forgets it all. Steps at the start and at later
  // schedule times (targets away from q: constraints enter, the next step
  // warm-starts from the shifted set), one solve of the relaxed problem
  // (its own solver and code, else first run by the first relaxed step),
  // then reset() and the result cleared: the controller then answers as a
  // fresh one does. Allocation-free, noexcept.
  void warm_up(const JointVec& q, const JointVec& qd) noexcept;
  // While no state has come: the first step a real state will take (from
  // (q, qd) at the skill's start), then forgotten as by warm_up(). Run once
  // a period, it keeps that step's code and data in the caches as a running
  // loop keeps them, so the first real step costs what any step does.
  // Allocation-free, noexcept; one step's time.
  void rehearse_first_step(const JointVec& q, const JointVec& qd) noexcept;

  const Settings& settings() const noexcept { return settings_; }
  // K_d of the fallback's damped hold ([run] hold_damping_nms); start-up.
  void set_hold_damping(double damping_nms) noexcept { settings_.hold_damping_nms = damping_nms; }
  const Model& model() const noexcept { return model_; }
  // The adaptive model's estimator and its counters; null unless adaptive_model.
  const ParameterEstimator<kNq>* parameter_estimator() const noexcept { return estimator_.get(); }
  int num_hard_rows() const noexcept { return hard_rows_; }

  // The last QP as loaded (for recording and benchmarks); of the Hessian,
  // the lower triangle (CondensedCost::H).
  const Eigen::MatrixXd& qp_hessian() const noexcept { return cost_.H(); }
  const Eigen::VectorXd& qp_gradient() const noexcept { return cost_.g(); }
  const RowMatrix& qp_rows() const noexcept { return a_hard_; }
  // Row r of qp_rows() is zero outside the columns [qp_row_begin()[r], qp_row_end()[r]).
  const int* qp_row_begin() const noexcept { return row_begin_.data(); }
  const int* qp_row_end() const noexcept { return row_end_.data(); }
  const Eigen::VectorXd& qp_row_lower() const noexcept { return lba_hard_; }
  const Eigen::VectorXd& qp_row_upper() const noexcept { return uba_hard_; }

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW

 private:
  void linearise(const JointVec& q, const JointVec& qd) noexcept;
  // The adaptive model's update from the last period (adaptive_model only).
  void adapt_model(const JointVec& q, const JointVec& qd) noexcept;
  // The model and friction the estimator's parameters() describe.
  void apply_estimated_parameters() noexcept;
  void read_targets(int step, const JointVec& q) noexcept;
  bool gp_mean_leaves_limits(int step) const noexcept;
  bool velocity_weight_raised(int step) const noexcept;
  // The multiplier of the velocity weight at a schedule step (1 unless raised).
  double velocity_weight_scale(int step) const noexcept;
  // Start-up: the condensed cost's time matrices of every schedule step.
  void form_time_matrices();
  std::size_t time_matrix_size() const noexcept {
    return static_cast<std::size_t>(PackedTimeMatrices<N>::size(settings_.space == TrackingSpace::kJoint));
  }
  void build_constant_rows() noexcept;
  void build_rows() noexcept;
  bool state_violates_limits(const JointVec& q) const noexcept;
  bool solve_hard() noexcept;
  bool solve_soft() noexcept;
  void choose_warm_start() noexcept;
  // Rows on which `from`, moved `shift` horizon steps (0 or 1), differs
  // from `to` (the last horizon step, which a move leaves empty, not counted).
  int differing_rows(const QpWorkingSet& from, const QpWorkingSet& to, int shift) const noexcept;
  void predict(const Eigen::VectorXd& U) noexcept;
  void apply_fallback(const JointVec& q, const JointVec& qd) noexcept;
  void clear_result() noexcept;
  // reset(), and the plans, the previous velocity and the result cleared:
  // the controller then answers as a fresh one does.
  void forget_everything() noexcept;

  Model model_;
  // Adaptive model: the model as constructed (restored exactly, not
  // through θ), the estimator, and the friction of its parameters.
  Model nominal_model_;
  std::unique_ptr<ParameterEstimator<kNq>> estimator_;
  bool model_on_nominal_ = true;
  JointVec viscous_friction_nms_ = JointVec::Zero();
  JointVec coulomb_friction_nm_ = JointVec::Zero();
  Schedules schedules_;
  Settings settings_;
  // Per schedule step: whether the Fig. 5 rule raises the velocity weight
  // (empty when the rule is off).
  std::vector<bool> velocity_raised_at_step_;
  CondensedCost<kNq, N, Ny> cost_;
  // Per output, the time matrices of each schedule step (PackedTimeMatrices
  // layout): they depend on the schedule step and the weights alone.
  std::array<std::vector<double>, Ny> time_matrices_;

  ActiveSetQp<kNu, kMaxHardRows> hard_qp_;
  ActiveSetQp<kNu + N, kMaxSoftRows> soft_qp_;
  int hard_rows_ = 0;
  int soft_rows_ = 0;

  // Per-step buffers, sized at construction.
  TrackedOutputs<kNq, Ny> outputs_;
  HorizonTargets<N, Ny> targets_;
  JointMat M_;
  JointVec V_;
  // hard_rows × kNu. The joint-limit rows and the zeros of every row do
  // not change: set at construction; build_rows() writes the rest.
  RowMatrix a_hard_;
  std::array<int, kMaxHardRows> row_begin_{}, row_end_{};  // the span of each row (build_constant_rows)
  Eigen::VectorXd lba_hard_, uba_hard_;
  Eigen::VectorXd lb_u_, ub_u_;  // ±inf: U has no bounds of its own
  // State rows: which horizon step each belongs to (for the slacks).
  std::array<int, kMaxStateRows> state_row_step_{};
  int first_state_row_ = 0;
  int rate_rows_ = 0;  // after the torque rows: steps 1 … N − 1, joint by joint
  Eigen::MatrixXd h_soft_;
  RowMatrix a_soft_;
  Eigen::VectorXd g_soft_, lb_soft_, ub_soft_, lba_soft_, uba_soft_;
  Eigen::VectorXd plan_, previous_plan_, disturbance_plan_;
  bool have_previous_plan_ = false;
  QpWorkingSet shifted_;
  // The working set the previous step's solve ended with, against which
  // the last step's tells whether the active rows moved (kAdaptive).
  QpWorkingSet before_last_;

  // Disturbance observer memory.
  JointVec disturbance_ = JointVec::Zero();
  JointVec previous_q_ = JointVec::Zero();
  JointVec previous_qd_ = JointVec::Zero();
  JointVec previous_applied_acceleration_ = JointVec::Zero();
  bool have_previous_state_ = false;

  // This step's torque box for the first horizon step: the limits, within
  // the rate limit's reach of the last applied torque.
  JointVec first_torque_min_ = JointVec::Zero(), first_torque_max_ = JointVec::Zero();
  bool rate_limited_ = false;  // some joint has a finite torque_rate_limit_nmps

  JointVec q_now_ = JointVec::Zero(), qd_now_ = JointVec::Zero();  // the measured state of this step
  Result result_;
};

}  // namespace gpmpc::core

#include "gpmpc/core/mpc/detail/gp_mpc-inl.hpp"
