find_package(CLI11 REQUIRED)

add_executable(gpmpc-keygen keygen.cpp)
target_link_libraries(gpmpc-keygen PRIVATE gpmpc::setup CLI11::CLI11)
gpmpc_set_warnings(gpmpc-keygen)
