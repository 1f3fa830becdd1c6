# gpmpc-skill: trained skills saved to files (.gpskill, docs/skill-files.md)
# and read back. Each group of subcommands is one .cpp of this folder
# (skill_commands.hpp).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_executable(gpmpc-skill
  main.cpp
  file_commands.cpp
  request_commands.cpp)
target_link_libraries(gpmpc-skill PRIVATE gpmpc::setup gpmpc::lcmtypes gpmpc::message_auth CLI11::CLI11
                                          nlohmann_json::nlohmann_json)
target_include_directories(gpmpc-skill PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gpmpc_set_warnings(gpmpc-skill)
gpmpc_lcm_subscriber(gpmpc-skill)
