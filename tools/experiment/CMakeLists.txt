# gpmpc-experiment and gpmpc-experiment-lasa: the command lines that run
# the experiments of gpmpc::experiment (experiment/) and plot their results.
find_package(CLI11 REQUIRED)

add_library(gpmpc_lasa_command STATIC ${CMAKE_CURRENT_SOURCE_DIR}/lasa/lasa_command.cpp)
target_include_directories(gpmpc_lasa_command PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/lasa
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gpmpc_lasa_command PUBLIC gpmpc::experiment CLI11::CLI11)
target_compile_definitions(gpmpc_lasa_command PRIVATE
  GPMPC_LASA_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/lasa/plot_lasa.py")
gpmpc_set_warnings(gpmpc_lasa_command)

add_executable(gpmpc-experiment main.cpp)
target_link_libraries(gpmpc-experiment PRIVATE gpmpc::experiment gpmpc_lasa_command CLI11::CLI11)
target_compile_definitions(gpmpc-experiment PRIVATE
  GPMPC_EXPERIMENT_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_experiment.py")
target_include_directories(gpmpc-experiment PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gpmpc_set_warnings(gpmpc-experiment)

add_executable(gpmpc-experiment-lasa lasa/main_lasa.cpp)
target_link_libraries(gpmpc-experiment-lasa PRIVATE gpmpc_lasa_command)
gpmpc_set_warnings(gpmpc-experiment-lasa)
