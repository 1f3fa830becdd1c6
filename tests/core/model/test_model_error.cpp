// The controller's model: what the parameter error scales and what it keeps.
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "gpmpc/core/model/model_error.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"
#include "gpmpc/core/model/wam4_parameters.hpp"
#include "gpmpc/core/setup_error.hpp"
#include "model_checks.hpp"

namespace {

using gpmpc::core::ModelErrorPattern;
using gpmpc::core::ModelErrorSettings;
using gpmpc::core::SerialArm;

}  // namespace

TEST_CASE("uniform model error is a gain of 1 + e on M, C and g", "[model]") {
  gpmpc::core::Wam4Options options;
  options.rotor_inertia = gpmpc::core::Wam4RotorInertia::kReflectedDiagonal;
  const auto truth_parameters = gpmpc::core::wam4_parameters(options);
  const ModelErrorSettings settings;  // the paper's 10 %
  CHECK(settings.relative_error == 0.10);
  const SerialArm<4> truth(truth_parameters);
  const SerialArm<4> model(gpmpc::core::controller_model_parameters(truth_parameters, settings));

  const auto s = gpmpc::test::random_state<4>(7);
  CHECK((model.mass_matrix(s.q) - 1.1 * truth.mass_matrix(s.q)).cwiseAbs().maxCoeff() < 1e-14);
  CHECK((model.bias_forces(s.q, s.qd) - 1.1 * truth.bias_forces(s.q, s.qd)).cwiseAbs().maxCoeff() < 1e-13);
  // Kinematics are not touched.
  CHECK((model.tool_position(s.q) - truth.tool_position(s.q)).norm() == 0.0);
  for (int i = 0; i < 4; ++i) {
    CHECK(model.link_inertial(i).com_m == truth.link_inertial(i).com_m);
    CHECK(model.link_inertial(i).mass_kg ==
          Approx(1.1 * truth_parameters.links[static_cast<std::size_t>(i)].mass_kg).epsilon(1e-15));
  }
}

TEST_CASE("alternating model error scales odd links by 1 + e and even links by 1 - e", "[model]") {
  const auto truth = gpmpc::core::wam4_parameters();
  ModelErrorSettings settings;
  settings.relative_error = 0.2;
  settings.pattern = ModelErrorPattern::kAlternating;
  const auto model = gpmpc::core::controller_model_parameters(truth, settings);
  const double factors[] = {1.2, 0.8, 1.2, 0.8};
  for (std::size_t i = 0; i < 4; ++i) {
    CAPTURE(i);
    CHECK(model.links[i].mass_kg == Approx(factors[i] * truth.links[i].mass_kg).epsilon(1e-15));
    CHECK((model.links[i].inertia_com_kgm2 - factors[i] * truth.links[i].inertia_com_kgm2).cwiseAbs().maxCoeff() <
          1e-17);
    CHECK(gpmpc::core::check_parameters(model).ok());
  }
  // Not a gain: the ratio of the gravity torques differs from joint to joint.
  const SerialArm<4> truth_arm(truth);
  const SerialArm<4> model_arm(model);
  const SerialArm<4>::JointVec q(0.5, 1.0, 0.5, 1.5);
  const SerialArm<4>::JointVec model_gravity = model_arm.gravity_torques(q);
  const SerialArm<4>::JointVec truth_gravity = truth_arm.gravity_torques(q);
  const gpmpc::core::Vector3 ratio = model_gravity.tail<3>().cwiseQuotient(truth_gravity.tail<3>());
  CHECK(ratio.maxCoeff() - ratio.minCoeff() > 0.01);
}

TEST_CASE("random model error gives each parameter its own seeded sign", "[model]") {
  using gpmpc::core::ModelErrorParameter;
  gpmpc::core::Wam4Options options;
  options.rotor_inertia = gpmpc::core::Wam4RotorInertia::kReflectedDiagonal;
  const auto truth = gpmpc::core::wam4_parameters(options);
  ModelErrorSettings settings;
  settings.relative_error = 0.2;
  settings.pattern = ModelErrorPattern::kRandom;
  const ModelErrorParameter parameters[] = {ModelErrorParameter::kMass, ModelErrorParameter::kInertia,
                                            ModelErrorParameter::kRotor};
  // Over seeds 1..8 and 4 links: every factor is 1 ± e, both signs occur,
  // and a link's mass and inertia sometimes err in opposite directions.
  int heavier = 0, lighter = 0, split_links = 0;
  std::vector<double> first_seed, second_seed;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    settings.seed = seed;
    const auto model = gpmpc::core::controller_model_parameters(truth, settings);
    CHECK(gpmpc::core::check_parameters(model).ok());
    for (int link = 1; link <= 4; ++link) {
      for (ModelErrorParameter p : parameters) {
        const double f = gpmpc::core::model_error_factor(settings, link, p);
        CHECK((f == 1.2 || f == 0.8));
        (f > 1.0 ? heavier : lighter) += 1;
        CHECK(f == gpmpc::core::model_error_factor(settings, link, p));  // a fixed draw
        (seed == 1 ? first_seed : second_seed).push_back(f);
      }
      const auto i = static_cast<std::size_t>(link - 1);
      const double mass_factor = model.links[i].mass_kg / truth.links[i].mass_kg;
      const double inertia_factor = model.links[i].inertia_com_kgm2(0, 0) / truth.links[i].inertia_com_kgm2(0, 0);
      CHECK(mass_factor == Approx(gpmpc::core::model_error_factor(settings, link)).epsilon(1e-15));
      if (std::abs(mass_factor - inertia_factor) > 0.1) ++split_links;
    }
    if (seed == 2) {
      second_seed.resize(first_seed.size());
      CHECK(first_seed != second_seed);  // another seed, another model
    }
  }
  CHECK(heavier > 20);
  CHECK(lighter > 20);
  CHECK(split_links > 0);
}

TEST_CASE("planar model error matches the DH model's", "[model][planar]") {
  ModelErrorSettings settings;
  settings.pattern = ModelErrorPattern::kAlternating;
  const gpmpc::core::PlanarTwoLinkParameters truth;
  const gpmpc::core::PlanarTwoLinkArm closed(gpmpc::core::controller_model_parameters(truth, settings));
  const SerialArm<2> general(
      gpmpc::core::controller_model_parameters(gpmpc::core::planar_two_link_serial_parameters(truth), settings));
  const auto s = gpmpc::test::random_state<2>(3);
  CHECK((closed.inverse_dynamics(s.q, s.qd, s.qdd) - general.inverse_dynamics(s.q, s.qd, s.qdd)).cwiseAbs().maxCoeff() <
        1e-12);
}

TEST_CASE("model error must stay below 100 %", "[model]") {
  ModelErrorSettings settings;
  settings.relative_error = 1.0;
  CHECK_THROWS_AS(gpmpc::core::controller_model_parameters(gpmpc::core::wam4_parameters(), settings),
                  gpmpc::core::SetupError);
}
