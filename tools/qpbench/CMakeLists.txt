# gpmpc-qpbench: the QP solver on recorded sequences (read by gpmpc::qpseq,
# setup/).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

add_executable(gpmpc-qpbench main.cpp)
target_link_libraries(gpmpc-qpbench PRIVATE gpmpc::core gpmpc::qpseq CLI11::CLI11 nlohmann_json::nlohmann_json)
gpmpc_set_warnings(gpmpc-qpbench)
