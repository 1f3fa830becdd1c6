# gpmpc::sim — the arm simulator: a library (the header-only integrator,
# the run-time arm choice, the Simulator with its command rules and state
# encoding, the wam4.json loader, the ODE plant) and the gpmpc-sim process
# (main.cpp: LCM, clocks, options). Depends on core, and its process on setup
# for the configuration; never on the daemon.
find_package(nlohmann_json 3 REQUIRED)
# The Open Dynamics Engine (Debian libode-dev) for the independent plant
# (ode_arm.cpp); linked to this component only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
file(GLOB gpmpc_sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
gpmpc_add_component(sim
  SOURCES ${gpmpc_sim_sources}
  # The ARM_COMMAND rules and the parameter files, not the integrator.
  FUZZ_GUIDED src/simulator.cpp src/wam4_parameters_io.cpp
  COMPONENTS core
  PUBLIC gpmpc::lcmtypes gpmpc::message_auth
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::ODE)

find_package(CLI11 REQUIRED)
add_executable(gpmpc-sim main.cpp)
target_link_libraries(gpmpc-sim PRIVATE gpmpc::sim gpmpc::setup CLI11::CLI11 spdlog::spdlog)
gpmpc_set_warnings(gpmpc-sim)
