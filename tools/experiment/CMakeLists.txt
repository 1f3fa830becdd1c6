# gpmpc-experiment: the paper's experiments in process, and the library
# behind it (closed loop, record table and CSV, metrics), which the LCM log
# converter and the benchmarks reuse.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

set(gpmpc_experiment_sources
  ${CMAKE_CURRENT_SOURCE_DIR}/closed_loop.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/lcm_log_records.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/metrics.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/paper_experiments.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/records.cpp)

# gpmpc_add_experiment_library(<name> <core target> <config target>): one
# build on one build of the core (and of the configuration library, from
# which an experiment is made); the tests link the one on the checked core. Of sim/ only the
# header-only ArmIntegrator is used, so the sim library (and its LCM process
# code) is not linked; of LCM, the message types and the log reader.
function(gpmpc_add_experiment_library name core config)
  add_library(${name} STATIC ${gpmpc_experiment_sources})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/sim/include)
  target_link_libraries(${name} PUBLIC ${core} ${config} nlohmann_json::nlohmann_json PRIVATE gpmpc::lcmtypes)
  gpmpc_set_warnings(${name})
endfunction()

gpmpc_add_experiment_library(gpmpc_experiment_lib gpmpc::core gpmpc::config)
add_library(gpmpc::experiment ALIAS gpmpc_experiment_lib)
if(TARGET gpmpc::core_checked)
  gpmpc_add_experiment_library(gpmpc_experiment_lib_checked gpmpc::core_checked gpmpc::config_checked)
  add_library(gpmpc::experiment_checked ALIAS gpmpc_experiment_lib_checked)
endif()

add_subdirectory(lasa)

add_executable(gpmpc-experiment main.cpp)
target_link_libraries(gpmpc-experiment PRIVATE gpmpc::experiment gpmpc_lasa_experiment CLI11::CLI11)
target_compile_definitions(gpmpc-experiment PRIVATE
  GPMPC_EXPERIMENT_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_experiment.py")
gpmpc_set_warnings(gpmpc-experiment)
