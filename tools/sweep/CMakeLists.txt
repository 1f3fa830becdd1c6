# gpmpc-sweep: sweep files expanded into gpmpc-experiment runs, run with GNU
# parallel (or a Slurm array), their summaries merged and plotted.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(gpmpc-sweep main.cpp)
target_link_libraries(gpmpc-sweep PRIVATE gpmpc::experiment gpmpc::setup CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(gpmpc-sweep PRIVATE
  GPMPC_SWEEP_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_sweep.py")
gpmpc_set_warnings(gpmpc-sweep)
# Every run is a gpmpc-experiment process beside it.
if(TARGET gpmpc-experiment)
  add_dependencies(gpmpc-sweep gpmpc-experiment)
endif()
