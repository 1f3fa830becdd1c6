# gpmpc-tune-weights: the torque weight and the velocity-cost multiplier of
# the paper's experiments chosen from the demonstrations
# (experiment/weight_tuning.hpp) against the hand-set ones, with the
# closed-loop tracking of each, as a markdown report (docs/tuned-weights.md)
# and JSON.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(gpmpc-tune-weights main.cpp)
target_link_libraries(gpmpc-tune-weights PRIVATE gpmpc::experiment gpmpc::setup CLI11::CLI11
                                                 nlohmann_json::nlohmann_json)
set_target_properties(gpmpc-tune-weights PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
gpmpc_set_warnings(gpmpc-tune-weights)
