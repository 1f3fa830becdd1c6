#include "gpmpc/experiment/adaptive_trace.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <utility>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::experiment {
namespace {

template <int Nq>
class SerialArmComparison final : public ArmDynamicsComparison {
 public:
  explicit SerialArmComparison(core::SerialArm<Nq> truth) : truth_(truth), candidate_(std::move(truth)) {}

  int parameter_count() const noexcept override { return core::kParametersPerJoint * Nq; }

  void errors(const Eigen::Ref<const Eigen::VectorXd>& theta, const Eigen::Ref<const Eigen::VectorXd>& q,
              double& mass_matrix_error, double& gravity_error) override {
    if (!candidate_.set_inertial_parameters(theta))
      throw std::invalid_argument("adaptive trace: the controller's parameters are not physical");
    const typename core::SerialArm<Nq>::JointVec qf = q;
    const auto m_true = truth_.mass_matrix(qf);
    const auto g_true = truth_.gravity_torques(qf);
    mass_matrix_error = (candidate_.mass_matrix(qf) - m_true).norm() / m_true.norm();
    gravity_error = (candidate_.gravity_torques(qf) - g_true).norm() / std::max(g_true.norm(), 1e-9);
  }

 private:
  core::SerialArm<Nq> truth_, candidate_;
};

double mean_of(const std::vector<AdaptiveSample>& samples, std::size_t from, std::size_t to,
               double AdaptiveSample::*field) {
  double sum = 0.0;
  for (std::size_t k = from; k < to; ++k) sum += samples[k].*field;
  return to > from ? sum / static_cast<double>(to - from) : 0.0;
}

}  // namespace

std::unique_ptr<ArmDynamicsComparison> make_dynamics_comparison(const core::World& world) {
  switch (world.arm) {
    case core::ArmKind::kPlanar2:
      return std::make_unique<SerialArmComparison<2>>(core::SerialArm<2>(core::planar_two_link_chain(world.planar)));
    case core::ArmKind::kWam4:
      return std::make_unique<SerialArmComparison<4>>(core::SerialArm<4>(core::wam4_parameters(world.wam4)));
    case core::ArmKind::kChain:
      return core::with_serial_arm(world.chain, [](auto arm) -> std::unique_ptr<ArmDynamicsComparison> {
        using Arm = decltype(arm);
        return std::make_unique<SerialArmComparison<Arm::kNq>>(std::move(arm));
      });
  }
  throw core::SetupError("adaptive trace: unknown arm kind");
}

AdaptiveTrace start_adaptive_trace(const core::World& world, const core::SkillController& controller) {
  AdaptiveTrace trace;
  const core::AdaptiveModelView view = controller.adaptive_model();
  if (view.counters == nullptr) return trace;
  trace.enabled = true;
  trace.truth = make_dynamics_comparison(world);
  if (trace.truth->parameter_count() != view.nominal.size())
    throw core::SetupError("adaptive trace: the true arm has " + std::to_string(trace.truth->parameter_count()) +
                           " parameters, the controller's model " + std::to_string(view.nominal.size()));
  return trace;
}

void sample_adaptive_trace(AdaptiveTrace& trace, double t_s, const Eigen::Ref<const Eigen::VectorXd>& q,
                           const core::SkillController& controller) {
  if (!trace.enabled) return;
  const core::AdaptiveModelView view = controller.adaptive_model();
  AdaptiveSample s;
  s.t_s = t_s;
  s.fallen_back = view.fallen_back;
  trace.truth->errors(view.fallen_back ? view.nominal : view.estimate, q, s.mass_matrix_error, s.gravity_error);
  trace.truth->errors(view.nominal, q, s.nominal_mass_matrix_error, s.nominal_gravity_error);
  s.residual_ratio = view.nominal_residual > 0.0 ? std::sqrt(view.estimate_residual / view.nominal_residual) : 1.0;
  trace.samples.push_back(s);
  trace.counters = *view.counters;
}

nlohmann::json adaptive_summary(const AdaptiveTrace& trace) {
  nlohmann::json j;
  j["enabled"] = trace.enabled;
  if (!trace.enabled) return j;
  const core::ParameterEstimatorCounters& c = trace.counters;
  j["updates"] = c.updates;
  j["skipped_no_excitation"] = c.skipped_no_excitation;
  j["steps_bounded"] = c.steps_bounded;
  j["projections"] = c.projections;
  j["fallbacks"] = c.fallbacks;
  j["resets"] = c.resets;
  const std::vector<AdaptiveSample>& s = trace.samples;
  if (s.empty()) return j;
  const std::size_t n = s.size(), quarter = std::max<std::size_t>(1, n / 4);
  const auto part = [&](std::size_t from, std::size_t to) {
    return nlohmann::json{{"mass_matrix", mean_of(s, from, to, &AdaptiveSample::mass_matrix_error)},
                          {"gravity", mean_of(s, from, to, &AdaptiveSample::gravity_error)},
                          {"nominal_mass_matrix", mean_of(s, from, to, &AdaptiveSample::nominal_mass_matrix_error)},
                          {"nominal_gravity", mean_of(s, from, to, &AdaptiveSample::nominal_gravity_error)}};
  };
  j["model_error_first_quarter"] = part(0, quarter);
  j["model_error_last_quarter"] = part(n - quarter, n);
  j["residual_ratio_end"] = s.back().residual_ratio;
  j["fallen_back_at_end"] = s.back().fallen_back;
  j["fallen_back_samples"] = std::count_if(s.begin(), s.end(), [](const AdaptiveSample& a) { return a.fallen_back; });
  return j;
}

void write_adaptive_csv(const AdaptiveTrace& trace, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << "t_s,mass_matrix_error,gravity_error,nominal_mass_matrix_error,nominal_gravity_error,residual_ratio,"
         "fallen_back\n";
  out.precision(9);
  for (const AdaptiveSample& s : trace.samples)
    out << s.t_s << ',' << s.mass_matrix_error << ',' << s.gravity_error << ',' << s.nominal_mass_matrix_error << ','
        << s.nominal_gravity_error << ',' << s.residual_ratio << ',' << (s.fallen_back ? 1 : 0) << '\n';
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace gpmpc::experiment
