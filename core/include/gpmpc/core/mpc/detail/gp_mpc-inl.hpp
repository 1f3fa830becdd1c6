// Template bodies of GpMpc (gp_mpc.hpp).
#pragma once

#include <algorithm>

namespace gpmpc::core {

inline const char* to_string(TrackingSpace s) noexcept {
  switch (s) {
    case TrackingSpace::kJoint: return "joint";
    case TrackingSpace::kTask: return "task";
  }
  return "unknown";
}

inline const char* to_string(MpcFallback f) noexcept {
  switch (f) {
    case MpcFallback::kNone: return "none";
    case MpcFallback::kFeasibleIterate: return "feasible_iterate";
    case MpcFallback::kShiftedPlan: return "shifted_plan";
    case MpcFallback::kHold: return "hold";
  }
  return "unknown";
}

inline const char* to_string(WarmStartShift w) noexcept {
  switch (w) {
    case WarmStartShift::kAdaptive: return "adaptive";
    case WarmStartShift::kShifted: return "shifted";
    case WarmStartShift::kUnshifted: return "unshifted";
  }
  return "unknown";
}

namespace mpc_detail {

template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  throw_setup_error("MPC set-up", parts...);
}

inline double elapsed_us(std::chrono::steady_clock::time_point since) noexcept {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - since).count();
}

inline double wrap_to_pi(double a) noexcept { return a - 2.0 * M_PI * std::round(a / (2.0 * M_PI)); }

}  // namespace mpc_detail

