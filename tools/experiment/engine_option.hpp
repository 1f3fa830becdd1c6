// --engine rk4|ode, as every in-process run of gpmpc-experiment takes it:
// the plant the true arm is simulated on (core::World::plant; sim/ode_arm.hpp).
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "gpmpc/core/skill/world.hpp"

namespace gpmpc::experiment {

inline CLI::Option* add_engine_option(CLI::App* sub, std::string& engine) {
  return sub
      ->add_option("--engine", engine,
                   "the simulated arm's plant: rk4 (the project's model, RK4; the default) or ode (the Open "
                   "Dynamics Engine)")
      ->check(CLI::IsMember({"rk4", "ode"}));
}

// The plant --engine chose; none when it was not given.
inline std::optional<core::PlantEngine> engine_choice(const std::string& engine) {
  if (engine.empty()) return std::nullopt;
  return engine == "ode" ? core::PlantEngine::kOde : core::PlantEngine::kRk4;
}

}  // namespace gpmpc::experiment
