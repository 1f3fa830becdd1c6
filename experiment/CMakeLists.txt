# gpmpc::experiment — the experiments in process: the closed loop of the
# controller and the simulated arm (gpmpc::sim), the record table with its
# CSV, the metrics, the paper's planar and LASA experiments, and the reader
# that turns an lcm-logger log of a daemon + sim run into the same records.
# Depends on core, setup and sim (and the LCM message types); the programs
# and plot scripts that run it are in tools/experiment.
find_package(nlohmann_json 3 REQUIRED)

gpmpc_add_component(experiment
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/adaptive_trace.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/closed_loop.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/lasa_closed_loop.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/lasa_experiment.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/lcm_log_records.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/metrics.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/paper_experiments.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/python_scripts.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/records.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/report_text.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/weight_tuning.cpp
  COMPONENTS core setup sim
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE gpmpc::lcmtypes)