template <class Model, int N, int Ny>
GpMpc<Model, N, Ny>::GpMpc(const Model& model, const Schedules& schedules, const Settings& settings)
    : model_(model),
      nominal_model_(model),
      schedules_(schedules),
      settings_(settings),
      cost_(settings.period_s),
      hard_qp_(settings.qp),
      soft_qp_(settings.qp) {
  using mpc_detail::fail;
  const Settings& s = settings;
  if (!(s.period_s > 0.0) || !std::isfinite(s.period_s)) fail("period_s must be positive, got ", s.period_s);
  if (s.space == TrackingSpace::kJoint && Ny != kNq)
    fail("joint-space tracking needs one output per joint (", kNq, "), got ", Ny);
  for (int i = 0; i < Ny; ++i) {
    const auto* schedule = schedules[static_cast<std::size_t>(i)];
    if (schedule == nullptr) fail("output ", i, " has no GP schedule");
    if (std::abs(schedule->data().grid().period_s - s.period_s) > 1e-12)
      fail("output ", i, "'s GP schedule has period ", schedule->data().grid().period_s, " s, the controller ",
           s.period_s, " s");
    if (s.space == TrackingSpace::kTask) {
      const int row = s.task_rows.rows[static_cast<std::size_t>(i)];
      if (row < 0 || row > 2) fail("task row ", i, " must be 0, 1 or 2 (x, y, z), got ", row);
    }
    if (!(s.output_min(i) <= s.output_max(i))) fail("output ", i, " has limits min > max");
  }
  for (int k = 0; k < kNq; ++k) {
    if (!std::isfinite(s.torque_min_nm(k)) || !std::isfinite(s.torque_max_nm(k)) ||
        !(s.torque_min_nm(k) < s.torque_max_nm(k)))
      fail("joint ", k, " needs finite torque limits with min < max, got [", s.torque_min_nm(k), ", ",
           s.torque_max_nm(k), "] N·m");
    if (!(s.joint_min_rad(k) <= s.joint_max_rad(k))) fail("joint ", k, " has limits min > max");
    if (!(s.weights.torque_weight(k) >= 0.0)) fail("torque weight ", k, " must be >= 0");
    if (!(s.weights.torque_rate_weight(k) >= 0.0 && std::isfinite(s.weights.torque_rate_weight(k))))
      fail("torque-rate weight ", k, " must be >= 0 and finite");
    if (!(s.torque_rate_limit_nmps(k) > 0.0)) fail("torque-rate limit ", k, " must be > 0 (inf: none)");
  }
  const auto& w = s.weights;
  if (!(w.position_weight >= 0.0) || !(w.velocity_weight >= 0.0) || !(w.joint_velocity_damping >= 0.0) ||
      !(w.acceleration_regularisation >= 0.0))
    fail("weights must be >= 0");
  if (!(s.velocity_weight_outside_limits >= 1.0)) fail("velocity_weight_outside_limits must be >= 1");
  if (!(s.slack_linear_weight > 0.0) || !(s.slack_quadratic_weight > 0.0)) fail("slack weights must be > 0");
  if (!(s.disturbance_gain > 0.0 && s.disturbance_gain <= 1.0)) fail("disturbance_gain must be in (0, 1]");
  rate_limited_ = s.torque_rate_limit_nmps.array().isFinite().any();
  first_torque_min_ = s.torque_min_nm;
  first_torque_max_ = s.torque_max_nm;
  if (hard_qp_.set_settings(s.qp) != QpError::kNone) fail("invalid QP settings");
  soft_qp_.set_settings(s.qp);
  if (s.adaptive_model) {
    if constexpr (std::is_same_v<Model, SerialArm<kNq>>) {
      ParameterEstimatorSettings adaptive = s.adaptive;
      adaptive.period_s = s.period_s;
      estimator_ = std::make_unique<ParameterEstimator<kNq>>(model, model.inertial_parameters(), adaptive);
      prefault(estimator_.get(), sizeof(ParameterEstimator<kNq>));
    } else {
      fail("the adaptive model needs the arm as a joint chain (SerialArm); this model has no parameter vector");
    }
  }

  // The Fig. 5 rule depends on the schedule step alone: decided here for
  // every step, so that step() only reads it.
  if (s.velocity_weight_outside_limits > 1.0 && s.space == TrackingSpace::kTask) {
    const int steps = schedules[0]->data().grid().num_steps;
    velocity_raised_at_step_.resize(static_cast<std::size_t>(steps));
    for (int k = 0; k < steps; ++k) velocity_raised_at_step_[static_cast<std::size_t>(k)] = gp_mean_leaves_limits(k);
  }
  form_time_matrices();

  // Row layout: torque rows (step l, joint k) at l·Nq + k; with a rate
  // limit, rate rows (step l ≥ 1, joint k) at Nq·N + (l − 1)·Nq + k; then
  // the state rows, joint limits first, each N long (one per horizon step).
  rate_rows_ = rate_limited_ ? kMaxRateRows : 0;
  hard_rows_ = kNq * N + rate_rows_;
  first_state_row_ = hard_rows_;
  for (int k = 0; k < kNq; ++k) {
    const bool wrapped = s.space == TrackingSpace::kJoint && s.wrap_angle[static_cast<std::size_t>(k)];
    if (!wrapped && (std::isfinite(s.joint_min_rad(k)) || std::isfinite(s.joint_max_rad(k)))) hard_rows_ += N;
  }
  if (s.space == TrackingSpace::kTask)
    for (int i = 0; i < Ny; ++i)
      if (std::isfinite(s.output_min(i)) || std::isfinite(s.output_max(i))) hard_rows_ += N;
  const int state_rows = hard_rows_ - first_state_row_;
  soft_rows_ = first_state_row_ + 2 * state_rows;

  a_hard_.setZero(hard_rows_, kNu);
  build_constant_rows();
  lba_hard_.setZero(hard_rows_);
  uba_hard_.setZero(hard_rows_);
  lb_u_.setConstant(kNu, -std::numeric_limits<double>::infinity());
  ub_u_.setConstant(kNu, std::numeric_limits<double>::infinity());
  h_soft_.setZero(kNu + N, kNu + N);
  a_soft_.setZero(soft_rows_, kNu + N);
  g_soft_.setZero(kNu + N);
  lb_soft_.setConstant(kNu + N, -std::numeric_limits<double>::infinity());
  lb_soft_.tail(N).setZero();
  ub_soft_.setConstant(kNu + N, std::numeric_limits<double>::infinity());
  lba_soft_.setZero(soft_rows_);
  uba_soft_.setZero(soft_rows_);
  plan_.setZero(kNu);
  previous_plan_.setZero(kNu);
  disturbance_plan_.setZero(kNu);
  clear_result();
  outputs_.joint_space = s.space == TrackingSpace::kJoint;
  shifted_.clear(kNu, hard_rows_);
  before_last_.clear(0, 0);
  // Zeroed is not mapped (memory/prefault.hpp). The soft problem's memory
  // is first used by the first relaxed step, which may come at any time.
  prefault(a_hard_);
  prefault(h_soft_);
  prefault(a_soft_);
  for (auto* v : {&lba_hard_, &uba_hard_, &lb_u_, &ub_u_, &g_soft_, &lb_soft_, &ub_soft_, &lba_soft_, &uba_soft_,
                  &plan_, &previous_plan_, &disturbance_plan_})
    prefault(*v);
  prefault(this, sizeof(*this));
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::reset() noexcept {
  have_previous_plan_ = false;
  have_previous_state_ = false;
  before_last_.clear(0, 0);
  disturbance_.setZero();
  hard_qp_.cold_start();
  soft_qp_.cold_start();
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::clear_result() noexcept {
  static_cast<MpcStepStatus&>(result_) = MpcStepStatus{};
  result_.torque_nm.setZero();
  result_.planned_acceleration.setZero();
  result_.predicted_q.setZero();
  result_.predicted_qd.setZero();
  result_.predicted_y.setZero();
  result_.predicted_yd.setZero();
  result_.gp_mean.setZero();
  result_.gp_std.setZero();
  result_.tracking_error.setZero();
  result_.disturbance.setZero();
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::warm_up(const JointVec& q, const JointVec& qd) noexcept {
  const HorizonGrid& grid = schedules_[0]->data().grid();
  constexpr int kTimes = 4;  // the start and three later points of the skill
  for (int i = 0; i < kTimes; ++i) {
    const double t_s = grid.start_s + (i * (grid.num_steps - 1) / kTimes) * settings_.period_s;
    step(t_s, q, qd);
    step(t_s + settings_.period_s, q, qd);
  }
  if (hard_rows_ > first_state_row_) solve_soft();
  forget_everything();
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::rehearse_first_step(const JointVec& q, const JointVec& qd) noexcept {
  step(schedules_[0]->data().grid().start_s, q, qd);
  forget_everything();
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::forget_everything() noexcept {
  reset();
  if (estimator_) {
    estimator_->reset();
    model_ = nominal_model_;
    model_on_nominal_ = true;
    viscous_friction_nms_.setZero();
    coulomb_friction_nm_.setZero();
  }
  plan_.setZero();
  previous_plan_.setZero();
  previous_q_.setZero();
  previous_qd_.setZero();
  previous_applied_acceleration_.setZero();
  clear_result();
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::apply_estimated_parameters() noexcept {
  if constexpr (std::is_same_v<Model, SerialArm<kNq>>) {
    if (estimator_->fallen_back()) {
      if (!model_on_nominal_) model_ = nominal_model_;
      model_on_nominal_ = true;
      viscous_friction_nms_.setZero();
      coulomb_friction_nm_.setZero();
      return;
    }
    const auto& theta = estimator_->parameters();
    if (!model_.set_inertial_parameters(theta)) return;  // the estimator keeps θ physical; kept as it was otherwise
    model_on_nominal_ = false;
    for (int i = 0; i < kNq; ++i) {
      viscous_friction_nms_(i) = theta(kParametersPerJoint * i + kParameterViscousFriction);
      coulomb_friction_nm_(i) = theta(kParametersPerJoint * i + kParameterCoulombFriction);
    }
  }
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::adapt_model(const JointVec& q, const JointVec& qd) noexcept {
  const auto start = std::chrono::steady_clock::now();
  result_.model_adapted = false;
  if (have_previous_state_) {
    const bool was_fallen_back = estimator_->fallen_back();
    const bool changed = estimator_->update(previous_q_, previous_qd_, q, qd, result_.torque_nm);
    if (changed || was_fallen_back != estimator_->fallen_back()) {
      apply_estimated_parameters();
      result_.model_adapted = true;
    }
  }
  result_.adaptive_fallback = estimator_->fallen_back();
  result_.adapt_us = mpc_detail::elapsed_us(start);
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::linearise(const JointVec& q, const JointVec& qd) noexcept {
  M_ = model_.mass_matrix(q);
  V_ = model_.bias_forces(q, qd);
  if (estimator_) {
    for (int i = 0; i < kNq; ++i) {
      const double sign = qd(i) > 0.0 ? 1.0 : (qd(i) < 0.0 ? -1.0 : 0.0);
      V_(i) += viscous_friction_nms_(i) * qd(i) + coulomb_friction_nm_(i) * sign;
    }
  }
  if (settings_.space == TrackingSpace::kJoint) {
    for (int i = 0; i < Ny; ++i) {
      outputs_.y(i) = q(i);
      outputs_.ydot(i) = qd(i);
    }
    outputs_.J.setIdentity();
    outputs_.Jdot.setZero();
    outputs_.Jdot_qd.setZero();
    return;
  }
  ToolKinematics<kNq> tool;
  TaskKinematics<kNq, Ny> task;
  model_.tool_kinematics(q, qd, tool);
  select_task_rows(tool, settings_.task_rows, task);
  outputs_.y = task.position_m;
  outputs_.ydot = task.velocity_mps;
  outputs_.J = task.jacobian;
  outputs_.Jdot_qd = task.jacobian_dot_qd_mps2;
  outputs_.Jdot = task.jacobian_dot;
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::read_targets(int step, const JointVec& q) noexcept {
  const Settings& s = settings_;
  for (int i = 0; i < Ny; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    const HorizonScheduleData& data = schedules_[idx]->data();
    targets_.position_mean[idx] = data.position_mean(step);
    targets_.position_precision[idx] = data.position_precision(step);
    targets_.velocity_mean[idx] = data.velocity_mean(step);
    targets_.velocity_precision[idx] = data.velocity_precision(step);
    // The mean at the current time is the first entry of the previous
    // step's window (its horizon starts one period later).
    const int now = step > 0 ? step - 1 : 0;
    result_.gp_mean(i) = data.position_mean(now)[0];
    result_.gp_std(i) = data.position_std(now)[0];
    double offset = 0.0;
    if (s.space == TrackingSpace::kJoint && s.wrap_angle[idx])
      offset = 2.0 * M_PI * std::round((q(i) - targets_.position_mean[idx][0]) / (2.0 * M_PI));
    targets_.position_offset[idx] = offset;
    const double error = outputs_.y(i) - result_.gp_mean(i);
    result_.tracking_error(i) =
        (s.space == TrackingSpace::kJoint && s.wrap_angle[idx]) ? mpc_detail::wrap_to_pi(error) : error;
  }
  result_.velocity_weight_raised = velocity_weight_raised(step);
  targets_.velocity_weight_scale.setConstant(velocity_weight_scale(step));
  for (int i = 0; i < Ny; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    const std::size_t at = static_cast<std::size_t>(schedules_[idx]->data().clamp_step(step)) * time_matrix_size();
    targets_.time_matrices[idx] = time_matrices_[idx].data() + at;
  }
}

template <class Model, int N, int Ny>
bool GpMpc<Model, N, Ny>::velocity_weight_raised(int step) const noexcept {
  const auto raised_steps = static_cast<int>(velocity_raised_at_step_.size());
  return raised_steps > 0 && velocity_raised_at_step_[static_cast<std::size_t>(std::clamp(step, 0, raised_steps - 1))];
}

template <class Model, int N, int Ny>
double GpMpc<Model, N, Ny>::velocity_weight_scale(int step) const noexcept {
  return velocity_weight_raised(step) ? settings_.velocity_weight_outside_limits : 1.0;
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::form_time_matrices() {
  const Settings& s = settings_;
  const bool joint_space = s.space == TrackingSpace::kJoint;
  for (int i = 0; i < Ny; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    const HorizonScheduleData& data = schedules_[idx]->data();
    std::vector<double>& packed = time_matrices_[idx];
    packed.resize(static_cast<std::size_t>(data.num_steps()) * time_matrix_size());
    for (int k = 0; k < data.num_steps(); ++k) {
      targets_.position_precision[idx] = data.position_precision(k);
      targets_.velocity_precision[idx] = data.velocity_precision(k);
      targets_.velocity_weight_scale.col(i).setConstant(velocity_weight_scale(k));
      cost_.form_time_matrices(targets_, i, s.weights, joint_space,
                               packed.data() + static_cast<std::size_t>(k) * time_matrix_size());
    }
  }
  targets_ = HorizonTargets<N, Ny>{};
}

template <class Model, int N, int Ny>
bool GpMpc<Model, N, Ny>::gp_mean_leaves_limits(int step) const noexcept {
  const Settings& s = settings_;
  // Forward: this step's horizon. Backward: the N control times up to now,
  // which are the horizon of step − N (the first horizon near the start).
  const int backward = step >= N ? step - N : 0;
  for (int i = 0; i < Ny; ++i) {
    const HorizonScheduleData& data = schedules_[static_cast<std::size_t>(i)]->data();
    for (const int window : {step, backward}) {
      const auto mean = data.position_mean(window);
      for (int j = 0; j < N; ++j)
        if (mean[j] < s.output_min(i) || mean[j] > s.output_max(i)) return true;
    }
  }
  return false;
}

// Joint-limit row (joint k, horizon step j): q_k at step j+1 is the free
// response plus Σ_{i≤j} α_{j−i} u_i,k, whatever the state.
// With each row's span (row_begin_, row_end_): a torque row touches its
// horizon step's columns, a state row of step j those of steps 0 … j.
template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::build_constant_rows() noexcept {
  const Settings& s = settings_;
  const HorizonPolynomials& p = cost_.polynomials();
  for (int l = 0; l < N; ++l) {
    for (int k = 0; k < kNq; ++k) {
      row_begin_[static_cast<std::size_t>(l * kNq + k)] = l * kNq;
      row_end_[static_cast<std::size_t>(l * kNq + k)] = (l + 1) * kNq;
    }
    if (l > 0 && rate_rows_ > 0)  // a rate row touches steps l − 1 and l
      for (int k = 0; k < kNq; ++k) {
        row_begin_[static_cast<std::size_t>(kNq * N + (l - 1) * kNq + k)] = (l - 1) * kNq;
        row_end_[static_cast<std::size_t>(kNq * N + (l - 1) * kNq + k)] = (l + 1) * kNq;
      }
  }
  int row = first_state_row_;
  for (int k = 0; k < kNq; ++k) {
    const bool wrapped = s.space == TrackingSpace::kJoint && s.wrap_angle[static_cast<std::size_t>(k)];
    if (wrapped || (!std::isfinite(s.joint_min_rad(k)) && !std::isfinite(s.joint_max_rad(k)))) continue;
    for (int j = 0; j < N; ++j, ++row) {
      for (int i = 0; i <= j; ++i) a_hard_(row, i * kNq + k) = p.position_from_u.entry(j - i);
      row_begin_[static_cast<std::size_t>(row)] = k;
      row_end_[static_cast<std::size_t>(row)] = j * kNq + k + 1;
    }
  }
  for (; row < hard_rows_; ++row) {  // task rows: step j of an output
    const int j = (row - first_state_row_) % N;
    row_begin_[static_cast<std::size_t>(row)] = 0;
    row_end_[static_cast<std::size_t>(row)] = (j + 1) * kNq;
  }
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::build_rows() noexcept {
  const Settings& s = settings_;
  const HorizonPolynomials& p = cost_.polynomials();
  // Torque rows: τ_min − V ≤ M q̈_l ≤ τ_max − V; the first step's within
  // the rate limit's reach of the last applied torque.
  for (int l = 0; l < N; ++l) {
    a_hard_.template block<kNq, kNq>(l * kNq, l * kNq) = M_;
    lba_hard_.template segment<kNq>(l * kNq) = s.torque_min_nm - V_;
    uba_hard_.template segment<kNq>(l * kNq) = s.torque_max_nm - V_;
  }
  lba_hard_.template head<kNq>() = first_torque_min_ - V_;
  uba_hard_.template head<kNq>() = first_torque_max_ - V_;
  // Rate rows: −rate·Δt ≤ M (q̈_l − q̈_(l−1)) ≤ rate·Δt (±inf where a joint has no limit).
  if (rate_rows_ > 0) {
    const JointVec reach = s.torque_rate_limit_nmps * s.period_s;
    for (int l = 1; l < N; ++l) {
      const int row = kNq * N + (l - 1) * kNq;
      a_hard_.template block<kNq, kNq>(row, l * kNq) = M_;
      a_hard_.template block<kNq, kNq>(row, (l - 1) * kNq) = -M_;
      lba_hard_.template segment<kNq>(row) = -reach;
      uba_hard_.template segment<kNq>(row) = reach;
    }
  }
  // Free responses include the estimated disturbance d, a constant
  // acceleration the plant adds to every u_k.
  const double dt = s.period_s;
  int row = first_state_row_;
  for (int k = 0; k < kNq; ++k) {
    const bool wrapped = s.space == TrackingSpace::kJoint && s.wrap_angle[static_cast<std::size_t>(k)];
    if (wrapped || (!std::isfinite(s.joint_min_rad(k)) && !std::isfinite(s.joint_max_rad(k)))) continue;
    for (int j = 0; j < N; ++j, ++row) {
      const double t = (j + 1) * dt;
      const double free = q_now_(k) + t * qd_now_(k) + 0.5 * t * t * disturbance_(k);
      lba_hard_(row) = s.joint_min_rad(k) - free;
      uba_hard_(row) = s.joint_max_rad(k) - free;
      state_row_step_[static_cast<std::size_t>(row - first_state_row_)] = j;
    }
  }
  if (s.space == TrackingSpace::kTask) {
    for (int i = 0; i < Ny; ++i) {
      if (!std::isfinite(s.output_min(i)) && !std::isfinite(s.output_max(i))) continue;
      const JointVec c = outputs_.J.row(i).transpose();
      const JointVec cd = outputs_.Jdot.row(i).transpose();
      for (int j = 0; j < N; ++j, ++row) {
        for (int l = 0; l <= j; ++l)
          a_hard_.row(row).template segment<kNq>(l * kNq) =
              (p.position_from_u.entry(j - l) * c + p.position_from_drift.entry(j - l) * cd).transpose();
        lba_hard_(row) = s.output_min(i) - cost_.free_position()(j, i);
        uba_hard_(row) = s.output_max(i) - cost_.free_position()(j, i);
        state_row_step_[static_cast<std::size_t>(row - first_state_row_)] = j;
      }
    }
  }
}

template <class Model, int N, int Ny>
bool GpMpc<Model, N, Ny>::state_violates_limits(const JointVec& q) const noexcept {
  const Settings& s = settings_;
  constexpr double tol = 1e-9;
  for (int k = 0; k < kNq; ++k) {
    const bool wrapped = s.space == TrackingSpace::kJoint && s.wrap_angle[static_cast<std::size_t>(k)];
    if (!wrapped && (q(k) < s.joint_min_rad(k) - tol || q(k) > s.joint_max_rad(k) + tol)) return true;
  }
  if (s.space == TrackingSpace::kTask)
    for (int i = 0; i < Ny; ++i)
      if (outputs_.y(i) < s.output_min(i) - tol || outputs_.y(i) > s.output_max(i) + tol) return true;
  return false;
}

template <class Model, int N, int Ny>
int GpMpc<Model, N, Ny>::differing_rows(const QpWorkingSet& from, const QpWorkingSet& to, int shift) const noexcept {
  // Torque rows l·Nq + k, then blocks of N state rows, row r of a block
  // answering horizon step r mod N (build_rows()).
  int count = 0;
  for (int l = 0; l + 1 < N; ++l)
    for (int k = 0; k < kNq; ++k) count += from.row((l + shift) * kNq + k) != to.row(l * kNq + k) ? 1 : 0;
  for (int r = 0; r + kNq < rate_rows_; ++r)
    count += from.row(kNq * N + r + shift * kNq) != to.row(kNq * N + r) ? 1 : 0;
  for (int start = first_state_row_; start < hard_rows_; start += N)
    for (int j = 0; j + 1 < N; ++j) count += from.row(start + j + shift) != to.row(start + j) ? 1 : 0;
  return count;
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::choose_warm_start() noexcept {
  const QpWorkingSet& previous = hard_qp_.result().working_set;
  shifted_.clear(kNu, hard_rows_);
  if (previous.m() != hard_rows_) return;  // nothing to start from
  bool move = settings_.warm_start_shift != WarmStartShift::kUnshifted;
  if (settings_.warm_start_shift == WarmStartShift::kAdaptive && before_last_.m() == hard_rows_)
    move = differing_rows(before_last_, previous, 1) <= differing_rows(before_last_, previous, 0);
  before_last_ = previous;
  if (!move) {
    shifted_ = previous;
    hard_qp_.warm_start(shifted_);
    return;
  }
  // The previous step's horizon step j + 1 is this step's j; no bound is
  // active (U has none).
  for (int l = 0; l + 1 < N; ++l)
    for (int k = 0; k < kNq; ++k) shifted_.set_row(l * kNq + k, previous.row((l + 1) * kNq + k));
  for (int r = 0; r + kNq < rate_rows_; ++r) shifted_.set_row(kNq * N + r, previous.row(kNq * N + r + kNq));
  for (int start = first_state_row_; start < hard_rows_; start += N)
    for (int j = 0; j + 1 < N; ++j) shifted_.set_row(start + j, previous.row(start + j + 1));
  hard_qp_.warm_start(shifted_);
}

template <class Model, int N, int Ny>
bool GpMpc<Model, N, Ny>::solve_hard() noexcept {
  if (hard_qp_.set_matrices(cost_.H(), a_hard_, row_begin_.data(), row_end_.data()) != QpError::kNone) return false;
  if (hard_qp_.set_vectors(cost_.g(), lb_u_, ub_u_, lba_hard_, uba_hard_) != QpError::kNone) return false;
  if (have_previous_plan_) choose_warm_start();
  const auto& r = hard_qp_.solve();
  result_.qp_status = r.status;
  result_.qp_iterations = r.iterations;
  result_.active_set_size = r.active_count;
  if (r.status == QpStatus::kOptimal ||
      (r.x_feasible && (r.status == QpStatus::kIterationLimit || r.status == QpStatus::kTimeLimit))) {
    plan_ = r.x.head(kNu);
    if (r.status != QpStatus::kOptimal) result_.fallback = MpcFallback::kFeasibleIterate;
    return true;
  }
  return false;
}

template <class Model, int N, int Ny>
bool GpMpc<Model, N, Ny>::solve_soft() noexcept {
  const Settings& s = settings_;
  h_soft_.topLeftCorner(kNu, kNu) = cost_.H();
  h_soft_.bottomRightCorner(N, N).diagonal().setConstant(s.slack_quadratic_weight);
  g_soft_.head(kNu) = cost_.g();
  g_soft_.tail(N).setConstant(s.slack_linear_weight);
  a_soft_.setZero();
  constexpr double inf = std::numeric_limits<double>::infinity();
  const int torque_rows = first_state_row_;
  a_soft_.topLeftCorner(torque_rows, kNu) = a_hard_.topRows(torque_rows);
  lba_soft_.head(torque_rows) = lba_hard_.head(torque_rows);
  uba_soft_.head(torque_rows) = uba_hard_.head(torque_rows);
  // Each state row splits into a lower side (a U + s_j ≥ lb) and an upper
  // side (a U − s_j ≤ ub); absent sides become free rows.
  int row = torque_rows;
  for (int r = first_state_row_; r < hard_rows_; ++r) {
    const int slack = kNu + state_row_step_[static_cast<std::size_t>(r - first_state_row_)];
    a_soft_.row(row).head(kNu) = a_hard_.row(r);
    a_soft_(row, slack) = 1.0;
    lba_soft_(row) = lba_hard_(r);
    uba_soft_(row) = inf;
    ++row;
    a_soft_.row(row).head(kNu) = a_hard_.row(r);
    a_soft_(row, slack) = -1.0;
    lba_soft_(row) = -inf;
    uba_soft_(row) = uba_hard_(r);
    ++row;
  }
  if (soft_qp_.set_matrices(h_soft_, a_soft_) != QpError::kNone) return false;
  if (soft_qp_.set_vectors(g_soft_, lb_soft_, ub_soft_, lba_soft_, uba_soft_) != QpError::kNone) return false;
  const auto& r = soft_qp_.solve();
  result_.relaxed = true;
  result_.qp_status = r.status;
  result_.qp_iterations += r.iterations;
  result_.active_set_size = r.active_count;
  if (r.status == QpStatus::kOptimal ||
      (r.x_feasible && (r.status == QpStatus::kIterationLimit || r.status == QpStatus::kTimeLimit))) {
    plan_ = r.x.head(kNu);
    result_.max_slack = r.x.tail(N).maxCoeff();
    if (r.status != QpStatus::kOptimal) result_.fallback = MpcFallback::kFeasibleIterate;
    return true;
  }
  return false;
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::predict(const Eigen::VectorXd& U) noexcept {
  const HorizonPolynomials& p = cost_.polynomials();
  const double dt = settings_.period_s;
  // The plant's accelerations are the plan plus the disturbance estimate.
  Eigen::Matrix<double, N, 1> per_step, tmp;
  for (int k = 0; k < kNq; ++k) {
    for (int l = 0; l < N; ++l) per_step(l) = U(l * kNq + k) + disturbance_(k);
    horizon_ops::multiply<N>(p.position_from_u, per_step, tmp);
    for (int j = 0; j < N; ++j) {
      const double t = (j + 1) * dt;
      result_.predicted_q(j, k) = q_now_(k) + t * qd_now_(k) + tmp(j);
    }
    horizon_ops::multiply<N>(p.velocity_from_u, per_step, tmp);
    result_.predicted_qd.col(k) = qd_now_(k) + tmp.array();
  }
  // Outputs: the free response (which includes d) plus the plan's effect.
  CondensedCost<kNq, N, Ny>::predict(outputs_, U, dt, result_.predicted_y, result_.predicted_yd);
}

template <class Model, int N, int Ny>
void GpMpc<Model, N, Ny>::apply_fallback(const JointVec& q, const JointVec& qd) noexcept {
  if (have_previous_plan_) {
    // The previous plan one step on, and its tail held.
    for (int l = 0; l + 1 < N; ++l)
      plan_.template segment<kNq>(l * kNq) = previous_plan_.template segment<kNq>((l + 1) * kNq);
    plan_.template tail<kNq>() = previous_plan_.template tail<kNq>();
    result_.fallback = MpcFallback::kShiftedPlan;
    return;
  }
  // Gravity compensation with damping: the acceleration it produces.
  JointVec tau;
  damped_hold_torque(model_.gravity_torques(q), qd, settings_.hold_damping_nms, tau);
  const JointVec u = M_.llt().solve(tau - V_);
  for (int l = 0; l < N; ++l) plan_.template segment<kNq>(l * kNq) = u;
  result_.fallback = MpcFallback::kHold;
}

template <class Model, int N, int Ny>
const typename GpMpc<Model, N, Ny>::Result& GpMpc<Model, N, Ny>::step(double t_s, const JointVec& q,
                                                                      const JointVec& qd) noexcept {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const Settings& s = settings_;
  q_now_ = q;
  qd_now_ = qd;
  const HorizonScheduleData& first = schedules_[0]->data();
  const int step = first.clamp_step(static_cast<int>(std::lround((t_s - first.grid().start_s) / s.period_s)));
  result_.step = step;
  result_.relaxed = false;
  result_.max_slack = 0.0;
  result_.fallback = MpcFallback::kNone;
  result_.qp_iterations = 0;

  // Disturbance estimate from the last step: measured minus predicted q̇.
  if (s.disturbance_observer && have_previous_state_) {
    const JointVec raw = (qd - previous_qd_) / s.period_s - previous_applied_acceleration_;
    disturbance_ = (1.0 - s.disturbance_gain) * disturbance_ + s.disturbance_gain * raw;
  }
  result_.disturbance = disturbance_;
  if (estimator_) adapt_model(q, qd);

  linearise(q, qd);
  read_targets(step, q);
  const auto after_read = Clock::now();
  result_.gp_read_us = std::chrono::duration<double, std::micro>(after_read - start).count();

  outputs_.acceleration_offset = disturbance_;
  // The torque-rate term starts from the torque applied over the last period.
  outputs_.previous_torque = result_.torque_nm;
  outputs_.has_previous_torque = have_previous_state_;
  first_torque_min_ = s.torque_min_nm;
  first_torque_max_ = s.torque_max_nm;
  if (have_previous_state_ && rate_limited_) {
    const JointVec reach = s.torque_rate_limit_nmps * s.period_s;  // inf where not limited
    // Within the limits: the previous torque was, so the box is never empty.
    first_torque_min_ = first_torque_min_.cwiseMax(result_.torque_nm - reach);
    first_torque_max_ = first_torque_max_.cwiseMin(result_.torque_nm + reach);
  }
  cost_.build(outputs_, targets_, qd, M_, V_, s.weights);
  build_rows();
  const auto after_condense = Clock::now();
  result_.condense_us = std::chrono::duration<double, std::micro>(after_condense - after_read).count();

  // Soft state rows only when the hard problem cannot hold: the state is
  // already outside a limit, or the hard QP proves infeasible.
  const bool has_state_rows = hard_rows_ > first_state_row_;
  bool solved = false;
  if (has_state_rows && state_violates_limits(q)) {
    solved = solve_soft();
  } else {
    solved = solve_hard();
    if (!solved && has_state_rows && result_.qp_status == QpStatus::kInfeasible) solved = solve_soft();
  }
  result_.qp_us = mpc_detail::elapsed_us(after_condense);
  if (!solved) apply_fallback(q, qd);

  const JointVec u0 = plan_.template head<kNq>();
  const JointVec tau = M_ * u0 + V_;
  result_.torque_nm = tau.cwiseMax(first_torque_min_).cwiseMin(first_torque_max_);
  result_.torque_clipped = (result_.torque_nm - tau).cwiseAbs().maxCoeff() > 1e-9;
  result_.planned_acceleration = u0;
  predict(plan_);

  previous_plan_ = plan_;
  have_previous_plan_ = true;
  previous_q_ = q;
  previous_qd_ = qd;
  // The model acceleration of the torque actually applied.
  previous_applied_acceleration_ = M_.llt().solve(result_.torque_nm - V_);
  have_previous_state_ = true;
  result_.total_us = mpc_detail::elapsed_us(start);
  return result_;
}

}  // namespace gpmpc::core
