// The controller's model: the true arm with a deliberate, deterministic
// parameter error (the paper uses 10 %). The simulator always uses the true
// parameters.
//
// What is scaled: for link i (1-based) a factor f_i multiplies
//   - the link mass m_i,
//   - the whole inertia tensor about the COM I_c,i,
//   - the joint's rotor inertia (zero unless modelled).
// What is not: the kinematics (DH rows or joint origins and axes, tool
// point, base pose), the limits, the COM
// positions c_i and gravity. The planar closed form scales m_i and I_i the
// same way, lengths and COM distances unchanged.
//
// The factor, with e = relative_error:
//   kUniform      f_i = 1 + e for every link. Then M, C and g of the model
//                 are exactly (1 + e) times the truth: a pure gain error.
//   kAlternating  f_i = 1 + e for odd i, 1 − e for even i (link 1 heavier,
//                 link 2 lighter, ...): the error is not a gain, so it
//                 changes the shape of M and g, not only their size.
//   kRandom       each parameter of each link (mass, inertia tensor, rotor
//                 inertia) its own factor 1 ± e, the sign drawn from `seed`:
//                 a link's mass and inertia may then err in opposite
//                 directions, which no scaling of the link gives. The draw
//                 is a fixed hash of (seed, link, parameter), so a seed
//                 names the same model on every machine.
// A scaled tensor stays physical (positive, triangle inequality) for any
// f_i > 0; |e| < 1 is required.
#pragma once

#include <cmath>
#include <string>

#include "gpmpc/core/model/joint_chain.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"

namespace gpmpc::core {

enum class ModelErrorPattern { kUniform, kAlternating, kRandom };

struct ModelErrorSettings {
  Scalar relative_error = 0.10;
  ModelErrorPattern pattern = ModelErrorPattern::kUniform;
  unsigned seed = 1;  // kRandom only
};

// Which of a link's parameters a factor scales.
enum class ModelErrorParameter { kMass = 0, kInertia = 1, kRotor = 2 };

const char* to_string(ModelErrorPattern pattern) noexcept;

// f for 1-based link index i and one of its parameters; throws SetupError
// unless |e| < 1.
Scalar model_error_factor(const ModelErrorSettings& settings, int link,
                          ModelErrorParameter parameter = ModelErrorParameter::kMass);

template <int Nq>
SerialArmParameters<Nq> controller_model_parameters(const SerialArmParameters<Nq>& truth,
                                                    const ModelErrorSettings& settings) {
  SerialArmParameters<Nq> model = truth;
  for (int i = 0; i < Nq; ++i) {
    LinkInertial& link = model.links[static_cast<std::size_t>(i)];
    link.mass_kg *= model_error_factor(settings, i + 1, ModelErrorParameter::kMass);
    link.inertia_com_kgm2 *= model_error_factor(settings, i + 1, ModelErrorParameter::kInertia);
    model.rotor_inertia_kgm2(i) *= model_error_factor(settings, i + 1, ModelErrorParameter::kRotor);
  }
  return model;
}

PlanarTwoLinkParameters controller_model_parameters(const PlanarTwoLinkParameters& truth,
                                                    const ModelErrorSettings& settings);

// The same for an arm file's chain: link i's mass, inertia and rotor inertia.
JointChain controller_model_chain(const JointChain& truth, const ModelErrorSettings& settings);

}  // namespace gpmpc::core
