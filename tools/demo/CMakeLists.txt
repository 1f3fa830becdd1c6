find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(gpmpc-demo demo.cpp)
target_link_libraries(gpmpc-demo PRIVATE gpmpc::core gpmpc::experiment CLI11::CLI11)  # experiment: the plot script's command
target_compile_definitions(gpmpc-demo PRIVATE GPMPC_PLOT_DIR="${PROJECT_SOURCE_DIR}/tools/plot")
gpmpc_set_warnings(gpmpc-demo)
