// How a run's adaptive model (SkillSpec::adaptive_model) learned the arm:
// the dynamics its parameters give against the true arm's, over time, and
// what its estimator counted. The closed loop (closed_loop.hpp) samples
// it; summary.json carries adaptive_summary() and the runners write
// adaptive.csv.
//
// The error is measured where it acts: the relative error of the mass
// matrix M(q) (Frobenius norm) and of the gravity torques g(q) that the
// parameters in use give, against the true arm's, at the state the arm is
// in. A norm over θ itself would count the entries no motion excites (the
// planar arm's out-of-plane inertia, masses that only appear in sums),
// which the estimator rightly leaves at their nominal values.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "gpmpc/core/model/parameter_estimator.hpp"
#include "gpmpc/core/skill/skill_controller.hpp"
#include "gpmpc/core/skill/world.hpp"

namespace gpmpc::experiment {

struct AdaptiveSample {
  double t_s = 0.0;
  double mass_matrix_error = 0.0;                                       // ‖M̂(q) − M(q)‖_F / ‖M(q)‖_F
  double gravity_error = 0.0;                                           // ‖ĝ(q) − g(q)‖ / ‖g(q)‖
  double nominal_mass_matrix_error = 0.0, nominal_gravity_error = 0.0;  // the same for θ₀
  double residual_ratio = 1.0;  // RMS torque residual of the estimate over the nominal's
  bool fallen_back = false;
};

// The true arm's dynamics for any parameter vector θ, in the layout of the
// controller's SerialArm (the planar arm as its chain).
class ArmDynamicsComparison {
 public:
  virtual ~ArmDynamicsComparison() = default;
  virtual int parameter_count() const noexcept = 0;
  // The relative errors of M and g with θ against the true arm's, at q.
  virtual void errors(const Eigen::Ref<const Eigen::VectorXd>& theta, const Eigen::Ref<const Eigen::VectorXd>& q,
                      double& mass_matrix_error, double& gravity_error) = 0;
};

// Throws core::SetupError for a chain of a joint count SerialArm is not built for.
std::unique_ptr<ArmDynamicsComparison> make_dynamics_comparison(const core::World& world);

struct AdaptiveTrace {
  bool enabled = false;  // the skill has an adaptive model
  std::shared_ptr<ArmDynamicsComparison> truth;
  std::vector<AdaptiveSample> samples;
  core::ParameterEstimatorCounters counters;  // at the end
};

// Starts a trace for the run of `controller` in `world` (not enabled
// without an adaptive model).
AdaptiveTrace start_adaptive_trace(const core::World& world, const core::SkillController& controller);
// Appends the controller's state at skill time t_s, the arm at q.
void sample_adaptive_trace(AdaptiveTrace& trace, double t_s, const Eigen::Ref<const Eigen::VectorXd>& q,
                           const core::SkillController& controller);

// {"enabled": false}, or the counters, and the errors of M and g: the
// nominal model's and the estimate's, each as the mean over the first and
// over the last quarter of the run.
nlohmann::json adaptive_summary(const AdaptiveTrace& trace);
// One row per sample: t_s, mass_matrix_error, gravity_error,
// nominal_mass_matrix_error, nominal_gravity_error, residual_ratio,
// fallen_back. Throws std::runtime_error if it cannot write.
void write_adaptive_csv(const AdaptiveTrace& trace, const std::string& path);

}  // namespace gpmpc::experiment
