# gpmpc-lcm-echo: the project's LCM messages decoded as text, JSON lines or
# CSV, live or from an lcm-logger log (main.cpp says how).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(gpmpc-lcm-echo main.cpp message_fields.cpp message_format.cpp)
target_link_libraries(gpmpc-lcm-echo PRIVATE
  gpmpc::lcmtypes gpmpc::message_auth gpmpc::setup CLI11::CLI11 nlohmann_json::nlohmann_json)
gpmpc_set_warnings(gpmpc-lcm-echo)
gpmpc_lcm_subscriber(gpmpc-lcm-echo)
