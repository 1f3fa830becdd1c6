# gpmpc::daemon — the 100 Hz control loop (control_loop.hpp) and its LCM
# side, as a library so that the tests drive the loop in process, and the
# gpmpc-daemon process. Depends on core and on setup for the
# configuration; never on the simulator.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)  # --stats-json
gpmpc_add_component(daemon
  FUZZ_GUIDED ALL
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/clock.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/compute_statistics.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/control_loop.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/lcm_port.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/log_ring.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/run_loop.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/skill_service.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/state_validator.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/udpm_receiver.cpp
  COMPONENTS core setup
  PUBLIC gpmpc::lcmtypes gpmpc::message_auth
  PRIVATE spdlog::spdlog)

add_executable(gpmpc-daemon main.cpp)
target_link_libraries(gpmpc-daemon PRIVATE gpmpc::daemon CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
gpmpc_set_warnings(gpmpc-daemon)
