#include "gpmpc/core/model/model_error.hpp"

namespace gpmpc::core {

const char* to_string(ModelErrorPattern pattern) noexcept {
  return pattern == ModelErrorPattern::kUniform ? "uniform" : "alternating";
}

Scalar model_error_factor(const ModelErrorSettings& settings, int link) {
  const Scalar e = settings.relative_error;
  if (!(std::isfinite(e) && std::abs(e) < 1.0))
    throw SetupError("ModelErrorSettings.relative_error must be finite with |e| < 1, got " + std::to_string(e));
  if (link < 1) throw SetupError("model_error_factor: links are numbered from 1");
  if (settings.pattern == ModelErrorPattern::kAlternating && link % 2 == 0) return 1.0 - e;
  return 1.0 + e;
}

PlanarTwoLinkParameters controller_model_parameters(const PlanarTwoLinkParameters& truth,
                                                    const ModelErrorSettings& settings) {
  PlanarTwoLinkParameters model = truth;
  const Scalar f1 = model_error_factor(settings, 1);
  const Scalar f2 = model_error_factor(settings, 2);
  model.link1_mass_kg *= f1;
  model.link1_inertia_kgm2 *= f1;
  model.link2_mass_kg *= f2;
  model.link2_inertia_kgm2 *= f2;
  return model;
}

JointChain controller_model_chain(const JointChain& truth, const ModelErrorSettings& settings) {
  JointChain model = truth;
  for (int i = 0; i < model.num_joints(); ++i) {
    const Scalar factor = model_error_factor(settings, i + 1);
    ChainJoint& joint = model.joints[static_cast<std::size_t>(i)];
    joint.link.mass_kg *= factor;
    joint.link.inertia_com_kgm2 *= factor;
    joint.rotor_inertia_kgm2 *= factor;
  }
  return model;
}

}  // namespace gpmpc::core
