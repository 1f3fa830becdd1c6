# gpmpc-fit-hyperparameters: the GP hyperparameters of the paper's
# experiments fitted to their demonstrations (core/gp/hyperparameter_fit.hpp)
# against the hand-set ones, and the closed-loop tracking with each, as a
# markdown report (docs/fitted-hyperparameters.md) and JSON.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(gpmpc-fit-hyperparameters main.cpp)
target_link_libraries(gpmpc-fit-hyperparameters PRIVATE gpmpc::experiment gpmpc::setup CLI11::CLI11
                                                        nlohmann_json::nlohmann_json)
set_target_properties(gpmpc-fit-hyperparameters PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
gpmpc_set_warnings(gpmpc-fit-hyperparameters)
