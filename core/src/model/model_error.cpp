#include "gpmpc/core/model/model_error.hpp"

#include <cstdint>

namespace gpmpc::core {

namespace {

// SplitMix64's finaliser: every input bit reaches every output bit, so
// neighbouring (seed, link, parameter) triples draw unrelated signs.
std::uint64_t mix(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

const char* to_string(ModelErrorPattern pattern) noexcept {
  switch (pattern) {
    case ModelErrorPattern::kUniform: return "uniform";
    case ModelErrorPattern::kAlternating: return "alternating";
    case ModelErrorPattern::kRandom: return "random";
  }
  return "?";
}

Scalar model_error_factor(const ModelErrorSettings& settings, int link, ModelErrorParameter parameter) {
  const Scalar e = settings.relative_error;
  if (!(std::isfinite(e) && std::abs(e) < 1.0))
    throw SetupError("ModelErrorSettings.relative_error must be finite with |e| < 1, got " + std::to_string(e));
  if (link < 1) throw SetupError("model_error_factor: links are numbered from 1");
  switch (settings.pattern) {
    case ModelErrorPattern::kUniform: return 1.0 + e;
    case ModelErrorPattern::kAlternating: return link % 2 == 0 ? 1.0 - e : 1.0 + e;
    case ModelErrorPattern::kRandom: {
      const std::uint64_t key =
          mix(mix(mix(settings.seed) + static_cast<std::uint64_t>(link)) + static_cast<std::uint64_t>(parameter));
      return (key >> 63) != 0 ? 1.0 - e : 1.0 + e;
    }
  }
  return 1.0 + e;
}

PlanarTwoLinkParameters controller_model_parameters(const PlanarTwoLinkParameters& truth,
                                                    const ModelErrorSettings& settings) {
  PlanarTwoLinkParameters model = truth;
  model.link1_mass_kg *= model_error_factor(settings, 1, ModelErrorParameter::kMass);
  model.link1_inertia_kgm2 *= model_error_factor(settings, 1, ModelErrorParameter::kInertia);
  model.link2_mass_kg *= model_error_factor(settings, 2, ModelErrorParameter::kMass);
  model.link2_inertia_kgm2 *= model_error_factor(settings, 2, ModelErrorParameter::kInertia);
  return model;
}

JointChain controller_model_chain(const JointChain& truth, const ModelErrorSettings& settings) {
  JointChain model = truth;
  for (int i = 0; i < model.num_joints(); ++i) {
    ChainJoint& joint = model.joints[static_cast<std::size_t>(i)];
    joint.link.mass_kg *= model_error_factor(settings, i + 1, ModelErrorParameter::kMass);
    joint.link.inertia_com_kgm2 *= model_error_factor(settings, i + 1, ModelErrorParameter::kInertia);
    joint.rotor_inertia_kgm2 *= model_error_factor(settings, i + 1, ModelErrorParameter::kRotor);
  }
  return model;
}

}  // namespace gpmpc::core
